// The `agv` mode on the bundled synthetic approach recording (tests/data/recordings/agv) with config/agv.toml:
// committed expected output, bit-identical replays, the e-stop through the simulated input and through a
// simulated GPIO line reaching the wheel drives, and the small parsers and kinematics of the mode.
//
// To re-create the expected output after an intended change:
//   OCELLUS_UPDATE_EXPECTED=1 <build>/tests/test_agv_mode -tc="agv replay matches*"

#include "actuators/wheel_drives.h"
#include "camera/replay_camera.h"
#include "config/config.h"
#include "mode_replay.h"
#include "modes/agv.h"
#include "runtime/pipeline.h"
#include "runtime/signals.h"
#include "scene_renderer.h"

#include <doctest/doctest.h>
#include <nlohmann/json.hpp>

#include <cmath>
#include <numbers>
#include <string>

using namespace ocellus;

namespace {

const std::string kConfig = std::string(OCELLUS_SOURCE_DIR) + "/config/agv.toml";
const std::string kExpected = std::string(OCELLUS_TEST_DATA) + "/expected/agv_agv.json";

Config agv_config()
{
    return test::load_mode_config(kConfig);
}

using Run = test::ModeRun;

Run replay(const Config& config, int64_t max_frames = 0)
{
    return test::replay_mode<AgvProcessor>(config, max_frames);
}

} // namespace

TEST_CASE("agv replay matches the committed expected output, twice bit-identical")
{
    const Config config = agv_config();
    const Run a = replay(config);
    REQUIRE(a.result.ok);
    // Determinism: a second replay (of the first frames, to keep the test short under the sanitizers)
    // gives bit-identical per-frame results.
    constexpr int kRepeatFrames = 8;
    const Run b = replay(config, kRepeatFrames);
    REQUIRE(b.results["frames"].size() == kRepeatFrames);
    for (int i = 0; i < kRepeatFrames; ++i) {
        CAPTURE(i);
        CHECK(a.results["frames"][i].dump() == b.results["frames"][i].dump());
    }

    nlohmann::json deterministic = a.results;
    deterministic.erase("drives"); // counters and states depend on thread timing
    deterministic.erase("simd");
    const nlohmann::json expected = test::expected_output(kExpected, deterministic);
    CHECK(deterministic["totals"] == expected["totals"]);
    CHECK(deterministic["camera"] == expected["camera"]);
    const auto& got = deterministic["frames"];
    const auto& want = expected["frames"];
    REQUIRE(got.size() == want.size());
    for (std::size_t i = 0; i < got.size(); ++i) {
        CAPTURE(i);
        for (const char* key : {"t_ns", "kind", "obstacles", "in_corridor", "command", "estop", "landmarks",
                 "line_found", "position_corrected", "yaw_corrected", "corrections_rejected", "odometry_samples",
                 "wheels_radps"}) {
            CAPTURE(key);
            CHECK(got[i][key] == want[i][key]);
        }
        for (const char* key : {"distance_m", "ttc_s", "v_cmd_mps", "valid_fraction"}) {
            CAPTURE(key);
            CHECK(got[i][key].get<double>() == doctest::Approx(want[i][key].get<double>()).epsilon(1e-9));
        }
        for (int k = 0; k < 3; ++k) {
            CHECK(got[i]["pose"][k].get<double>() == doctest::Approx(want[i]["pose"][k].get<double>()).epsilon(1e-9));
        }
    }

    // What the recording shows (ground truth: the box is 2.0 m ahead at the start, 0.55 m at the end,
    // approached at 0.75 m/s): the box is found in the corridor on every frame within 10 cm, the mode
    // slows down, then stops before the end, and the drives got every command.
    const auto& totals = a.results["totals"];
    CHECK(totals["failed_frames"] == 0);
    CHECK(totals["slow"].get<int>() > 0);
    CHECK(totals["stop"].get<int>() > 0);
    CHECK(totals["first_slow_frame"].get<int>() < totals["first_stop_frame"].get<int>());
    CHECK(totals["position_corrections"].get<int>() > 0);
    CHECK(totals["yaw_corrections"].get<int>() > 0);
    for (const auto& f : a.results["frames"]) {
        const double truth_m = 2.0 - 0.75 * f["frame"].get<double>() / 16.0;
        CHECK(f["in_corridor"] == true);
        CHECK(f["distance_m"].get<double>() == doctest::Approx(truth_m).epsilon(0.1));
    }
    CHECK(a.results["drives"]["commands"] == a.results["frames"].size());
    CHECK(a.results["drives"]["configured"] == true);
}

TEST_CASE("the status line names the command, the obstacle and the drives")
{
    Config config = agv_config();
    clear_stop_request();
    ReplayOptions options;
    options.input = config.camera.input;
    options.max_frames = 2;
    std::string why;
    std::unique_ptr<Camera> camera = open_replay_camera(options, &why);
    REQUIRE_MESSAGE(camera, why);
    ProcessorContext context;
    context.deterministic = true;
    context.expected_frames = 2;
    AgvProcessor processor;
    REQUIRE_MESSAGE(processor.configure(config, camera->info(), context, &why), why);
    PipelineOptions po;
    po.deterministic = true;
    Notifier notifier;
    PipelineResult result;
    run_pipeline(*camera, processor, po, notifier, &result);
    const std::string status = processor.status_text();
    CAPTURE(status);
    CHECK(status.rfind("slow, obstacles ", 0) == 0);
    CHECK(status.find("ttc 2.") != std::string::npos);
    CHECK(status.find("drives ") != std::string::npos);
    CHECK(status.find("can tx=") != std::string::npos);
}

TEST_CASE("an e-stop stops the mode and puts both drives into quick stop")
{
    Config config = agv_config();
    SUBCASE("simulated e-stop input") { }
    SUBCASE("simulated GPIO line")
    {
        config.gpio.backend = "sim";
        config.gpio.estop_line = "estop";
    }
    config.agv.sim_estop_frame = 1;
    const Run run = replay(config, 4);
    REQUIRE(run.result.ok);
    const auto& frames = run.results["frames"];
    REQUIRE(frames.size() == 4);
    for (int i = 0; i < 4; ++i) {
        CAPTURE(i);
        CHECK(frames[i]["estop"] == (i >= 1));
        if (i >= 1) {
            CHECK(frames[i]["command"] == "stop");
            CHECK(frames[i]["v_cmd_mps"] == 0.0);
        }
    }
    CHECK(run.results["totals"]["estop_frames"] == 3);
    const std::string supervisor = run.results["drives"]["supervisor"];
    CAPTURE(supervisor);
    CHECK(supervisor.find("estop_trips=1") != std::string::npos);
    CHECK(supervisor.find("quick_stop_frames=0") == std::string::npos);
    // The drives stay stopped while the e-stop is held. (The reason shown is the first trip: under a
    // loaded sanitizer build a command timeout between two slow frames may have come first.)
    CHECK(run.results["drives"]["tripped"] == true);
}

TEST_CASE("differential drive kinematics")
{
    struct Case {
        double v_mps, omega_radps, left_radps, right_radps;
    };
    const Case cases[] = {{0.5, 0.0, 5.0, 5.0}, {0.0, 1.0, -2.5, 2.5}, {0.5, -0.4, 6.0, 4.0}, {0.0, 0.0, 0.0, 0.0}};
    for (const Case& c : cases) {
        CAPTURE(c.v_mps);
        CAPTURE(c.omega_radps);
        const WheelSpeeds w = wheel_speeds(c.v_mps, c.omega_radps, 0.1, 0.5);
        CHECK(w.left_radps == doctest::Approx(c.left_radps));
        CHECK(w.right_radps == doctest::Approx(c.right_radps));
        const OdometrySample s = body_speeds(7, w, 0.1, 0.5);
        CHECK(s.t_ns == 7);
        CHECK(s.v_mps == doctest::Approx(c.v_mps));
        CHECK(s.omega_radps == doctest::Approx(c.omega_radps));
    }
}

TEST_CASE("agv.landmarks and agv.lines")
{
    struct Case {
        const char* landmarks;
        const char* lines;
        bool ok;
        const char* message; // part of the error
        std::size_t n_landmarks, n_lines;
    };
    const Case cases[] = {
        {"", "", true, "", 0, 0},
        {"3: 3.0, 1.2, 0.9, 180; 5:3,-1.3,0.9,180", "-2.8,0.6,2.8,0.6", true, "", 2, 1},
        {"7: 1, 2, 0, 90, floor", "", true, "", 1, 0},
        {"3: 3.0, 1.2, 0.9", "", false, "agv.landmarks: \"3: 3.0, 1.2, 0.9\"", 0, 0},
        {"x: 1, 2, 3, 4", "", false, "agv.landmarks", 0, 0},
        {"1: 1, 2, 3, nan", "", false, "agv.landmarks", 0, 0},
        {"", "0,0,1", false, "agv.lines: \"0,0,1\"", 0, 0},
        {"", "0,0,1,1", false, "agv.landmarks/agv.lines", 0, 0}, // diagonal: not axis-parallel
        {"3:0,0,1,0; 3:1,1,1,0", "", false, "agv.landmarks/agv.lines", 0, 0}, // duplicate id
    };
    for (const Case& c : cases) {
        CAPTURE(c.landmarks);
        CAPTURE(c.lines);
        agv::AgvMap map;
        std::string why;
        CHECK(parse_agv_map(c.landmarks, c.lines, &map, &why) == c.ok);
        if (c.ok) {
            CHECK(map.landmarks.size() == c.n_landmarks);
            CHECK(map.lines.size() == c.n_lines);
        } else {
            CHECK(why.find(c.message) != std::string::npos);
        }
    }
}

TEST_CASE("the agv mode refuses a mono camera and a stereo pair without a baseline")
{
    Config config = agv_config();
    CameraInfo info;
    info.cameras = 1;
    info.width = 320;
    info.height = 240;
    info.name = "mono";
    AgvProcessor p;
    std::string why;
    CHECK_FALSE(p.configure(config, info, {}, &why));
    CHECK(why.find("stereo") != std::string::npos);
    info.cameras = 2;
    info.calibration[0].known = true;
    info.calibration[0].fx = 260;
    info.calibration[1] = info.calibration[0];
    AgvProcessor q;
    CHECK_FALSE(q.configure(config, info, {}, &why));
    CHECK(why.find("baseline") != std::string::npos);
}

TEST_CASE("the default stereo settings read a wall landmark 1.2 m ahead; the row range would clip it")
{
    // A 640x480 camera 0.45 m high, tilted 8.6 degrees down (the evaluation's), facing landmark 6 on a wall.
    const agv::StereoCamera cam;
    agv::sim::Scene scene;
    scene.seed = 17;
    scene.min_x_m = -1.0;
    scene.max_x_m = 1.2;
    scene.min_y_m = -5.0;
    scene.max_y_m = 5.0;
    scene.map.landmarks = {agv::sim::wall_landmark(6, 1.2, 0.0, 0.5, std::numbers::pi)};
    agv::sim::RenderedPair pair;
    agv::sim::render(scene, cam, agv::Pose2D {}, true, &pair);
    auto landmarks_read = [&](const AgvConfig& agv) {
        StereoMatcher matcher;
        std::string why;
        REQUIRE_MESSAGE(matcher.configure(agv_stereo_params(agv, cam), cam.width_px, cam.height_px, &why), why);
        REQUIRE_MESSAGE(matcher.compute(view_of(pair.left, 0), view_of(pair.right, 0), &why), why);
        agv::LandmarkDetector detector;
        REQUIRE_MESSAGE(detector.configure(cam, agv::LandmarkParams {}, &why), why);
        int hits = 0;
        for (const agv::LandmarkDetection& d :
            detector.process(pair.left, matcher.disparity_q4(), matcher.validity())) {
            hits += d.id == 6 && std::abs(d.range_m - 1.2) < 0.12 ? 1 : 0;
        }
        return hits;
    };
    CHECK(landmarks_read(AgvConfig {}) == 1);
    // Rows above the horizon search 16 disparities: a wall nearer than f B / 16 = 3.9 m (f = 525 px, B = 0.12 m)
    // has more, and the rows below are bounded by the 0.3 m plane, which the wall rises through.
    AgvConfig clipped;
    clipped.row_range = true;
    CHECK(landmarks_read(clipped) == 0);
}
