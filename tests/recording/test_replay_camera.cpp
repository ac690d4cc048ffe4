// Replay of ASL recordings: the bundled mono and stereo recordings, zero-copy and recycling, every
// corrupt case under both policies, pacing, looping, preload.
#include "camera/replay_camera.h"
#include "helpers.h"
#include "recording/asl.h"

#include <doctest/doctest.h>
#include <opencv2/imgcodecs.hpp>

#include <chrono>
#include <set>

using namespace ocellus;
using namespace ocellus::test;

namespace {

constexpr int kDefaultFrames = 20;
constexpr int kStereoPairs = 20;
constexpr int kNoWait = 1000; // ms; replays that do not pace never wait this long

std::unique_ptr<ReplayCamera> open(const ReplayOptions& options)
{
    std::string why;
    std::unique_ptr<Camera> cam = open_replay_camera(options, &why);
    INFO(why);
    REQUIRE(cam != nullptr);
    auto* replay = dynamic_cast<ReplayCamera*>(cam.get());
    REQUIRE(replay != nullptr);
    return std::unique_ptr<ReplayCamera>(static_cast<ReplayCamera*>(cam.release()));
}

ReplayOptions options_for(const std::string& input)
{
    ReplayOptions o;
    o.input = input;
    return o;
}

bool in_pool(const ReplayCamera& cam, int camera, const uint8_t* data)
{
    for (int i = 0; i < cam.pool_size(); ++i) {
        if (cam.pool_buffer(camera, i) == data) {
            return true;
        }
    }
    return false;
}

struct Run {
    std::vector<int64_t> t_ns;
    std::vector<uint64_t> sequence;
    int rc = 0; // the return code that ended the run
};

// Pulls captures until next() fails; checks each capture on the way.
Run drain(ReplayCamera& cam)
{
    Run run;
    REQUIRE(cam.start() == 0);
    Capture c;
    for (;;) {
        run.rc = cam.next(c, kNoWait);
        if (run.rc != 0) {
            break;
        }
        REQUIRE(c.cameras == cam.info().cameras);
        for (int k = 0; k < c.cameras; ++k) {
            const Frame& f = c.frames[static_cast<std::size_t>(k)];
            REQUIRE(f);
            CHECK(f.t_ns() == c.t_ns);
            CHECK(f.view().width == cam.info().width);
            CHECK(f.view().height == cam.info().height);
            CHECK(in_pool(cam, k, f.view().data));
        }
        run.t_ns.push_back(c.t_ns);
        run.sequence.push_back(c.sequence);
        c.reset();
    }
    return run;
}

std::vector<asl::IndexEntry> index_of(const std::string& recording, int camera = 0)
{
    const std::string path = recording + "/cam" + std::to_string(camera) + "/data.csv";
    const asl::IndexFile f = asl::parse_index(read_file(path), path);
    REQUIRE(f.problems.empty());
    return f.entries;
}

} // namespace

TEST_CASE("bundled mono recording")
{
    const std::string input = kRecordings + "/default";
    auto cam = open(options_for(input));
    const CameraInfo& info = cam->info();
    CHECK(info.name == input);
    CHECK(info.cameras == 1);
    CHECK(info.width == 640);
    CHECK(info.height == 480);
    CHECK(info.format == PixelFormat::Grey8);
    CHECK(info.rate_hz == 30.0);
    CHECK(info.calibration[0].known);
    CHECK(info.calibration[0].fx == 500.0);
    CHECK(cam->input_kind() == ReplayInput::Asl);
    CHECK(cam->capture_count() == kDefaultFrames);
    CHECK(replay_capture_count(*cam) == kDefaultFrames);
    CHECK(cam->state() == DeviceState::Configured);

    SUBCASE("timestamps, sequence, pixels")
    {
        const auto entries = index_of(input);
        REQUIRE(cam->start() == 0);
        CHECK(cam->state() == DeviceState::Streaming);
        Capture c;
        for (int i = 0; i < kDefaultFrames; ++i) {
            REQUIRE(cam->next(c, kNoWait) == 0);
            CHECK(c.t_ns == entries[static_cast<std::size_t>(i)].t_ns);
            CHECK(c.t_ns == 1700000000000000000 + static_cast<int64_t>(std::llround(i * 1e9 / 30)));
            CHECK(c.sequence == static_cast<uint64_t>(i));
            CHECK(c.frames[0].sequence() == static_cast<uint64_t>(i));
            CHECK(c.frames[0].view().format == PixelFormat::Grey8);
            const cv::Mat expected =
                cv::imread(input + "/cam0/data/" + entries[static_cast<std::size_t>(i)].filename, cv::IMREAD_UNCHANGED);
            CHECK(cv::norm(expected, c.frames[0].view().mat(), cv::NORM_INF) == 0);
        }
        CHECK(cam->next(c, kNoWait) == -ENODATA);
        CHECK(cam->next(c, kNoWait) == -ENODATA);
        const CameraCounters n = cam->counters();
        CHECK(n.captures == kDefaultFrames);
        CHECK(n.skipped == 0);
        CHECK(n.drops == 0);
        CHECK(n.errors == 0);
    }
    SUBCASE("zero copy and recycling")
    {
        REQUIRE(cam->start() == 0);
        CHECK(cam->pool_size() == 4);
        CHECK(cam->pool_free(0) == 4);
        Capture held[4];
        std::set<const uint8_t*> seen;
        for (Capture& h : held) {
            REQUIRE(cam->next(h, kNoWait) == 0);
            CHECK(in_pool(*cam, 0, h.frames[0].view().data));
            seen.insert(h.frames[0].view().data);
        }
        CHECK(seen.size() == 4);
        CHECK(cam->pool_free(0) == 0);
        // No free buffer: next() waits, then times out without losing the frame.
        Capture c;
        CHECK(cam->next(c, 20) == -EAGAIN);
        CHECK(cam->counters().timeouts == 1);
        // A shared handle keeps the buffer out of the pool.
        Frame extra = held[1].frames[0].share();
        const uint8_t* released = held[1].frames[0].view().data;
        held[1].reset();
        CHECK(cam->pool_free(0) == 0);
        extra.reset();
        CHECK(cam->pool_free(0) == 1);
        REQUIRE(cam->next(c, kNoWait) == 0);
        CHECK(c.frames[0].view().data == released);
        CHECK(c.sequence == 4); // the frame that timed out was not dropped
        CHECK(cam->counters().drops == 0);
        c.reset();
        for (Capture& h : held) {
            h.reset();
        }
        CHECK(cam->pool_free(0) == 4);
    }
    SUBCASE("next before start")
    {
        Capture c;
        CHECK(cam->next(c, kNoWait) == -EINVAL);
        CHECK(cam->last_error().find("state") != std::string::npos);
    }
    SUBCASE("stop and start keep the position")
    {
        REQUIRE(cam->start() == 0);
        Capture c;
        REQUIRE(cam->next(c, kNoWait) == 0);
        cam->stop();
        CHECK(cam->state() == DeviceState::Configured);
        REQUIRE(cam->start() == 0);
        REQUIRE(cam->next(c, kNoWait) == 0);
        CHECK(c.sequence == 1);
    }
}

TEST_CASE("bundled stereo recording")
{
    const std::string input = kRecordings + "/stereo";
    auto cam = open(options_for(input));
    CHECK(cam->info().cameras == 2);
    CHECK(cam->info().width == 320);
    CHECK(cam->info().height == 240);
    CHECK(cam->info().format == PixelFormat::Grey8);
    CHECK(cam->info().rate_hz == 20.0);
    CHECK(cam->info().calibration[1].T_BS[3] == doctest::Approx(0.1));
    CHECK(cam->capture_count() == kStereoPairs);
    const Run run = drain(*cam);
    CHECK(run.rc == -ENODATA);
    REQUIRE(run.t_ns.size() == kStereoPairs);
    const auto left = index_of(input, 0);
    const auto right = index_of(input, 1);
    for (std::size_t i = 0; i < run.t_ns.size(); ++i) {
        CHECK(run.t_ns[i] == left[i].t_ns);
        CHECK(run.t_ns[i] == right[i].t_ns);
    }
    CHECK(cam->counters().drops == 0);
}

TEST_CASE("stereo pairs by equal timestamps; unpaired frames are drops")
{
    TempDir tmp;
    const std::string rec = copy_recording("stereo", tmp);
    auto lines = lines_of(read_file(rec + "/cam1/data.csv"));
    lines.erase(lines.begin() + 6); // entry 5 (line 7) has no right image now
    write_file(rec + "/cam1/data.csv", join_lines(lines));
    auto cam = open(options_for(rec));
    CHECK(cam->capture_count() == kStereoPairs - 1);
    const Run run = drain(*cam);
    CHECK(run.t_ns.size() == kStereoPairs - 1);
    CHECK(cam->counters().drops == 1);
    CHECK(cam->counters().skipped == 0);
    CHECK(run.sequence[4] == 4);
    CHECK(run.sequence[5] == 6); // the gap of the drop
}

TEST_CASE("corrupt recordings under both policies")
{
    struct Case {
        const char* name;
        int entry; // 0-based entry of cam0 made corrupt (its line is entry + 2)
        const char* where; // expected in last_error()
        void (*corrupt)(const std::string& rec, const std::string& image, int line);
    };
    const Case cases[] = {
        {"missing image", 3, "cam0/data.csv:5",
            [](const std::string&, const std::string& image, int) { fs::remove(image); }},
        {"truncated image", 6, "cam0/data.csv:8",
            [](const std::string&, const std::string& image, int) {
                fs::resize_file(image, fs::file_size(image) / 2);
            }},
        {"empty image", 7, "cam0/data.csv:9",
            [](const std::string&, const std::string& image, int) { fs::resize_file(image, 0); }},
        {"not an image", 8, "cam0/data.csv:10",
            [](const std::string&, const std::string& image, int) { write_file(image, "this is not a PNG"); }},
        {"bad CSV line", 9, "cam0/data.csv:11",
            [](const std::string& rec, const std::string&, int line) {
                auto lines = lines_of(read_file(rec + "/cam0/data.csv"));
                lines[static_cast<std::size_t>(line - 1)] = "garbage without a comma";
                write_file(rec + "/cam0/data.csv", join_lines(lines));
            }},
        {"non-numeric timestamp", 10, "cam0/data.csv:12",
            [](const std::string& rec, const std::string&, int line) {
                auto lines = lines_of(read_file(rec + "/cam0/data.csv"));
                lines[static_cast<std::size_t>(line - 1)][0] = 'x';
                write_file(rec + "/cam0/data.csv", join_lines(lines));
            }},
        {"timestamp going backwards", 11, "cam0/data.csv:13",
            [](const std::string& rec, const std::string&, int line) {
                auto lines = lines_of(read_file(rec + "/cam0/data.csv"));
                // Point line 13 at the image of line 3: an existing file, an earlier timestamp.
                lines[static_cast<std::size_t>(line - 1)] = lines[2];
                write_file(rec + "/cam0/data.csv", join_lines(lines));
            }},
        {"duplicate timestamp", 12, "cam0/data.csv:14",
            [](const std::string& rec, const std::string&, int line) {
                auto lines = lines_of(read_file(rec + "/cam0/data.csv"));
                lines[static_cast<std::size_t>(line - 1)] = lines[static_cast<std::size_t>(line - 2)];
                write_file(rec + "/cam0/data.csv", join_lines(lines));
            }},
        {"image size differs", 14, "cam0/data.csv:16",
            [](const std::string&, const std::string& image, int) {
                REQUIRE(cv::imwrite(image, cv::Mat(240, 320, CV_8UC1, cv::Scalar(7))));
            }},
    };
    for (const Case& c : cases) {
        SUBCASE(c.name)
        {
            TempDir tmp;
            const std::string rec = copy_recording("default", tmp);
            const auto entries = index_of(rec);
            const std::string image = rec + "/cam0/data/" + entries[static_cast<std::size_t>(c.entry)].filename;
            c.corrupt(rec, image, c.entry + 2);

            SUBCASE("skip_corrupt")
            {
                auto cam = open(options_for(rec));
                const Run run = drain(*cam);
                CHECK(run.rc == -ENODATA);
                CHECK(run.t_ns.size() == kDefaultFrames - 1);
                CHECK(cam->counters().skipped == 1);
                CHECK(cam->counters().errors == 0);
                INFO(cam->last_error());
                CHECK(cam->last_error().find(c.where) != std::string::npos);
                for (std::size_t i = 1; i < run.t_ns.size(); ++i) {
                    CHECK(run.t_ns[i] > run.t_ns[i - 1]);
                }
            }
            SUBCASE("strict")
            {
                ReplayOptions o = options_for(rec);
                o.skip_corrupt = false;
                auto cam = open(o);
                const Run run = drain(*cam);
                CHECK(run.rc == -EIO);
                CHECK(run.t_ns.size() == static_cast<std::size_t>(c.entry));
                INFO(cam->last_error());
                CHECK(cam->last_error().find(c.where) != std::string::npos);
                CHECK(cam->state() == DeviceState::Faulted);
                CHECK(cam->counters().errors == 1);
                Capture again;
                CHECK(cam->next(again, kNoWait) == -EIO);
            }
        }
    }
}

TEST_CASE("a corrupt right image skips the pair and names cam1")
{
    TempDir tmp;
    const std::string rec = copy_recording("stereo", tmp);
    fs::remove(rec + "/cam1/data/" + index_of(rec, 1)[4].filename);
    auto cam = open(options_for(rec));
    const Run run = drain(*cam);
    CHECK(run.t_ns.size() == kStereoPairs - 1);
    CHECK(cam->counters().skipped == 1);
    INFO(cam->last_error());
    CHECK(cam->last_error().find("cam1/data.csv:6") != std::string::npos);
    ReplayOptions o = options_for(rec);
    o.skip_corrupt = false;
    auto strict = open(o);
    CHECK(drain(*strict).rc == -EIO);
    CHECK(strict->last_error().find("cam1/data.csv:6") != std::string::npos);
}

TEST_CASE("recordings as EuRoC writes them")
{
    TempDir tmp;
    const std::string rec = copy_recording("default", tmp);
    SUBCASE("CRLF and a space after the comma")
    {
        auto lines = lines_of(read_file(rec + "/cam0/data.csv"));
        for (std::size_t i = 1; i < lines.size(); ++i) {
            lines[i].insert(lines[i].find(',') + 1, " ");
        }
        write_file(rec + "/cam0/data.csv", join_lines(lines, "\r\n"));
        auto cam = open(options_for(rec));
        CHECK(drain(*cam).t_ns.size() == kDefaultFrames);
        CHECK(cam->counters().skipped == 0);
    }
    SUBCASE("a sequence folder with mav0/")
    {
        TempDir seq;
        fs::rename(rec, seq / "mav0");
        auto cam = open(options_for(seq.path()));
        CHECK(drain(*cam).t_ns.size() == kDefaultFrames);
    }
    SUBCASE("left-over .tmp files of a crashed writer are ignored")
    {
        write_file(rec + "/cam0/data/1700000000999999999.png.tmp", "half a png");
        auto cam = open(options_for(rec));
        CHECK(drain(*cam).t_ns.size() == kDefaultFrames);
        CHECK(cam->counters().skipped == 0);
    }
    SUBCASE("no sensor.yaml: rate from the timestamps")
    {
        fs::remove(rec + "/cam0/sensor.yaml");
        auto cam = open(options_for(rec));
        CHECK(cam->info().rate_hz == doctest::Approx(30.0).epsilon(1e-6));
        CHECK_FALSE(cam->info().calibration[0].known);
    }
    SUBCASE("broken sensor.yaml")
    {
        write_file(rec + "/cam0/sensor.yaml", "intrinsics: [1, 2]\n");
        auto cam = open(options_for(rec));
        CHECK(cam->last_error().find("sensor.yaml") != std::string::npos);
        CHECK_FALSE(cam->info().calibration[0].known);
        ReplayOptions o = options_for(rec);
        o.skip_corrupt = false;
        std::string why;
        CHECK(open_replay_camera(o, &why) == nullptr);
        CHECK(why.find("sensor.yaml: intrinsics") != std::string::npos);
    }
}

TEST_CASE("open failures name the path")
{
    TempDir tmp;
    fs::create_directories(tmp / "empty");
    fs::create_directories(tmp / "noimages/cam0");
    write_file(tmp / "noimages/cam0/data.csv", "#timestamp [ns],filename\n1,1.png\n");
    write_file(tmp / "notavideo.avi", "not a video at all");
    struct Case {
        const char* name = nullptr;
        ReplayOptions options;
        const char* why = nullptr;
    };
    ReplayOptions zero_buffers = options_for(kRecordings + "/default");
    zero_buffers.buffers = 0;
    const Case cases[] = {
        {"missing", options_for(tmp / "nope"), "nope: no such file or folder"},
        {"empty folder", options_for(tmp / "empty"), "empty: no cam0/data.csv"},
        {"no readable image", options_for(tmp / "noimages"), "noimages: no readable cam0 image"},
        {"not a video", options_for(tmp / "notavideo.avi"), "notavideo.avi"},
        {"no input", options_for(""), "not set"},
        {"zero buffers", zero_buffers, "buffers"},
    };
    for (const Case& c : cases) {
        SUBCASE(c.name)
        {
            std::string why;
            CHECK(open_replay_camera(c.options, &why) == nullptr);
            INFO(why);
            CHECK(why.find(c.why) != std::string::npos);
        }
    }
}

TEST_CASE("loop, max_frames and preload")
{
    const std::string input = kRecordings + "/default";
    SUBCASE("max_frames")
    {
        ReplayOptions o = options_for(input);
        o.max_frames = 7;
        auto cam = open(o);
        CHECK(cam->capture_count() == 7);
        const Run run = drain(*cam);
        CHECK(run.rc == -ENODATA);
        CHECK(run.t_ns.size() == 7);
    }
    SUBCASE("loop keeps timestamps increasing")
    {
        ReplayOptions o = options_for(input);
        o.loop = true;
        o.max_frames = 2 * kDefaultFrames + 5;
        auto cam = open(o);
        CHECK(cam->capture_count() == o.max_frames);
        const Run run = drain(*cam);
        CHECK(run.rc == -ENODATA);
        REQUIRE(run.t_ns.size() == static_cast<std::size_t>(o.max_frames));
        for (std::size_t i = 1; i < run.t_ns.size(); ++i) {
            CHECK(run.t_ns[i] > run.t_ns[i - 1]);
            CHECK(run.sequence[i] == run.sequence[i - 1] + 1);
        }
        const int64_t period = run.t_ns[1] - run.t_ns[0];
        CHECK(std::llabs(run.t_ns[kDefaultFrames] - run.t_ns[kDefaultFrames - 1] - period) <= 1);
    }
    SUBCASE("preload gives the same frames")
    {
        ReplayOptions o = options_for(input);
        auto plain = open(o);
        o.preload = true;
        auto pre = open(o);
        CHECK(pre->capture_count() == kDefaultFrames);
        REQUIRE(plain->start() == 0);
        REQUIRE(pre->start() == 0);
        Capture a;
        Capture b;
        for (int i = 0; i < kDefaultFrames; ++i) {
            REQUIRE(plain->next(a, kNoWait) == 0);
            REQUIRE(pre->next(b, kNoWait) == 0);
            CHECK(a.t_ns == b.t_ns);
            CHECK(in_pool(*pre, 0, b.frames[0].view().data));
            CHECK(cv::norm(a.frames[0].view().mat(), b.frames[0].view().mat(), cv::NORM_INF) == 0);
        }
        CHECK(pre->next(b, kNoWait) == -ENODATA);
    }
    SUBCASE("preload finds corrupt images at open, the same policy applies")
    {
        TempDir tmp;
        const std::string rec = copy_recording("default", tmp);
        fs::remove(rec + "/cam0/data/" + index_of(rec)[2].filename);
        ReplayOptions o = options_for(rec);
        o.preload = true;
        auto cam = open(o);
        CHECK(cam->capture_count() == kDefaultFrames - 1);
        CHECK(drain(*cam).t_ns.size() == kDefaultFrames - 1);
        CHECK(cam->counters().skipped == 1);
        CHECK(cam->last_error().find("cam0/data.csv:4") != std::string::npos);
        o.skip_corrupt = false;
        auto strict = open(o);
        const Run run = drain(*strict);
        CHECK(run.rc == -EIO);
        CHECK(run.t_ns.size() == 2);
    }
}

TEST_CASE("realtime pacing follows the recorded timestamps")
{
    using Clock = std::chrono::steady_clock;
    ReplayOptions o = options_for(kRecordings + "/default");
    o.max_frames = 10;
    // The same frames as fast as possible: what reading and decoding alone take here (much more under
    // qemu-user emulation than natively), which pacing cannot make shorter.
    double unpaced_s = 0.0;
    {
        auto fast = open(o);
        REQUIRE(fast->start() == 0);
        Capture c;
        const auto t0 = Clock::now();
        while (fast->next(c, kNoWait) == 0) {
        }
        unpaced_s = std::chrono::duration<double>(Clock::now() - t0).count();
    }
    o.realtime = true;
    auto cam = open(o);
    REQUIRE(cam->start() == 0);
    Capture c;
    REQUIRE(cam->next(c, kNoWait) == 0); // at once; its return is the pacing origin
    const auto t0 = Clock::now();
    const int64_t first_ns = c.t_ns;
    // The next frame is due in 33 ms: a 5 ms timeout expires first.
    CHECK(cam->next(c, 5) == -EAGAIN);
    CHECK(cam->counters().timeouts == 1);
    int64_t last_ns = first_ns;
    for (int i = 1; i < 10; ++i) {
        REQUIRE(cam->next(c, kNoWait) == 0);
        last_ns = c.t_ns;
    }
    const double elapsed_s = std::chrono::duration<double>(Clock::now() - t0).count();
    const double recorded_s = static_cast<double>(last_ns - first_ns) * 1e-9; // 0.3 s
    CHECK(elapsed_s >= recorded_s - 0.002);
    CAPTURE(unpaced_s);
    CHECK(elapsed_s <= recorded_s + unpaced_s + 0.5); // generous: CI machines are loaded
    CHECK(cam->next(c, kNoWait) == -ENODATA);
}
