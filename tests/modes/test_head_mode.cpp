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
#include "runtime/pipeline.h"
#include "runtime/signals.h"

#include <doctest/doctest.h>
#include <nlohmann/json.hpp>

#include <cmath>
#include <string>

using namespace ocellus;

namespace {

const std::string kConfig = std::string(OCELLUS_SOURCE_DIR) + "/config/head.toml";
const std::string kExpected = std::string(OCELLUS_TEST_DATA) + "/expected/head_default.json";

Config head_config()
{
    return test::load_mode_config(kConfig);
}

using Run = test::ModeRun;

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

TEST_CASE("head mode refuses a CAN interface that is not there and a bad joint table, naming the key")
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
