// The `head` mode on the bundled recording (tests/data/recordings/default) with config/head.toml: the
// head homes on its simulated drives, the tracker follows the centre patch of the first frame, and gaze
// control turns the head towards it. Committed expected output, bit-identical replays, and the e-stop.
//
// To re-create the expected output after an intended change:
//   OCELLUS_UPDATE_EXPECTED=1 <build>/tests/test_head_mode -tc="head replay matches*"

#include "camera/replay_camera.h"
#include "config/config.h"
#include "mode_replay.h"
#include "modes/head.h"
#include "modes/mot.h"
#include "runtime/pipeline.h"
#include "runtime/signals.h"

#include <doctest/doctest.h>
#include <nlohmann/json.hpp>

#include <cmath>
#include <filesystem>
#include <fstream>
#include <sstream>
#include <string>
#include <vector>

using namespace ocellus;

namespace {

const std::string kConfig = std::string(OCELLUS_SOURCE_DIR) + "/config/head.toml";
const std::string kExpected = std::string(OCELLUS_TEST_DATA) + "/expected/head_default.json";

Config head_config()
{
    return test::load_mode_config(kConfig);
}

using Run = test::ModeRun;

const std::string kSarRecording = std::string(OCELLUS_TEST_DATA) + "/recordings/sar";
const std::string kVideo = "/usr/share/doc/opencv-doc/examples/data/vtest.avi";

// The centre of each frame's true object outline (where its diagonals cross).
std::vector<std::array<double, 2>> sar_truth_centres()
{
    std::ifstream in(kSarRecording + "/groundtruth.txt");
    std::vector<std::array<double, 2>> out;
    std::string line;
    while (std::getline(in, line)) {
        std::istringstream row(line);
        double c[8];
        for (double& v : c) {
            row >> v;
        }
        // c0 + a (c2 - c0) = c1 + b (c3 - c1)
        const double d1x = c[4] - c[0], d1y = c[5] - c[1], d2x = c[6] - c[2], d2y = c[7] - c[3];
        const double wx = c[2] - c[0], wy = c[3] - c[1];
        const double a = (wx * d2y - wy * d2x) / (d1x * d2y - d1y * d2x);
        out.push_back({c[0] + a * d1x, c[1] + a * d1y});
    }
    return out;
}

Run replay(const Config& config, int64_t max_frames = 0)
{
    return test::replay_mode<HeadProcessor>(config, max_frames);
}

} // namespace

TEST_CASE("head replay matches the committed expected output, twice bit-identical")
{
    const Config config = head_config();
    const Run a = replay(config);
    REQUIRE(a.result.ok);
    const Run b = replay(config);
    CHECK(a.digest == b.digest);
    CHECK(a.results["frames"].dump() == b.results["frames"].dump());

    nlohmann::json deterministic = a.results;
    const nlohmann::json expected = test::expected_output(kExpected, deterministic);
    CHECK(deterministic["totals"]["saccades"] == expected["totals"]["saccades"]);
    CHECK(deterministic["totals"]["pursuit"] == expected["totals"]["pursuit"]);
    CHECK(deterministic["totals"]["lost_frames"] == expected["totals"]["lost_frames"]);
    CHECK(deterministic["totals"]["homing_s"].get<double>() ==
        doctest::Approx(expected["totals"]["homing_s"].get<double>()).epsilon(1e-9));
    const auto& got = deterministic["frames"];
    const auto& want = expected["frames"];
    REQUIRE(got.size() == want.size());
    for (std::size_t i = 0; i < got.size(); ++i) {
        CAPTURE(i);
        for (const char* key : {"t_ns", "found", "command", "tripped", "refused"}) {
            CAPTURE(key);
            CHECK(got[i][key] == want[i][key]);
        }
        for (const char* key : {"u_px", "v_px", "score"}) {
            CAPTURE(key);
            CHECK(got[i][key].get<double>() == doctest::Approx(want[i][key].get<double>()).epsilon(1e-6));
        }
        for (const char* key : {"target_deg", "head_deg"}) {
            for (int k = 0; k < 2; ++k) {
                CHECK(got[i][key][k].get<double>() == doctest::Approx(want[i][key][k].get<double>()).epsilon(1e-6));
            }
        }
    }

    // What the run must show regardless of the recorded numbers: homed before the first frame, the
    // target found on every frame, the head turned towards the target's direction (within 1 degree by
    // the end), and no command refused.
    const auto& totals = a.results["totals"];
    CHECK(totals["homing_s"].get<double>() > 0.0);
    CHECK(totals["lost_frames"] == 0);
    CHECK(totals["refused"] == 0);
    const auto& last = a.results["frames"].back();
    CHECK(std::abs(last["target_deg"][0].get<double>() - last["head_deg"][0].get<double>()) < 1.0);
    CHECK(std::abs(last["target_deg"][1].get<double>() - last["head_deg"][1].get<double>()) < 1.0);
    MESSAGE("head mode on the default recording: homing " << totals["homing_s"] << " s, saccades " << totals["saccades"]
                                                          << ", pursuit rms error " << totals["pursuit_rms_error_deg"]
                                                          << " deg");
}

TEST_CASE("head mode: a simulated e-stop quick-stops the head and gaze commands stop")
{
    Config config = head_config();
    config.head.sim_estop_frame = 8;
    const Run run = replay(config);
    REQUIRE(run.result.ok);
    const auto& frames = run.results["frames"];
    REQUIRE(frames.size() > 10);
    CHECK(frames[7]["tripped"] == false);
    for (std::size_t i = 8; i < frames.size(); ++i) {
        CAPTURE(i);
        CHECK(frames[i]["tripped"] == true);
    }
    // The head stands still after the stop: its position does not change over the last frames.
    const auto& a = frames[frames.size() - 3]["head_deg"];
    const auto& b = frames.back()["head_deg"];
    CHECK(a[0].get<double>() == doctest::Approx(b[0].get<double>()).epsilon(1e-9));
    CHECK(run.results["drives"]["status"].get<std::string>().find("stop: e-stop") != std::string::npos);
}

TEST_CASE("head mode refuses a CAN interface that is not there, a bad joint table and a target tracker it cannot "
          "configure, naming the key")
{
    Config config = head_config();
    ReplayOptions options;
    options.input = config.camera.input;
    std::string why;
    std::unique_ptr<Camera> camera = open_replay_camera(options, &why);
    REQUIRE(camera);
    ProcessorContext context;
    context.deterministic = true;
    {
        Config c = config; // a target tracker that cannot be configured
        c.head.target = "sar";
        c.sar.object.clear();
        HeadProcessor p;
        CHECK_FALSE(p.configure(c, camera->info(), context, &why));
        CHECK(why.find("head.target = \"sar\": sar.object") != std::string::npos);
    }
    {
        Config c = config;
        c.can.backend = "socketcan";
        c.can.interface = "nocan7";
        HeadProcessor p;
        CHECK_FALSE(p.configure(c, camera->info(), context, &why));
        MESSAGE(why);
        CHECK(why.find("can.interface \"nocan7\"") != std::string::npos);
    }
    {
        Config c = config;
        c.can.backend = "pcan";
        HeadProcessor p;
        CHECK_FALSE(p.configure(c, camera->info(), context, &why));
        CHECK(why.find("can.backend") != std::string::npos);
    }
    {
        Config c = config;
        c.head.joints = "neck_pan:1,2";
        HeadProcessor p;
        CHECK_FALSE(p.configure(c, camera->info(), context, &why));
        CHECK(why.find("head.joints") != std::string::npos);
    }
}

TEST_CASE("head.target = \"sar\": the gaze follows the planar tracker's object")
{
    Config config = head_config();
    config.camera.input = kSarRecording;
    config.head.target = "sar";
    config.sar.object = kSarRecording + "/object.png";
    config.sar.object_width_m = 0.3;
    const Run run = replay(config);
    REQUIRE(run.result.ok);
    const std::vector<std::array<double, 2>> truth = sar_truth_centres();
    const auto& frames = run.results["frames"];
    REQUIRE(frames.size() == truth.size());
    int found = 0;
    double worst_px = 0;
    for (std::size_t i = 0; i < frames.size(); ++i) {
        if (frames[i]["found"].get<bool>()) {
            ++found;
            worst_px = std::max(worst_px,
                std::hypot(
                    frames[i]["u_px"].get<double>() - truth[i][0], frames[i]["v_px"].get<double>() - truth[i][1]));
        }
    }
    const auto& last = frames.back();
    MESSAGE("head on the sar recording: target found on "
        << found << "/" << frames.size() << " frames, worst distance to the true object centre " << worst_px
        << " px, pursuit rms error " << run.results["totals"]["pursuit_rms_error_deg"] << " deg");
    CHECK(found >= static_cast<int>(frames.size()) - 3); // the first detection takes a few frames
    CHECK(worst_px < 3.0);
    CHECK(std::abs(last["target_deg"][0].get<double>() - last["head_deg"][0].get<double>()) < 1.0);
    CHECK(std::abs(last["target_deg"][1].get<double>() - last["head_deg"][1].get<double>()) < 1.0);
    CHECK(run.results["totals"]["refused"] == 0);
}

TEST_CASE("head.target = \"mot\": the gaze holds one track of the multi-target tracker")
{
    if (!std::filesystem::exists(kVideo)) {
        MESSAGE("opencv-doc is not installed: skipped");
        return;
    }
    const std::filesystem::path dir = std::filesystem::temp_directory_path() / "ocellus_test_head_mot";
    std::filesystem::create_directories(dir);
    const std::filesystem::path det = dir / "det.txt";
    {
        std::ofstream out(det);
        for (int f = 1; f <= 12; ++f) { // two walkers of vtest's first frames, drifting right
            out << f << ",-1," << 100 + 2 * f << ",190,50,110,0.9,-1,-1,-1\n";
            if (f >= 3) { // the second appears later: the first is the oldest
                out << f << ",-1," << 500 + 2 * f << ",260,55,120,0.8,-1,-1,-1\n";
            }
        }
    }
    Config config = head_config();
    config.camera.input = kVideo;
    config.camera.format = "BGR3";
    config.head.target = "mot";
    config.mot.detector = "file";
    config.mot.detections = det.string();
    config.mot.particles = 30;
    config.mot.detect_every = 1;
    // The same tracker in the mot mode: the boxes the head must follow.
    Config mot = config;
    mot.general.mode = "mot";
    const Run tracks = test::replay_mode<MotProcessor>(mot, 12);
    REQUIRE(tracks.result.ok);
    const auto box_centre = [&](int id) {
        for (const auto& t : tracks.results["frames"].back()["tracks"]) {
            if (t[0].get<int>() == id) {
                return std::array<double, 2> {
                    t[1].get<double>() + 0.5 * t[3].get<double>(), t[2].get<double>() + 0.5 * t[4].get<double>()};
            }
        }
        FAIL("no track " << id);
        return std::array<double, 2> {};
    };
    for (const int id : {0, 2}) {
        CAPTURE(id);
        config.head.target_id = id;
        const Run run = replay(config, 12);
        REQUIRE(run.result.ok);
        const auto& frames = run.results["frames"];
        REQUIRE(frames.size() == 12);
        const int want_id = id == 0 ? 1 : 2; // 0: the oldest
        const auto& last = frames.back();
        CHECK(last["found"] == true);
        CHECK(last["score"].get<double>() == want_id); // the track id
        const std::array<double, 2> want = box_centre(want_id);
        CHECK(last["u_px"].get<double>() == doctest::Approx(want[0]).epsilon(0.002)); // the record's 0.1 px rounding
        CHECK(last["v_px"].get<double>() == doctest::Approx(want[1]).epsilon(0.002));
        // The head turns towards it: left (positive pan) for the walker left of the centre.
        CHECK((last["head_deg"][0].get<double>() > 0) == (want[0] < 320));
        CHECK(std::abs(last["target_deg"][0].get<double>() - last["head_deg"][0].get<double>()) < 1.0);
        // The second walker, detected from frame 3, is reported from frame 5 (mot.confirm_frames 3).
        for (std::size_t i = 4; i < frames.size(); ++i) {
            CAPTURE(i);
            CHECK(frames[i]["score"].get<double>() == want_id); // held, never switched
        }
        MESSAGE("target id " << want_id << ": u " << last["u_px"] << " px, head pan " << last["head_deg"][0]
                             << " deg, target " << last["target_deg"][0] << " deg");
    }
    std::filesystem::remove_all(dir);
}
