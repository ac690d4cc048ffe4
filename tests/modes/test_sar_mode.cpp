// The `sar` mode on the bundled recording (tests/data/recordings/sar: graf1.png moving in 3D over a desk
// while a hand sweeps over up to 56 % of it) with config/sar.toml: committed expected output, two
// replays bit-identical, the corners against the POT ground truth, the projector-enable line through
// the simulated GPIO backend, the projection on the file display checked against the camera image, a
// calibrated projector, the live (threaded) detection stage, and the configurations it refuses.
//
// To re-create the expected output after an intended change (in the tracker too):
//   OCELLUS_UPDATE_EXPECTED=1 <build>/tests/test_sar_mode -tc="sar replay matches*"
// and review the diff of tests/data/expected/sar_default.json.

#include "camera/replay_camera.h"
#include "config/config.h"
#include "display/file_display.h"
#include "gpio/sim_gpio.h"
#include "modes/modes.h"
#include "modes/sar.h"
#include "runtime/pipeline.h"
#include "runtime/signals.h"
#include "mode_replay.h"
#include "temp_folder.h"

#include <doctest/doctest.h>
#include <nlohmann/json.hpp>

#include <opencv2/calib3d.hpp>
#include <opencv2/core/persistence.hpp>
#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>

#include <algorithm>
#include <cmath>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <memory>
#include <sstream>
#include <string>
#include <vector>

using namespace ocellus;
namespace fs = std::filesystem;

namespace {

const std::string kConfig = std::string(OCELLUS_SOURCE_DIR) + "/config/sar.toml";
const std::string kRecording = std::string(OCELLUS_TEST_DATA) + "/recordings/sar";
const std::string kExpected = std::string(OCELLUS_TEST_DATA) + "/expected/sar_default.json";
constexpr std::size_t kFrames = 30;

using test::TempFolder;

Config sar_config(const fs::path& display_folder)
{
    Config config = test::load_mode_config(kConfig);
    config.display.backend = "file";
    config.display.file = (display_folder / "projector-{n}.png").string();
    return config;
}

std::vector<std::array<cv::Point2f, 4>> ground_truth()
{
    std::ifstream in(kRecording + "/groundtruth.txt");
    std::vector<std::array<cv::Point2f, 4>> out;
    std::string line;
    while (std::getline(in, line)) {
        std::istringstream ss(line);
        std::array<cv::Point2f, 4> c {};
        for (cv::Point2f& p : c) {
            ss >> p.x >> p.y;
        }
        REQUIRE(ss);
        out.push_back(c);
    }
    return out;
}

std::vector<double> occlusion()
{
    std::ifstream in(kRecording + "/occlusion.txt");
    std::vector<double> out;
    for (double v = 0; in >> v;) {
        out.push_back(v);
    }
    return out;
}

double corner_rms_px(const std::array<cv::Point2f, 4>& a, const std::array<cv::Point2f, 4>& b)
{
    double s = 0;
    for (std::size_t i = 0; i < 4; ++i) {
        const cv::Point2f d = a[i] - b[i];
        s += static_cast<double>(d.x) * d.x + static_cast<double>(d.y) * d.y;
    }
    return std::sqrt(s / 4.0);
}

// A replay that keeps the processor (its display and GPIO lines) for inspection.
struct KeptRun {
    std::unique_ptr<SarProcessor> processor = std::make_unique<SarProcessor>();
    PipelineResult result;
};

// Live runs are paced at the recording's rate, as a camera delivers, so that the worker's detections
// reach the tracker in time even in a slow (sanitizer) build.
void replay_keep(const Config& config, bool deterministic, KeptRun* run)
{
    clear_stop_request();
    ReplayOptions options;
    options.input = config.camera.input;
    options.realtime = !deterministic;
    std::string why;
    std::unique_ptr<Camera> camera = open_replay_camera(options, &why);
    REQUIRE_MESSAGE(camera, why);
    ProcessorContext context;
    context.deterministic = deterministic;
    context.expected_frames = std::max<int64_t>(0, replay_capture_count(*camera));
    REQUIRE_MESSAGE(run->processor->configure(config, camera->info(), context, &why), why);
    PipelineOptions po;
    po.deterministic = deterministic;
    Notifier notifier;
    run_pipeline(*camera, *run->processor, po, notifier, &run->result);
}

CameraInfo recording_camera()
{
    CameraInfo info;
    info.name = kRecording;
    info.width = 640;
    info.height = 480;
    info.format = PixelFormat::Grey8;
    info.calibration[0].known = true;
    info.calibration[0].fx = info.calibration[0].fy = 600;
    info.calibration[0].cx = 320;
    info.calibration[0].cy = 240;
    return info;
}

void write_projector_yaml(const fs::path& path, int width, int height, const cv::Matx33d& K, const cv::Matx44d& T)
{
    cv::FileStorage fs(path.string(), cv::FileStorage::WRITE);
    fs << "projector_width" << width << "projector_height" << height << "projector_matrix" << cv::Mat(K)
       << "T_proj_from_cam" << cv::Mat(T);
}

// What the recording shows: the object found at the first detection, its corners within a few pixels of
// the ground truth while it is clear of the hand, and kept on many frames under 20-56 % occlusion.
void check_against_ground_truth(const nlohmann::json& results)
{
    const auto truth = ground_truth();
    const auto hidden = occlusion();
    REQUIRE(truth.size() == kFrames);
    REQUIRE(hidden.size() == kFrames);
    const auto& frames = results["frames"];
    REQUIRE(frames.size() == kFrames);
    // The first detection runs on frame 0 and arrives sar.detect_delay_frames = 2 frames later.
    CHECK(frames[0]["tracking"] == false);
    CHECK(frames[0]["detection_started"] == true);
    CHECK(frames[2]["detection_arrived"] == true);
    CHECK(frames[2]["tracking"] == true);
    std::vector<double> errors;
    int tracked_clear = 0;
    int tracked_hidden = 0;
    for (std::size_t i = 0; i < kFrames; ++i) {
        CAPTURE(i);
        if (frames[i]["tracking"] != true) {
            continue;
        }
        std::array<cv::Point2f, 4> c {};
        for (std::size_t k = 0; k < 4; ++k) {
            c[k] = {frames[i]["corners_px"][k][0].get<float>(), frames[i]["corners_px"][k][1].get<float>()};
        }
        const double e = corner_rms_px(c, truth[i]);
        errors.push_back(e);
        CAPTURE(hidden[i]);
        if (hidden[i] < 0.2) {
            CHECK(e < 5.0); // the object mostly visible: a few pixels at most
            ++tracked_clear;
        } else {
            ++tracked_hidden;
        }
    }
    std::sort(errors.begin(), errors.end());
    REQUIRE(!errors.empty());
    CHECK(errors[errors.size() / 2] < 2.0); // median over every tracked frame
    CHECK(tracked_clear >= 14); // frames 2..16 are clear of the hand
    CHECK(tracked_hidden >= 6); // and the object is kept under 20-56 % occlusion on many frames
    const auto& counters = results["counters"];
    CHECK(counters["frames_tracked"].get<int>() + counters["frames_lost"].get<int>() == static_cast<int>(kFrames));
    CHECK(counters["detections_run"].get<int>() >= 3); // start-up, every 10 frames, after the losses
    CHECK(counters["detections_applied"].get<int>() >= 2);
    CHECK(counters["features_added"].get<int>() > 100);
    CHECK(counters["duplicates"].get<int>() > 0);
    // The adaptive threshold was recomputed (interval_frames = 10 in config/sar.toml).
    CHECK(frames[kFrames - 1]["t_nor"].get<double>() != doctest::Approx(0.01));
}

} // namespace

TEST_CASE("sar replay matches the committed expected output and the ground truth, twice bit-identical")
{
    TempFolder out("ocellus_test_sar_expected");
    const Config config = sar_config(out.path);
    const test::ModeRun a = test::replay_mode<SarProcessor>(config);
    REQUIRE(a.result.ok);
    REQUIRE(a.results["frames"].size() == kFrames);
    const test::ModeRun b = test::replay_mode<SarProcessor>(config);
    CHECK(a.digest == b.digest);
    CHECK(a.results["frames"].dump() == b.results["frames"].dump());
    CHECK(a.results["counters"] == b.results["counters"]);
    check_against_ground_truth(a.results);

    nlohmann::json deterministic = a.results;
    deterministic.erase("display"); // names the temporary folder
    const nlohmann::json expected = test::expected_output(kExpected, deterministic);
    CHECK(deterministic["counters"] == expected["counters"]);
    CHECK(deterministic["object_features"] == expected["object_features"]);
    CHECK(deterministic["detect_delay_frames"] == expected["detect_delay_frames"]);
    const auto& got = deterministic["frames"];
    const auto& want = expected["frames"];
    REQUIRE(got.size() == want.size());
    for (std::size_t i = 0; i < got.size(); ++i) {
        CAPTURE(i);
        for (const char* key : {"t_ns", "frame", "tracking", "features", "added", "duplicates", "pose_ok", "projector",
                 "detection_started", "detection_arrived", "display_frame"}) {
            CAPTURE(key);
            CHECK(got[i][key] == want[i][key]);
        }
        for (const char* key : {"threshold_px", "t_nor"}) {
            CAPTURE(key);
            CHECK(got[i][key].get<double>() == doctest::Approx(want[i][key].get<double>()).epsilon(1e-6));
        }
        REQUIRE(got[i].contains("corners_px") == want[i].contains("corners_px"));
        if (got[i].contains("corners_px")) {
            for (std::size_t k = 0; k < 4; ++k) {
                for (std::size_t j = 0; j < 2; ++j) {
                    CHECK(got[i]["corners_px"][k][j].get<double>() ==
                        doctest::Approx(want[i]["corners_px"][k][j].get<double>()).epsilon(1e-6));
                }
            }
        }
        REQUIRE(got[i].contains("cam_t_m") == want[i].contains("cam_t_m"));
        if (got[i].contains("cam_t_m")) {
            for (const char* key : {"cam_t_m", "cam_r_rad", "proj_t_m", "proj_r_rad"}) {
                CAPTURE(key);
                for (std::size_t k = 0; k < 3; ++k) {
                    CHECK(got[i][key][k].get<double>() == doctest::Approx(want[i][key][k].get<double>()).epsilon(1e-6));
                }
            }
        }
    }
}

TEST_CASE("the projector-enable line follows tracking and the display shows the projection")
{
    TempFolder out("ocellus_test_sar_projector");
    Config config = sar_config(out.path);
    config.gpio.projector_active_low = true;
    KeptRun run;
    replay_keep(config, true, &run);
    REQUIRE(run.result.ok);
    SarProcessor& p = *run.processor;
    const nlohmann::json results = p.results();
    const auto& frames = results["frames"];
    REQUIRE(frames.size() == kFrames);

    // The line is on exactly on the frames with a pose whose projection reached the display, and every
    // change of it is one write to the line.
    int transitions_on = 0;
    int transitions_off = 0;
    bool on = false;
    for (std::size_t i = 0; i < kFrames; ++i) {
        CAPTURE(i);
        const bool want = frames[i]["tracking"] == true && frames[i]["pose_ok"] == true;
        CHECK(frames[i]["projector"] == want);
        CHECK((frames[i]["display_frame"].get<int>() >= 0) == want);
        transitions_on += want && !on;
        transitions_off += !want && on;
        on = want;
    }
    CHECK(transitions_on >= 1);
    // stop() turned it off: the last frame's state plus one edge when it was on.
    CHECK(p.counters().projector_enables == static_cast<uint64_t>(transitions_on));
    CHECK(p.counters().projector_disables == static_cast<uint64_t>(transitions_off + (on ? 1 : 0)));
    CHECK_FALSE(p.projector_on());
    REQUIRE(p.gpio() != nullptr);
    auto* sim = dynamic_cast<SimGpioLines*>(p.gpio());
    REQUIRE(sim != nullptr);
    bool active = true;
    CHECK(sim->get(p.projector_line(), active) == 0);
    CHECK_FALSE(active);
    CHECK(sim->physical_level(p.projector_line())); // active low: inactive is high
    CHECK(sim->counters().writes == p.counters().projector_enables + p.counters().projector_disables);

    // The display got a frame per projection plus the black frames at the losses and at stop.
    REQUIRE(p.display() != nullptr);
    const uint64_t shown = p.display()->counters().frames;
    CHECK(shown == p.counters().display_frames);
    CHECK(p.counters().display_errors == 0);
    CHECK(shown >= 20);
    CHECK(p.display()->info().width == 640);
    CHECK(p.display()->info().height == 480);
    CHECK(fs::exists(out.path / ("projector-" + std::to_string(shown - 1) + ".png")));
    const cv::Mat last = cv::imread((out.path / ("projector-" + std::to_string(shown - 1) + ".png")).string());
    REQUIRE(!last.empty());
    CHECK(cv::countNonZero(last.reshape(1)) == 0); // black after stop

    // With the default projector (at the camera, the camera's intrinsics) the projection of a clear
    // frame lies on the object's image: inside the true outline the projected object and the camera
    // frame agree to a few grey levels, while the projection of the next frame does not line up.
    const auto truth = ground_truth();
    const int frame = 8;
    const int64_t shown_at = frames[frame]["display_frame"].get<int64_t>();
    REQUIRE(shown_at >= 0);
    const cv::Mat projection =
        cv::imread((out.path / ("projector-" + std::to_string(shown_at) + ".png")).string(), cv::IMREAD_GRAYSCALE);
    REQUIRE(!projection.empty());
    std::vector<std::string> camera_frames;
    for (const auto& e : fs::directory_iterator(kRecording + "/cam0/data")) {
        camera_frames.push_back(e.path().string());
    }
    std::sort(camera_frames.begin(), camera_frames.end());
    REQUIRE(camera_frames.size() == kFrames);
    const auto mean_difference = [&](int camera_frame) {
        const cv::Mat image = cv::imread(camera_frames[static_cast<std::size_t>(camera_frame)], cv::IMREAD_GRAYSCALE);
        REQUIRE(!image.empty());
        // The true outline shrunk by a quarter about its centre (away from the edges and the hand).
        std::vector<cv::Point> inner;
        cv::Point2f centre(0, 0);
        for (const cv::Point2f& c : truth[static_cast<std::size_t>(frame)]) {
            centre += 0.25f * c;
        }
        for (const cv::Point2f& c : truth[static_cast<std::size_t>(frame)]) {
            inner.emplace_back(centre + 0.75f * (c - centre));
        }
        cv::Mat mask = cv::Mat::zeros(image.size(), CV_8UC1);
        cv::fillConvexPoly(mask, inner, cv::Scalar(255));
        cv::Mat diff;
        cv::absdiff(image, projection, diff);
        return cv::mean(diff, mask)[0];
    };
    const double same = mean_difference(frame);
    const double later = mean_difference(frame + 6);
    CAPTURE(same);
    CAPTURE(later);
    CHECK(same < 8.0);
    CHECK(later > 2.0 * same);
}

TEST_CASE("a calibrated projector: its resolution, intrinsics and X = T_proj_from_cam")
{
    TempFolder out("ocellus_test_sar_calibrated");
    const cv::Matx33d K(900, 0, 400, 0, 900, 300, 0, 0, 1);
    cv::Matx33d R;
    cv::Rodrigues(cv::Vec3d(0.0, 0.1, 0.02), R);
    const cv::Matx44d X(R(0, 0), R(0, 1), R(0, 2), -0.12, R(1, 0), R(1, 1), R(1, 2), 0.01, R(2, 0), R(2, 1), R(2, 2),
        0.02, 0, 0, 0, 1);
    write_projector_yaml(out.path / "projector.yaml", 800, 600, K, X);
    Config config = sar_config(out.path);
    config.sar.projector_calibration = (out.path / "projector.yaml").string();
    KeptRun run;
    replay_keep(config, true, &run);
    REQUIRE(run.result.ok);
    const SarProcessor& p = *run.processor;
    CHECK(p.geometry().projector_width == 800);
    CHECK(p.geometry().projector_height == 600);
    REQUIRE(p.display() != nullptr);
    CHECK(p.display()->info().width == 800);
    CHECK(p.display()->info().height == 600);
    int checked = 0;
    for (const SarFrameResult& f : p.frames()) {
        if (!f.pose_ok) {
            continue;
        }
        // The projector pose is X X_w.
        const cv::Vec3d t = R * f.T_cam_from_world.t + cv::Vec3d(-0.12, 0.01, 0.02);
        CHECK(cv::norm(f.T_proj_from_world.t - t) < 1e-9);
        CHECK(cv::norm(f.T_proj_from_world.R - R * f.T_cam_from_world.R, cv::NORM_INF) < 1e-9);
        ++checked;
    }
    CHECK(checked >= 20);
}

TEST_CASE("live: the detection step runs on the worker thread as fast as it can")
{
    TempFolder out("ocellus_test_sar_live");
    Config config = sar_config(out.path);
    config.display.backend = "none";
    config.gpio.projector_line.clear();
    KeptRun run;
    replay_keep(config, false, &run);
    REQUIRE(run.result.ok);
    const SarProcessor& p = *run.processor;
    const SarCounters& c = p.counters();
    CHECK(run.result.frames_processed > 0);
    CHECK(c.frames_tracked + c.frames_lost == run.result.frames_processed);
    CHECK(c.detections_run >= 1);
    CHECK(c.detections_applied + c.detections_empty + c.detections_rejected <= c.detections_run);
    CHECK(p.display() == nullptr);
    CHECK(p.gpio() == nullptr);
    CHECK(p.results()["detect_delay_frames"] == 0);
    CHECK_FALSE(p.status_text().empty());
}

TEST_CASE("live: the projector display runs on a thread of its own and ends black")
{
    TempFolder out("ocellus_test_sar_live_display");
    Config config = sar_config(out.path);
    KeptRun run;
    replay_keep(config, false, &run);
    REQUIRE(run.result.ok);
    const SarProcessor& p = *run.processor;
    const SarCounters& c = p.counters();
    REQUIRE(p.display() != nullptr);
    // Every frame handed over was shown or replaced by a newer one; the display's own count agrees.
    const uint64_t shown = p.display()->counters().frames;
    CHECK(shown == c.display_frames);
    CHECK(c.display_errors == 0);
    REQUIRE(c.frames_tracked > 0);
    CHECK(c.display_frames >= 2); // a projection at least, and the black frame at stop
    CHECK(c.display_frames + c.display_dropped >= c.frames_tracked / 2);
    const nlohmann::json results = p.results();
    for (const auto& f : results["frames"]) {
        CHECK(f["display_frame"] == -1); // live: which flip showed a frame is not known to the frame thread
    }
    const cv::Mat last = cv::imread((out.path / ("projector-" + std::to_string(shown - 1) + ".png")).string());
    REQUIRE(!last.empty());
    CHECK(cv::countNonZero(last.reshape(1)) == 0); // stop() waits for the black frame
}

TEST_CASE("the projector calibration file is read and checked")
{
    TempFolder dir("ocellus_test_sar_calibration");
    const cv::Matx33d K(900, 0, 400, 0, 900, 300, 0, 0, 1);
    const cv::Matx44d rigid(1, 0, 0, 0.1, 0, 1, 0, 0, 0, 0, 1, 0, 0, 0, 0, 1);
    const cv::Matx44d sheared(1, 0.2, 0, 0.1, 0, 1, 0, 0, 0, 0, 1, 0, 0, 0, 0, 1);
    const cv::Matx44d mirrored(-1, 0, 0, 0, 0, 1, 0, 0, 0, 0, 1, 0, 0, 0, 0, 1);
    struct Case {
        const char* name;
        int width;
        cv::Matx33d K;
        cv::Matx44d T;
        const char* message; // empty: accepted
    };
    const Case kCases[] = {
        {"valid", 1024, K, rigid, ""},
        {"sheared rotation", 1024, K, sheared, "T_proj_from_cam is not a rigid transform"},
        {"mirror", 1024, K, mirrored, "T_proj_from_cam is not a rigid transform"},
        {"zero focal length", 1024, cv::Matx33d(0, 0, 400, 0, 900, 300, 0, 0, 1), rigid, "positive focal lengths"},
        {"zero width", 0, K, rigid, "projector size 0x768"},
    };
    for (const Case& c : kCases) {
        SUBCASE(c.name)
        {
            const fs::path file = dir.path / "p.yaml";
            write_projector_yaml(file, c.width, 768, c.K, c.T);
            SarGeometry g;
            std::string why;
            const bool ok = read_projector_calibration(file.string(), &g, &why);
            CHECK(ok == (c.message[0] == '\0'));
            CHECK_MESSAGE(why.find(c.message) != std::string::npos, why);
            if (ok) {
                CHECK(g.projector_width == 1024);
                CHECK(g.projector_height == 768);
                CHECK(g.K_proj(0, 0) == 900);
                CHECK(g.T_proj_from_cam.t[0] == doctest::Approx(0.1));
            }
        }
    }
    SUBCASE("missing nodes")
    {
        const fs::path file = dir.path / "empty.yaml";
        std::ofstream(file) << "%YAML:1.0\nprojector_width: 640\nprojector_height: 480\n";
        SarGeometry g;
        std::string why;
        CHECK_FALSE(read_projector_calibration(file.string(), &g, &why));
        CHECK_MESSAGE(why.find("projector_matrix missing") != std::string::npos, why);
    }
    SUBCASE("not a file")
    {
        SarGeometry g;
        std::string why;
        CHECK_FALSE(read_projector_calibration((dir.path / "none.yaml").string(), &g, &why));
        CHECK_MESSAGE(why.find("none.yaml") != std::string::npos, why);
    }
}

TEST_CASE("the sar mode refuses what it cannot use, naming the key")
{
    TempFolder dir("ocellus_test_sar_refused");
    std::ofstream(dir.path / "not_an_image.png") << "text";
    write_projector_yaml(dir.path / "sheared.yaml", 800, 600, cv::Matx33d(900, 0, 400, 0, 900, 300, 0, 0, 1),
        cv::Matx44d(1, 0.3, 0, 0, 0, 1, 0, 0, 0, 0, 1, 0, 0, 0, 0, 1));
    struct Case {
        const char* name;
        void (*edit)(Config&, const fs::path&);
        bool intrinsics;
        const char* message;
    };
    const Case kCases[] = {
        {"no object", [](Config& c, const fs::path&) { c.sar.object.clear(); }, true, "sar.object: the sar mode needs"},
        {"missing object", [](Config& c, const fs::path& d) { c.sar.object = (d / "missing.png").string(); }, true,
            "missing.png\": cannot read the image (no such file)"},
        {"object not an image",
            [](Config& c, const fs::path& d) { c.sar.object = (d / "not_an_image.png").string(); }, true,
            "sar.object = \""},
        {"missing content", [](Config& c, const fs::path& d) { c.sar.content = (d / "missing.png").string(); }, true,
            "sar.content = \""},
        {"no intrinsics", [](Config&, const fs::path&) {}, false, "sar.camera_calibration: "},
        {"missing camera calibration",
            [](Config& c, const fs::path& d) { c.sar.camera_calibration = (d / "cam.yaml").string(); }, true,
            "sar.camera_calibration: "},
        {"sheared projector",
            [](Config& c, const fs::path& d) { c.sar.projector_calibration = (d / "sheared.yaml").string(); }, true,
            "sar.projector_calibration: "},
        {"display folder missing",
            [](Config& c, const fs::path& d) { c.display.file = (d / "nowhere" / "p.png").string(); }, true,
            "display.file = \""},
        {"display not an image file",
            [](Config& c, const fs::path& d) { c.display.file = (d / "p.txt").string(); }, true, "display.file = \""},
        {"projector line on a missing chip",
            [](Config& c, const fs::path&) {
                c.gpio.backend = "libgpiod";
                c.gpio.chip = "/nonexistent/gpiochip9";
            },
            true, "gpio.projector_line \"projector_enable\": "},
    };
    for (const Case& c : kCases) {
        SUBCASE(c.name)
        {
            Config config = sar_config(dir.path);
            c.edit(config, dir.path);
            CameraInfo camera = recording_camera();
            camera.calibration[0].known = c.intrinsics;
            SarProcessor processor;
            std::string why;
            CHECK_FALSE(processor.configure(config, camera, ProcessorContext {}, &why));
            CHECK_MESSAGE(why.find(c.message) != std::string::npos, why);
        }
    }
}

TEST_CASE("sar keys are validated when the file is read, naming the key")
{
    struct Case {
        const char* name;
        const char* text;
        const char* key;
    };
    const Case kCases[] = {
        {"even LK window", "[sar]\nlk_window_px = 14\n", "sar.lk_window_px"},
        {"too many LK levels", "[sar]\nlk_levels = 9\n", "sar.lk_levels"},
        {"negative duplicate distance", "[sar]\nduplicate_px = -1.0\n", "sar.duplicate_px"},
        {"zero detection delay", "[sar]\ndetect_delay_frames = 0\n", "sar.detect_delay_frames"},
        {"min_tracked above max_features", "[sar]\nmax_features = 30\n", "sar.max_features"},
        {"unknown display", "[display]\nbackend = \"hdmi\"\n", "display.backend"},
        {"projector line is the e-stop", "[gpio]\nestop_line = \"GPIO5\"\nprojector_line = \"GPIO5\"\n",
            "gpio.projector_line"},
    };
    for (const Case& c : kCases) {
        SUBCASE(c.name)
        {
            const ConfigError e = test::refused_config(c.text, "sar.toml");
            CHECK_MESSAGE(e.key == c.key, e.to_string());
        }
    }
}

TEST_CASE("the sar mode is registered")
{
    std::string why;
    CHECK(make_processor("sar", &why) != nullptr);
    CHECK(std::string(available_modes()).find("sar") != std::string::npos);
}
