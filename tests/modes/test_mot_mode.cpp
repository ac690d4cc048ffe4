// The `mot` mode on OpenCV's pedestrian video (opencv-doc's vtest.avi, 768x576 colour): people are
// detected (HOG, on the worker thread, delivered a fixed number of frames late in replay) and tracked,
// two replays are bit-identical, detections from a MOTChallenge det.txt drive the tracker frame by
// frame, and bad configurations are refused with the key at fault.

#include "camera/replay_camera.h"
#include "config/config.h"
#include "modes/mot.h"
#include "runtime/pipeline.h"
#include "runtime/signals.h"
#include "mode_replay.h"

#include <doctest/doctest.h>
#include <nlohmann/json.hpp>

#include <filesystem>
#include <fstream>
#include <string>

using namespace ocellus;

namespace {

const std::string kVideo = "/usr/share/doc/opencv-doc/examples/data/vtest.avi";
constexpr int64_t kFrames = 12;

Config mot_config()
{
    Config config;
    config.general.mode = "mot";
    config.camera.input = kVideo;
    config.camera.format = "BGR3";
    config.mot.particles = 30;
    config.mot.association = "hungarian";
    config.mot.detect_every = 3;
    return config;
}

using Run = test::ModeRun;

Run replay(const Config& config, int64_t max_frames = kFrames)
{
    return test::replay_mode<MotProcessor>(config, max_frames);
}

bool have_video()
{
    return std::filesystem::exists(kVideo);
}

} // namespace

TEST_CASE("people in vtest.avi are detected and tracked; two replays are bit-identical")
{
    if (!have_video()) {
        MESSAGE("opencv-doc is not installed: skipped");
        return;
    }
    const Run a = replay(mot_config());
    REQUIRE(a.result.ok);
    REQUIRE(a.results["frames"].size() == kFrames);
    // Detections of frame 0 arrive two frames late (deterministic delay), so the first frames have none.
    CHECK(a.results["frames"][0]["detections"] == 0);
    CHECK(a.results["detections"].get<int>() >= 4);
    const auto& last = a.results["frames"][kFrames - 1];
    CHECK(last["tracks"].size() >= 2);
    for (const auto& t : last["tracks"]) {
        CHECK(t[0].get<int>() >= 1); // id
        CHECK(t[3].get<double>() > 10.0); // width
        CHECK(t[4].get<double>() > 20.0); // height
    }
    const Run b = replay(mot_config());
    CHECK(a.digest == b.digest);
    CHECK(a.results["frames"] == b.results["frames"]);
}

TEST_CASE("detections from a det.txt drive the tracker frame by frame")
{
    if (!have_video()) {
        MESSAGE("opencv-doc is not installed: skipped");
        return;
    }
    const std::filesystem::path dir = std::filesystem::temp_directory_path() / "ocellus_test_mot_mode";
    std::filesystem::create_directories(dir);
    const std::filesystem::path det = dir / "det.txt";
    {
        std::ofstream out(det);
        for (int f = 1; f <= 6; ++f) { // two walkers of vtest's first frames, drifting right
            out << f << ",-1," << 100 + 2 * f << ",190,50,110,0.9,-1,-1,-1\n";
            out << f << ",-1," << 500 + 2 * f << ",260,55,120,0.8,-1,-1,-1\n";
            if (f == 2) {
                out << f << ",-1,300,100,40,90,0.6,-1,-1,-1\n"; // a false detection, on one frame only
            }
        }
    }
    Config config = mot_config();
    config.mot.detector = "file";
    config.mot.detections = det.string();
    const Run run = replay(config, 6);
    REQUIRE(run.result.ok);
    const auto& frames = run.results["frames"];
    REQUIRE(frames.size() == 6);
    for (int i = 0; i < 6; ++i) {
        CAPTURE(i);
        CHECK(frames[i]["detections"] == (i == 1 ? 3 : 2));
        // Reported once confirmed by mot.confirm_frames (3) frames of detections; the false one never.
        CHECK(frames[i]["tracks"].size() == (i < 2 ? 0 : 2));
    }
    CHECK(run.results["track_ids"] == 2); // the same two identities throughout
    std::filesystem::remove_all(dir);
}

TEST_CASE("mot.gate decides whether a detection 40 px from a track starts another")
{
    if (!have_video()) {
        MESSAGE("opencv-doc is not installed: skipped");
        return;
    }
    const std::filesystem::path dir = std::filesystem::temp_directory_path() / "ocellus_test_mot_gate";
    std::filesystem::create_directories(dir);
    const std::filesystem::path det = dir / "det.txt";
    {
        std::ofstream out(det);
        for (int f = 1; f <= 6; ++f) { // the first walker's box jumps 40 px right after frame 4
            out << f << ",-1," << (f <= 4 ? 100 : 140) + 2 * f << ",190,50,110,0.9,-1,-1,-1\n";
            out << f << ",-1," << 500 + 2 * f << ",260,55,120,0.8,-1,-1,-1\n";
        }
    }
    Config config = mot_config();
    config.mot.detector = "file";
    config.mot.detections = det.string();
    config.mot.confirm_frames = 1; // a new track is reported from its first frame
    const Run tight = replay(config, 6); // the default gate, 30 px on the image plane
    config.mot.gate = 60.0;
    const Run wide = replay(config, 6);
    std::filesystem::remove_all(dir);
    REQUIRE(tight.result.ok);
    REQUIRE(wide.result.ok);
    for (int i = 0; i < 4; ++i) {
        CAPTURE(i);
        CHECK(tight.results["frames"][i]["tracks"].size() == 2);
        CHECK(wide.results["frames"][i]["tracks"].size() == 2);
    }
    // Frame 5: outside the 30 px gate the jumped box starts a third track; inside a 60 px gate it does not.
    CHECK(tight.results["frames"][4]["tracks"].size() == 3);
    CHECK(wide.results["frames"][4]["tracks"].size() == 2);
}

TEST_CASE("mot keys are validated, naming the key")
{
    struct Case {
        const char* text;
        const char* key;
    };
    const Case cases[] = {
        {"[mot]\ndamping = 1.5\n", "mot.damping"},
        {"[mot]\ndynamics_sigma = 0\n", "mot.dynamics_sigma"},
        {"[mot]\ndetection_sigma = -1\n", "mot.detection_sigma"},
        {"[mot]\ngate = 0\n", "mot.gate"},
        {"[mot]\nmax_spread = 0\n", "mot.max_spread"},
        {"[mot]\nconfirm_frames = 0\n", "mot.confirm_frames"},
    };
    for (const Case& c : cases) {
        CAPTURE(c.text);
        CHECK(test::refused_config(c.text).key == c.key);
    }
}

TEST_CASE("the mot mode refuses what it cannot use, naming it")
{
    CameraInfo grey;
    grey.name = "cam0";
    grey.width = 320;
    grey.height = 240;
    grey.format = PixelFormat::Grey8;
    CameraInfo colour = grey;
    colour.format = PixelFormat::Bgr8;
    struct Case {
        const char* name;
        bool colour;
        const char* homography;
        const char* detections;
        const char* message;
    };
    const Case kCases[] = {
        {"grey frames", false, "", "", "set camera.format = \"BGR3\""},
        {"short homography", true, "1,0,0,0,1,0", "", "6 numbers, want 9"},
        {"homography with text", true, "1,0,0,0,x,0,0,0,1", "", "\"x\" is not a number"},
        {"singular homography", true, "1,2,3,2,4,6,0,0,1", "", "singular"},
        {"missing det.txt", true, "", "/nonexistent/det.txt", "/nonexistent/det.txt"},
    };
    for (const Case& c : kCases) {
        SUBCASE(c.name)
        {
            Config config = mot_config();
            config.mot.ground_homography = c.homography;
            if (c.detections[0] != '\0') {
                config.mot.detector = "file";
                config.mot.detections = c.detections;
            }
            MotProcessor processor;
            std::string why;
            CHECK_FALSE(processor.configure(config, c.colour ? colour : grey, ProcessorContext {}, &why));
            CHECK_MESSAGE(why.find(c.message) != std::string::npos, why);
        }
    }
}
