// The `slam` mode on the bundled lap of a simulated office (tests/data/recordings/slam) with
// config/slam.toml: committed expected output, bit-identical replays, the trajectory against the
// recording's ground truth (gt.tum) better than odometry alone, the files written at stop, and the
// configurations the mode refuses.
//
// The test swaps the census matcher of config/slam.toml for OpenCV's SGBM (slam.matcher = "sgbm"): under
// the sanitizers the census SGM takes about a second a frame, SGBM (an optimised library) a few
// milliseconds. `ocellus run --config config/slam.toml` runs the census matcher.
//
// To re-create the expected output after an intended change:
//   OCELLUS_UPDATE_EXPECTED=1 <build>/tests/test_slam_mode -tc="slam replay matches*"

#include "actuators/wheel_drives.h"
#include "camera/replay_camera.h"
#include "config/config.h"
#include "mode_replay.h"
#include "modes/slam.h"
#include "runtime/pipeline.h"
#include "scripted_can_bus.h"
#include "slam/ekf_slam.h"

#include <doctest/doctest.h>
#include <nlohmann/json.hpp>

#include <array>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <sstream>
#include <string>
#include <vector>

using namespace ocellus;
namespace fs = std::filesystem;

namespace {

const std::string kConfig = std::string(OCELLUS_SOURCE_DIR) + "/config/slam.toml";
const std::string kRecording = std::string(OCELLUS_TEST_DATA) + "/recordings/slam";
const std::string kExpected = std::string(OCELLUS_TEST_DATA) + "/expected/slam_slam.json";

struct TempDir {
    std::string path;
    TempDir()
    {
        std::string pattern = (fs::temp_directory_path() / "ocellus-slam-XXXXXX").string();
        REQUIRE(::mkdtemp(pattern.data()) != nullptr);
        path = pattern;
    }
    ~TempDir()
    {
        std::error_code ec;
        fs::remove_all(path, ec);
    }
    TempDir(const TempDir&) = delete;
    TempDir& operator=(const TempDir&) = delete;
};

Config slam_config(const std::string& output_dir)
{
    Config config = test::load_mode_config(kConfig);
    config.slam.matcher = "sgbm";
    config.slam.output_dir = output_dir;
    return config;
}

std::string read_text(const std::string& path)
{
    std::ifstream in(path, std::ios::binary);
    std::stringstream ss;
    ss << in.rdbuf();
    return ss.str();
}

struct TumPose {
    double t_s = 0;
    slam::Vec3 pose = slam::Vec3::Zero(); // x, y, yaw
};

std::vector<TumPose> read_tum(const std::string& path)
{
    std::vector<TumPose> out;
    std::ifstream in(path);
    std::string line;
    while (std::getline(in, line)) {
        if (line.empty() || line[0] == '#') {
            continue;
        }
        std::istringstream ss(line);
        double t = 0, x = 0, y = 0, z = 0, qx = 0, qy = 0, qz = 0, qw = 1;
        REQUIRE_MESSAGE(static_cast<bool>(ss >> t >> x >> y >> z >> qx >> qy >> qz >> qw), path << ": " << line);
        out.push_back({t, slam::Vec3(x, y, std::atan2(2 * (qw * qz + qx * qy), 1 - 2 * (qy * qy + qz * qz)))});
    }
    return out;
}

// Planar RMSE of `est` (start frame) against `gt` (world), pose by pose, after moving the estimate to the
// world through the true start pose `g0`.
double ate_m(const std::vector<slam::Vec3>& est, const std::vector<TumPose>& gt, const slam::Vec3& g0)
{
    REQUIRE(est.size() == gt.size());
    double se = 0;
    for (std::size_t i = 0; i < est.size(); ++i) {
        const double c = std::cos(g0.z());
        const double s = std::sin(g0.z());
        const double x = g0.x() + c * est[i].x() - s * est[i].y();
        const double y = g0.y() + s * est[i].x() + c * est[i].y();
        se += (x - gt[i].pose.x()) * (x - gt[i].pose.x()) + (y - gt[i].pose.y()) * (y - gt[i].pose.y());
    }
    return std::sqrt(se / static_cast<double>(est.size()));
}

// The whole recording replayed once for the two tests that need it (a replay takes seconds under the
// sanitizers); its output folder lives until the end of the program.
const test::ModeRun& full_run(std::string* output_dir)
{
    static TempDir out;
    static const test::ModeRun run = test::replay_mode<SlamProcessor>(slam_config(out.path));
    *output_dir = out.path;
    return run;
}

} // namespace

TEST_CASE("slam replay matches the committed expected output, twice bit-identical")
{
    std::string dir;
    const test::ModeRun& a = full_run(&dir);
    REQUIRE(a.result.ok);
    constexpr int kRepeatFrames = 8;
    TempDir out;
    const test::ModeRun b = test::replay_mode<SlamProcessor>(slam_config(out.path), kRepeatFrames);
    REQUIRE(b.results["frames"].size() == kRepeatFrames);
    for (int i = 0; i < kRepeatFrames; ++i) {
        CAPTURE(i);
        CHECK(a.results["frames"][i].dump() == b.results["frames"][i].dump());
    }

    nlohmann::json deterministic = a.results;
    deterministic.erase("outputs"); // paths of the temporary folder
    const nlohmann::json expected = test::expected_output(kExpected, deterministic);
    CHECK(deterministic["totals"] == expected["totals"]);
    CHECK(deterministic["camera"] == expected["camera"]);
    CHECK(deterministic["method"] == expected["method"]);
    const auto& got = deterministic["frames"];
    const auto& want = expected["frames"];
    REQUIRE(got.size() == want.size());
    for (std::size_t i = 0; i < got.size(); ++i) {
        CAPTURE(i);
        for (const char* key : {"t_ns", "features", "rejected_noise", "observed", "used", "initialised", "landmarks",
                 "loop_closures", "odometry_samples", "grid_rays"}) {
            CAPTURE(key);
            CHECK(got[i][key] == want[i][key]);
        }
        for (const char* key : {"pose", "covariance_diag"}) {
            CAPTURE(key);
            for (int k = 0; k < 3; ++k) {
                CHECK(got[i][key][k].get<double>() == doctest::Approx(want[i][key][k].get<double>()).epsilon(1e-9));
            }
        }
    }

    // What the recording shows: every frame processed, a map, a grid with walls and free floor.
    const auto& totals = a.results["totals"];
    CHECK(totals["failed_frames"] == 0);
    CHECK(totals["frames_kept"] == totals["frames_seen"]);
    CHECK(totals["landmarks"].get<int>() > 20);
    CHECK(totals["grid_occupied_cells"].get<int>() > 100);
    CHECK(totals["grid_free_cells"].get<int>() > 1000);
    CHECK(a.results["output_error"] == "");
}

TEST_CASE("the trajectory beats odometry alone against the ground truth, and stop() writes the outputs")
{
    std::string dir;
    const test::ModeRun& run = full_run(&dir);
    REQUIRE(run.result.ok);
    const std::vector<TumPose> gt = read_tum(kRecording + "/gt.tum");
    const auto& frames = run.results["frames"];
    REQUIRE(frames.size() == gt.size());

    // Odometry alone: odometry.csv integrated by the process model (eq. 1), each (V, omega) held until the
    // next sample, as the filter's prediction does.
    std::vector<slam::Vec3> slam_poses;
    std::vector<slam::Vec3> odo_poses;
    std::ifstream odo_in(kRecording + "/odometry.csv");
    std::string line;
    std::vector<std::array<double, 3>> odo; // t_s, v, omega
    while (std::getline(odo_in, line)) {
        if (line.empty() || line[0] == '#') {
            continue;
        }
        long long t_ns = 0;
        double v = 0;
        double w = 0;
        REQUIRE(std::sscanf(line.c_str(), "%lld,%lf,%lf", &t_ns, &v, &w) == 3);
        odo.push_back({static_cast<double>(t_ns) * 1e-9, v, w});
    }
    REQUIRE(odo.size() + 1 == gt.size());
    slam::Vec3 pose = slam::Vec3::Zero();
    for (std::size_t i = 0; i < frames.size(); ++i) {
        CAPTURE(i);
        CHECK(frames[i]["t_ns"].get<int64_t>() == std::llround(gt[i].t_s * 1e9));
        if (i > 0) {
            pose = slam::motion(pose, odo[i - 1][1], odo[i - 1][2], gt[i].t_s - gt[i - 1].t_s);
        }
        odo_poses.push_back(pose);
        slam_poses.emplace_back(
            frames[i]["pose"][0].get<double>(), frames[i]["pose"][1].get<double>(), frames[i]["pose"][2].get<double>());
    }
    const double ate_slam = ate_m(slam_poses, gt, gt.front().pose);
    const double ate_odometry = ate_m(odo_poses, gt, gt.front().pose);
    MESSAGE("ATE: slam " << ate_slam << " m, odometry alone " << ate_odometry << " m");
    CHECK(ate_slam < ate_odometry);
    CHECK(ate_slam < 0.3);
    // The final pose: the loop closures pull it back near the truth, odometry alone does not.
    const auto final_err = [&](const slam::Vec3& est) { return ate_m({est}, {gt.back()}, gt.front().pose); };
    MESSAGE("final error: slam " << final_err(slam_poses.back()) << " m, odometry alone " << final_err(odo_poses.back())
                                 << " m");
    CHECK(final_err(slam_poses.back()) < final_err(odo_poses.back()));

    // The files of stop().
    const std::vector<TumPose> tum = read_tum(dir + "/trajectory.tum");
    REQUIRE(tum.size() == frames.size());
    for (std::size_t i = 0; i < tum.size(); ++i) {
        CHECK(tum[i].t_s == doctest::Approx(gt[i].t_s).epsilon(1e-12));
        CHECK(tum[i].pose.x() == doctest::Approx(slam_poses[i].x()).epsilon(1e-5));
    }
    const std::string yaml = read_text(dir + "/grid.yaml");
    for (const char* key :
        {"image: grid.pgm", "resolution: 0.05", "origin: [-10.", "negate: 0", "occupied_thresh: ", "free_thresh: "}) {
        CAPTURE(key);
        CHECK(yaml.find(key) != std::string::npos);
    }
    const std::string pgm = read_text(dir + "/grid.pgm");
    const std::string header = "P5\n400 400\n255\n";
    REQUIRE(pgm.size() == header.size() + 400 * 400);
    CHECK(pgm.compare(0, header.size(), header) == 0);
    int lines = -1; // the header
    std::istringstream map(read_text(dir + "/landmarks.csv"));
    while (std::getline(map, line)) {
        ++lines;
    }
    CHECK(lines == run.results["totals"]["landmarks"].get<int>());
    CHECK(fs::is_regular_file(dir + "/covariance.csv"));
    CHECK(run.results["outputs"].size() == 5);
}

TEST_CASE("slam.retire_after reaches the map management: 0 retires no landmark")
{
    std::string dir;
    const test::ModeRun& with = full_run(&dir);
    REQUIRE(with.result.ok);
    CHECK(with.results["totals"]["retired_landmarks"].get<int>() > 0);
    TempDir out;
    Config config = slam_config(out.path);
    config.slam.retire_after = 0;
    const test::ModeRun without = test::replay_mode<SlamProcessor>(config);
    REQUIRE(without.result.ok);
    CHECK(without.results["totals"]["retired_landmarks"].get<int>() == 0);
    CHECK(without.results["totals"]["landmarks"].get<int>() > 0);
}

TEST_CASE("slam mode refuses a mono camera, a live camera without a CAN bus, missing odometry and an unwritable output "
          "folder")
{
    TempDir out;
    const Config config = slam_config(out.path);
    ReplayOptions options;
    options.input = config.camera.input;
    std::string why;
    std::unique_ptr<Camera> camera = open_replay_camera(options, &why);
    REQUIRE(camera);
    ProcessorContext context;
    context.deterministic = true;
    struct Case {
        const char* name;
        void (*edit)(Config*, CameraInfo*);
        const char* why;
    };
    const Case cases[] = {
        {"mono", [](Config*, CameraInfo* info) { info->cameras = 1; }, "needs a stereo camera"},
        {"colour", [](Config*, CameraInfo* info) { info->format = PixelFormat::Bgr8; }, "grey frames"},
        {"uncalibrated", [](Config*, CameraInfo* info) { info->calibration[1].known = false; }, "calibration"},
        {"no baseline",
            [](Config*, CameraInfo* info) {
                for (int i = 0; i < 16; ++i) {
                    info->calibration[1].T_BS[i] = info->calibration[0].T_BS[i];
                }
            },
            "baseline"},
        {"live, simulated CAN", [](Config* c, CameraInfo*) { c->camera.backend = "v4l2"; },
            "slam mode on a live camera (camera.backend = \"v4l2\"): wheel odometry is read from the wheel drives on a "
            "real bus: can.backend = \"sim\""},
        {"no odometry.csv",
            [](Config* c, CameraInfo*) { c->camera.input = std::string(OCELLUS_TEST_DATA) + "/expected"; },
            "odometry.csv is missing"},
        {"unwritable output", [](Config* c, CameraInfo*) { c->slam.output_dir = "/proc/ocellus-slam"; },
            "slam.output_dir"},
        {"front end", [](Config* c, CameraInfo*) { c->slam.features = 5000; }, "slam.features"},
    };
    for (const Case& c : cases) {
        SUBCASE(c.name)
        {
            Config cfg = config;
            CameraInfo info = camera->info();
            c.edit(&cfg, &info);
            SlamProcessor p;
            CHECK_FALSE(p.configure(cfg, info, context, &why));
            CAPTURE(why);
            CHECK(why.find(c.why) != std::string::npos);
        }
    }
}

TEST_CASE("on a live camera the odometry comes from the wheel drives' TPDOs; frames wait while a drive is silent")
{
    // The bundled recording's frames restamped onto CLOCK_MONOTONIC, as a live camera stamps them, and
    // its odometry.csv sent as the two drives' velocity TPDOs just before each frame: up to a gap the
    // trajectory is the replay's. For frames 20..23 the right drive is silent.
    constexpr int kGapFirst = 20;
    constexpr int kGapFrames = 4;
    constexpr int64_t kMs = 1'000'000;
    std::string dir;
    const test::ModeRun& replay = full_run(&dir);
    REQUIRE(replay.result.ok);

    TempDir out;
    Config config = slam_config(out.path);
    config.camera.backend = "v4l2"; // the frames below come from the recording, the processor takes them as live
    ReplayOptions options;
    options.input = kRecording;
    std::string why;
    std::unique_ptr<Camera> camera = open_replay_camera(options, &why);
    REQUIRE_MESSAGE(camera, why);
    test::ScriptedCanBus bus;
    SlamProcessor p;
    p.listen_on(&bus);
    ProcessorContext context;
    context.expected_frames = 56;
    REQUIRE_MESSAGE(p.configure(config, camera->info(), context, &why), why);

    std::vector<std::array<double, 3>> odo; // t_ns, v, omega
    std::ifstream odo_in(kRecording + "/odometry.csv");
    std::string line;
    while (std::getline(odo_in, line)) {
        long long t_ns = 0;
        double v = 0;
        double w = 0;
        if (std::sscanf(line.c_str(), "%lld,%lf,%lf", &t_ns, &v, &w) == 3) {
            odo.push_back({static_cast<double>(t_ns), v, w});
        }
    }
    REQUIRE(!odo.empty());
    const auto wheel_counts = [&](double radps) {
        return static_cast<int32_t>(
            std::lround(radps * config.canopen.counts_per_rev / (2.0 * 3.14159265358979323846)));
    };

    p.start();
    REQUIRE(camera->start() == 0);
    const int64_t base = can::monotonic_ns() - 60'000 * kMs; // the run lies in the past: no time in the future
    int64_t t_rec0 = -1;
    Capture capture;
    int frame = 0;
    std::size_t next_odo = 0;
    std::array<double, 3> speeds = odo.front();
    bool waited_named = false;
    while (camera->next(capture, 1000) == 0) {
        if (t_rec0 < 0) {
            t_rec0 = capture.t_ns;
        }
        while (next_odo < odo.size() && static_cast<int64_t>(odo[next_odo][0]) <= capture.t_ns) {
            speeds = odo[next_odo++];
        }
        const WheelSpeeds w = wheel_speeds(speeds[1], speeds[2], config.agv.wheel_radius_m, config.agv.track_m);
        const int64_t t = base + (capture.t_ns - t_rec0);
        bus.push(test::velocity_tpdo(static_cast<uint8_t>(config.canopen.left_node), wheel_counts(w.left_radps)),
            t - 2 * kMs);
        const bool gap = frame >= kGapFirst && frame < kGapFirst + kGapFrames;
        if (!gap) {
            bus.push(test::velocity_tpdo(static_cast<uint8_t>(config.canopen.right_node), wheel_counts(w.right_radps)),
                t - kMs);
        }
        capture.t_ns = t;
        p.process(frame, capture);
        if (gap) {
            const std::string status = p.status_text();
            CAPTURE(status);
            waited_named =
                status.find("waiting for wheel odometry (wheel odometry: no velocity TPDO from node 2 (0x282)") !=
                std::string::npos;
            CHECK(waited_named);
        }
        ++frame;
    }
    camera->stop();
    p.stop();
    REQUIRE(frame == 56);
    CHECK(waited_named);
    CHECK(bus.sends() == 0);

    const nlohmann::json live = p.results();
    CHECK(live["totals"]["odometry_stale_frames"].get<int>() == kGapFrames);
    CHECK(live["wheel_odometry"]["samples"].get<int>() == 56 - kGapFrames);
    const auto& frames = live["frames"];
    REQUIRE(frames.size() == 56 - kGapFrames);
    for (int i = 0; i < kGapFirst; ++i) {
        CAPTURE(i);
        const auto& a = frames[static_cast<std::size_t>(i)];
        const auto& b = replay.results["frames"][static_cast<std::size_t>(i)];
        CHECK(a["frame"] == b["frame"]);
        CHECK(std::abs(a["pose"][0].get<double>() - b["pose"][0].get<double>()) < 0.01);
        CHECK(std::abs(a["pose"][1].get<double>() - b["pose"][1].get<double>()) < 0.01);
        CHECK(std::abs(a["pose"][2].get<double>() - b["pose"][2].get<double>()) < 0.01);
    }
    // After the gap the filter goes on from where it held.
    CHECK(frames[static_cast<std::size_t>(kGapFirst)]["frame"].get<int>() == kGapFirst + kGapFrames);
    CHECK(live["totals"]["landmarks"].get<int>() > 0);
}

TEST_CASE("slam keys are validated, naming the key")
{
    struct Case {
        const char* text;
        const char* key;
    };
    const Case cases[] = {
        {"[slam]\nmethod = \"slam2d\"\n", "slam.method"},
        {"[slam]\nmatcher = \"bm\"\n", "slam.matcher"},
        {"[slam]\nmax_disparity = 40\n", "slam.max_disparity"},
        {"[slam]\ninit_frames = 0\n", "slam.init_frames"},
        {"[slam]\nmax_landmarks = 5000\n", "slam.max_landmarks"},
        {"[slam]\nmax_depth_m = 0\n", "slam.max_depth_m"},
        {"[slam]\nodometry_sigma_v_mps = -1\n", "slam.odometry_sigma_v_mps"},
        {"[slam]\nloop_bound_m = 0\n", "slam.loop_bound_m"},
        {"[slam]\nretire_after = -1\n", "slam.retire_after"},
        {"[slam]\nretire_rejected_fraction = 1.0\n", "slam.retire_rejected_fraction"},
        {"[slam]\ngrid_resolution_m = 0.001\n", "slam.grid_resolution_m"},
        {"[slam]\ngrid_resolution_m = 0.01\ngrid_size_m = 500\n", "slam.grid_size_m"},
    };
    for (const Case& c : cases) {
        CAPTURE(c.text);
        CHECK(test::refused_config(c.text).key == c.key);
    }
}

TEST_CASE("the status line names the method, the pose and the map")
{
    TempDir out;
    const Config config = slam_config(out.path);
    ReplayOptions options;
    options.input = config.camera.input;
    options.max_frames = 3;
    std::string why;
    std::unique_ptr<Camera> camera = open_replay_camera(options, &why);
    REQUIRE(camera);
    ProcessorContext context;
    context.deterministic = true;
    SlamProcessor p;
    REQUIRE_MESSAGE(p.configure(config, camera->info(), context, &why), why);
    PipelineOptions po;
    po.deterministic = true;
    Notifier notifier;
    PipelineResult result;
    run_pipeline(*camera, p, po, notifier, &result);
    const std::string status = p.status_text();
    CAPTURE(status);
    CHECK(status.find("slam3d_loop: x ") != std::string::npos);
    CHECK(status.find(" landmarks, 0 loops") != std::string::npos);
    const StageTimings stages = p.stage_timings();
    REQUIRE(stages.size() == 3);
    CHECK(stages[0].first == "stereo");
    CHECK(stages[1].first == "front_end");
    CHECK(stages[2].first == "update");
}
