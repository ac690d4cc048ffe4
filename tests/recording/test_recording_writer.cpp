// RecordingWriter: round trips through the replay camera, refusals, and crash safety under kill -9.
#include "camera/replay_camera.h"
#include "helpers.h"
#include "recording/asl.h"
#include "recording/writer.h"

#include <sys/wait.h>

#include <doctest/doctest.h>
#include <opencv2/imgcodecs.hpp>

#include <chrono>
#include <random>
#include <signal.h>
#include <thread>
#include <unistd.h>

using namespace ocellus;
using namespace ocellus::test;

namespace {

constexpr int kNoWait = 1000;
constexpr int64_t kT0 = 1700000000000000000;
constexpr int64_t kPeriodNs = 33'333'333;

cv::Mat pattern(int width, int height, int type, int i)
{
    cv::Mat m(height, width, type);
    cv::RNG rng(static_cast<uint64_t>(1000 + i));
    if (m.depth() == CV_16U) {
        rng.fill(m, cv::RNG::UNIFORM, 0, 65536);
    } else {
        rng.fill(m, cv::RNG::UNIFORM, 0, 256);
    }
    return m;
}

PixelFormat format_of(int type)
{
    return type == CV_8UC3 ? PixelFormat::Bgr8 : type == CV_16UC1 ? PixelFormat::Grey16 : PixelFormat::Grey8;
}

// A capture whose frames hold copies of `images`, from `pool`.
Capture capture_of(FramePool& pool, const std::vector<cv::Mat>& images, uint64_t sequence, int64_t t_ns)
{
    Capture c;
    for (std::size_t k = 0; k < images.size(); ++k) {
        cv::Mat pixels;
        c.frames[k] = pool.acquire(&pixels, sequence, t_ns);
        REQUIRE(c.frames[k]);
        images[k].copyTo(pixels);
    }
    c.cameras = static_cast<int>(images.size());
    c.sequence = sequence;
    c.t_ns = t_ns;
    return c;
}

CameraInfo info_for(int cameras, int width, int height, int type)
{
    CameraInfo info;
    info.name = "test";
    info.cameras = cameras;
    info.width = width;
    info.height = height;
    info.format = format_of(type);
    info.rate_hz = 30.0;
    for (int c = 0; c < cameras; ++c) {
        info.calibration[c].known = true;
        info.calibration[c].fx = 400.0 + c;
        info.calibration[c].fy = 401.0;
        info.calibration[c].cx = width / 2.0;
        info.calibration[c].cy = height / 2.0;
        info.calibration[c].distortion[0] = -0.2;
    }
    info.calibration[1].T_BS[3] = 0.12;
    return info;
}

} // namespace

TEST_CASE("write then replay gives identical pixels")
{
    struct Case {
        const char* name;
        int cameras;
        int type;
    };
    const Case cases[] = {
        {"mono grey", 1, CV_8UC1},
        {"mono colour", 1, CV_8UC3},
        {"mono 16-bit", 1, CV_16UC1},
        {"stereo grey", 2, CV_8UC1},
    };
    constexpr int kWidth = 64;
    constexpr int kHeight = 48;
    constexpr int kFrames = 6;
    for (const Case& c : cases) {
        SUBCASE(c.name)
        {
            TempDir tmp;
            const std::string dir = tmp / "rec";
            std::string why;
            const CameraInfo info = info_for(c.cameras, kWidth, kHeight, c.type);
            auto w = RecordingWriter::create(dir, info, true, &why);
            REQUIRE_MESSAGE(w != nullptr, why);
            FramePool pool(2, kWidth, kHeight, format_of(c.type));
            std::vector<std::vector<cv::Mat>> written;
            for (int i = 0; i < kFrames; ++i) {
                std::vector<cv::Mat> images;
                for (int k = 0; k < c.cameras; ++k) {
                    images.push_back(pattern(kWidth, kHeight, c.type, i * 2 + k));
                }
                REQUIRE(w->write(capture_of(pool, images, static_cast<uint64_t>(i), kT0 + i * kPeriodNs)) == 0);
                written.push_back(images);
            }
            CHECK(w->counters().captures == kFrames);
            CHECK(w->counters().images == static_cast<uint64_t>(kFrames * c.cameras));
            CHECK(w->counters().errors == 0);
            w.reset();

            ReplayOptions o;
            o.input = dir;
            o.skip_corrupt = false;
            auto cam = open_replay_camera(o, &why);
            REQUIRE_MESSAGE(cam != nullptr, why);
            CHECK(cam->info().cameras == c.cameras);
            CHECK(cam->info().format == format_of(c.type));
            CHECK(cam->info().rate_hz == 30.0);
            CHECK(cam->info().calibration[0].fx == 400.0);
            CHECK(cam->info().calibration[0].distortion[0] == -0.2);
            if (c.cameras == 2) {
                CHECK(cam->info().calibration[1].fx == 401.0);
                CHECK(cam->info().calibration[1].T_BS[3] == 0.12);
            }
            REQUIRE(cam->start() == 0);
            Capture got;
            for (int i = 0; i < kFrames; ++i) {
                REQUIRE(cam->next(got, kNoWait) == 0);
                CHECK(got.t_ns == kT0 + i * kPeriodNs);
                for (int k = 0; k < c.cameras; ++k) {
                    const cv::Mat m = got.frames[static_cast<std::size_t>(k)].view().mat();
                    CHECK(cv::norm(
                              written[static_cast<std::size_t>(i)][static_cast<std::size_t>(k)], m, cv::NORM_INF) == 0);
                }
            }
            CHECK(cam->next(got, kNoWait) == -ENODATA);
        }
    }
}

TEST_CASE("odometry and gpio rows")
{
    TempDir tmp;
    std::string why;
    auto w = RecordingWriter::create(tmp / "rec", info_for(1, 8, 8, CV_8UC1), false, &why);
    REQUIRE(w != nullptr);
    CHECK_FALSE(fs::exists(tmp / "rec/odometry.csv")); // created on first use
    REQUIRE(w->write_odometry({10, 0.5, -0.25}) == 0);
    REQUIRE(w->write_odometry({20, 0.75, 0.125}) == 0);
    CHECK(w->write_odometry({20, 1.0, 0.0}) == -EINVAL);
    REQUIRE(w->write_gpio({10, 17, 1}) == 0);
    REQUIRE(w->write_gpio({10, 22, 0}) == 0); // same instant, other line
    CHECK(w->write_gpio({9, 17, 0}) == -EINVAL);
    CHECK(w->counters().odometry == 2);
    CHECK(w->counters().gpio == 2);
    CHECK(w->counters().errors == 2);

    const asl::OdometryFile odo = asl::parse_odometry(read_file(tmp / "rec/odometry.csv"), "odometry.csv");
    CHECK(odo.problems.empty());
    REQUIRE(odo.samples.size() == 2);
    CHECK(odo.samples[1].v_mps == 0.75);
    CHECK(odo.samples[1].omega_radps == 0.125);
    const asl::GpioFile gpio = asl::parse_gpio(read_file(tmp / "rec/gpio.csv"), "gpio.csv");
    CHECK(gpio.problems.empty());
    REQUIRE(gpio.events.size() == 2);
    CHECK(gpio.events[1].line == 22);
    CHECK(read_file(tmp / "rec/odometry.csv").rfind("#timestamp [ns],v [m/s],omega [rad/s]\n", 0) == 0);
}

TEST_CASE("the writer refuses what would damage a recording")
{
    TempDir tmp;
    std::string why;
    SUBCASE("a non-empty folder is never overwritten")
    {
        fs::create_directories(tmp / "rec");
        write_file(tmp / "rec/keep.txt", "precious");
        CHECK(RecordingWriter::create(tmp / "rec", info_for(1, 8, 8, CV_8UC1), false, &why) == nullptr);
        CHECK(why.find("not empty") != std::string::npos);
        CHECK(why.find(tmp / "rec") != std::string::npos);
        CHECK(read_file(tmp / "rec/keep.txt") == "precious");
    }
    SUBCASE("an existing empty folder is fine")
    {
        fs::create_directories(tmp / "rec");
        CHECK(RecordingWriter::create(tmp / "rec", info_for(1, 8, 8, CV_8UC1), false, &why) != nullptr);
    }
    SUBCASE("a file in the way")
    {
        write_file(tmp / "rec", "x");
        CHECK(RecordingWriter::create(tmp / "rec", info_for(1, 8, 8, CV_8UC1), false, &why) == nullptr);
        CHECK(why.find("not a folder") != std::string::npos);
    }
    SUBCASE("timestamps must increase, frames must be there")
    {
        auto w = RecordingWriter::create(tmp / "rec", info_for(2, 8, 8, CV_8UC1), false, &why);
        REQUIRE(w != nullptr);
        FramePool pool(4, 8, 8, PixelFormat::Grey8);
        const cv::Mat img = pattern(8, 8, CV_8UC1, 0);
        REQUIRE(w->write(capture_of(pool, {img, img}, 0, 100)) == 0);
        CHECK(w->write(capture_of(pool, {img, img}, 1, 100)) == -EINVAL);
        CHECK(w->write(capture_of(pool, {img, img}, 1, 50)) == -EINVAL);
        CHECK(w->counters().out_of_order == 2);
        CHECK(w->write(capture_of(pool, {img}, 1, 200)) == -EINVAL); // stereo recording, one frame
        CHECK(w->counters().captures == 1);
        const asl::IndexFile idx = asl::parse_index(read_file(tmp / "rec/cam1/data.csv"), "cam1/data.csv");
        CHECK(idx.problems.empty());
        CHECK(idx.entries.size() == 1);
    }
}

TEST_CASE("kill -9 at any moment leaves only complete frames in the index")
{
    constexpr int kRounds = 5;
    constexpr int kWidth = 320;
    constexpr int kHeight = 240;
    std::random_device entropy;
    std::mt19937 rng(entropy());
    std::uniform_int_distribution<int> delay_ms(30, 200);
    TempDir tmp;
    std::size_t total = 0;
    for (int round = 0; round < kRounds; ++round) {
        const std::string dir = tmp / ("round" + std::to_string(round));
        const int delay = delay_ms(rng);
        const bool fsync = round % 2 == 1;
        int ready[2] = {-1, -1};
        REQUIRE(::pipe(ready) == 0);
        const pid_t child = ::fork();
        REQUIRE(child >= 0);
        if (child == 0) {
            ::close(ready[0]);
            // The child writes as fast as it can until it is killed; it never returns into doctest.
            std::string why;
            auto w = RecordingWriter::create(dir, info_for(1, kWidth, kHeight, CV_8UC1), fsync, &why);
            if (!w) {
                ::_exit(2);
            }
            FramePool pool(1, kWidth, kHeight, PixelFormat::Grey8);
            for (int i = 0; i < 1'000'000; ++i) {
                Capture c;
                cv::Mat pixels;
                c.frames[0] = pool.acquire(&pixels, static_cast<uint64_t>(i), kT0 + i * kPeriodNs);
                pixels.setTo(cv::Scalar(i % 256));
                pixels.row(0).setTo(cv::Scalar(255 - i % 256));
                c.cameras = 1;
                c.t_ns = kT0 + i * kPeriodNs;
                if (w->write(c) != 0) {
                    ::_exit(3);
                }
                if (i == 0) {
                    // Started: OpenCV's codecs are initialised and one frame is in. The kill lands
                    // at a random moment of the steady writing that follows.
                    const char byte = 1;
                    (void)!::write(ready[1], &byte, 1);
                    ::close(ready[1]);
                }
            }
            ::_exit(0);
        }
        ::close(ready[1]);
        char byte = 0;
        const ssize_t started = ::read(ready[0], &byte, 1);
        ::close(ready[0]);
        if (started != 1) {
            ::kill(child, SIGKILL); // never leave a writer running behind a failed test
            ::waitpid(child, nullptr, 0);
        }
        REQUIRE(started == 1);
        std::this_thread::sleep_for(std::chrono::milliseconds(delay));
        REQUIRE(::kill(child, SIGKILL) == 0);
        int status = 0;
        REQUIRE(::waitpid(child, &status, 0) == child);
        REQUIRE(WIFSIGNALED(status));
        CHECK(WTERMSIG(status) == SIGKILL);

        INFO("round " << round << ", killed after " << delay << " ms, fsync " << fsync);
        const std::string index_path = dir + "/cam0/data.csv";
        const asl::IndexFile idx = asl::parse_index(read_file(index_path), index_path);
        for (const asl::Problem& p : idx.problems) {
            FAIL_CHECK(p.to_string());
        }
        for (const asl::IndexEntry& e : idx.entries) {
            const std::string image = dir + "/cam0/data/" + e.filename;
            REQUIRE_MESSAGE(fs::exists(image), image);
            const cv::Mat m = cv::imread(image, cv::IMREAD_UNCHANGED);
            REQUIRE_MESSAGE(!m.empty(), image);
            CHECK(m.cols == kWidth);
            CHECK(m.rows == kHeight);
            const int i = static_cast<int>((e.t_ns - kT0) / kPeriodNs);
            CHECK(m.at<uint8_t>(kHeight - 1, kWidth - 1) == i % 256);
            CHECK(m.at<uint8_t>(0, 0) == 255 - i % 256);
        }
        CHECK(!idx.entries.empty());
        total += idx.entries.size();
        MESSAGE(
            "round " << round << ": killed after " << delay << " ms with " << idx.entries.size() << " frames indexed");

        // The replay camera agrees, strictly: every indexed frame replays, *.tmp is ignored.
        if (!idx.entries.empty()) {
            ReplayOptions o;
            o.input = dir;
            o.skip_corrupt = false;
            std::string why;
            auto cam = open_replay_camera(o, &why);
            REQUIRE_MESSAGE(cam != nullptr, why);
            REQUIRE(cam->start() == 0);
            Capture c;
            std::size_t n = 0;
            int rc = 0;
            while ((rc = cam->next(c, kNoWait)) == 0) {
                ++n;
                c.reset();
            }
            CHECK_MESSAGE(rc == -ENODATA, cam->last_error());
            CHECK(n == idx.entries.size());
        }
    }
    CHECK(total > 0);
}
