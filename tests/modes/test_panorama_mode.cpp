// The `panorama` mode on the bundled recording (tests/data/recordings/panorama: a pan along a wall of
// three opencv-doc photographs, 48 frames 320x240, with the true homography of every frame) with
// config/panorama.toml: committed expected output and two replays bit-identical; the live homography and
// the mosaic against the truth; the mosaic's PNG and the preview on the file display; captures by
// command and by the button (simulated GPIO), refused while nothing is tracked; a reset; the live
// (threaded) blend and detection workers; and the configurations it refuses.
//
// To re-create the expected output after an intended change:
//   OCELLUS_UPDATE_EXPECTED=1 <build>/tests/test_panorama_mode -tc="panorama replay matches*"
// and review the diff of tests/data/expected/panorama_panorama.json.

#include "camera/replay_camera.h"
#include "config/config.h"
#include "gpio/sim_gpio.h"
#include "mode_replay.h"
#include "modes/modes.h"
#include "modes/panorama.h"
#include "runtime/pipeline.h"
#include "runtime/signals.h"
#include "temp_folder.h"

#include <doctest/doctest.h>
#include <nlohmann/json.hpp>
#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <functional>
#include <memory>
#include <sstream>
#include <string>
#include <vector>

using namespace ocellus;
namespace fs = std::filesystem;

namespace {

const std::string kConfig = std::string(OCELLUS_SOURCE_DIR) + "/config/panorama.toml";
const std::string kRecording = std::string(OCELLUS_TEST_DATA) + "/recordings/panorama";
const std::string kExpected = std::string(OCELLUS_TEST_DATA) + "/expected/panorama_panorama.json";
constexpr std::size_t kFrames = 48;

using test::TempFolder;

Config panorama_config(const fs::path& out)
{
    Config config = test::load_mode_config(kConfig);
    config.display.backend = "file";
    config.display.file = (out / "preview.png").string();
    config.panorama.output = (out / "mosaic.png").string();
    return config;
}

std::vector<cv::Matx33d> true_homographies()
{
    std::ifstream in(kRecording + "/homography.csv");
    std::vector<cv::Matx33d> out;
    std::string line;
    while (std::getline(in, line)) {
        if (line.empty() || line[0] == '#') {
            continue;
        }
        std::replace(line.begin(), line.end(), ',', ' ');
        std::istringstream ss(line);
        int64_t t_ns = 0;
        cv::Matx33d H;
        ss >> t_ns;
        for (int k = 0; k < 9; ++k) {
            ss >> H.val[k];
        }
        out.push_back(H);
    }
    return out;
}

// Runs the recording frame by frame, calling `before(frame_index, processor)` ahead of each frame.
void run_frames(const Config& config, bool deterministic, PanoramaProcessor& processor,
    const std::function<void(int64_t, PanoramaProcessor&)>& before)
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
    REQUIRE_MESSAGE(processor.configure(config, camera->info(), context, &why), why);
    REQUIRE(camera->start() == 0);
    processor.start();
    Capture capture;
    for (int64_t i = 0; camera->next(capture, 2000) == 0; ++i) {
        before(i, processor);
        processor.process(i, capture);
        capture = Capture {};
    }
    processor.stop();
    camera->stop();
}

double outline_error(const nlohmann::json& outline, const cv::Matx33d& H_mosaic_from_cam)
{
    const double w = 319;
    const double h = 239;
    const cv::Vec3d c[4] = {{0, 0, 1}, {w, 0, 1}, {w, h, 1}, {0, h, 1}};
    double s = 0;
    for (std::size_t k = 0; k < 4; ++k) {
        const cv::Vec3d q = H_mosaic_from_cam * c[k];
        s += std::pow(outline[k][0].get<double>() - q[0] / q[2], 2) +
            std::pow(outline[k][1].get<double>() - q[1] / q[2], 2);
    }
    return std::sqrt(s / 4);
}

} // namespace

TEST_CASE("panorama replay matches the committed expected output and the truth, twice bit-identical")
{
    TempFolder out("ocellus_test_panorama_expected");
    const Config config = panorama_config(out.path);
    const test::ModeRun a = test::replay_mode<PanoramaProcessor>(config);
    REQUIRE(a.result.ok);
    const nlohmann::json& r = a.results;
    REQUIRE(r["frames"].size() == kFrames);
    const test::ModeRun b = test::replay_mode<PanoramaProcessor>(config);
    CHECK(a.digest == b.digest);
    CHECK(r["frames"].dump() == b.results["frames"].dump());

    // The first frame starts the mosaic; captures at 12, 24, 36 are blended 3 frames later.
    const nlohmann::json& k = r["counters"];
    CHECK(k["captures_requested"] == 3);
    CHECK(k["captures_refused"] == 0);
    CHECK(k["blends_applied"] == 4);
    CHECK(k["blends_failed"] == 0);
    CHECK(k["output_errors"] == 0);
    CHECK(k["display_frames"] == kFrames);
    CHECK(k["frames_tracked"].get<int>() >= static_cast<int>(kFrames) - 6);
    const nlohmann::json& blends = r["blends"];
    REQUIRE(blends.size() == 4);
    for (std::size_t i = 0; i < 4; ++i) {
        CAPTURE(i);
        CHECK(blends[i]["ok"] == true);
        CHECK(blends[i]["captured_frame"] == 12 * static_cast<int>(i));
        CHECK(blends[i]["applied_frame"] == 12 * static_cast<int>(i) + 3);
        CHECK(blends[i]["mosaic_frames"] == static_cast<int>(i) + 1);
        if (i > 0) {
            CHECK(blends[i]["overlap_fraction"].get<double>() > 0.3);
            CHECK(blends[i]["overlap_residual"].get<double>() < 10.0);
        }
    }
    CHECK(r["mosaic"]["frames"] == 4);
    CHECK(r["mosaic"]["width"].get<int>() > 576); // the pan: about 1.9 frame widths

    // The live homography against the truth: the frame's outline in the mosaic, with the mosaic's
    // place on the wall following the blends' shifts.
    const std::vector<cv::Matx33d> H_cam_from_wall = true_homographies();
    REQUIRE(H_cam_from_wall.size() == kFrames);
    cv::Matx33d H_mosaic_from_wall = H_cam_from_wall[0];
    std::size_t next_blend = 1;
    std::vector<double> err;
    for (std::size_t i = 0; i < kFrames; ++i) {
        const nlohmann::json& f = r["frames"][i];
        while (next_blend < blends.size() && blends[next_blend]["applied_frame"].get<std::size_t>() <= i) {
            const auto& s = blends[next_blend]["shift_px"];
            H_mosaic_from_wall =
                cv::Matx33d(1, 0, s[0].get<double>(), 0, 1, s[1].get<double>(), 0, 0, 1) * H_mosaic_from_wall;
            ++next_blend;
        }
        if (f["tracking"] == true) {
            err.push_back(outline_error(f["outline_px"], H_mosaic_from_wall * H_cam_from_wall[i].inv()));
        }
    }
    std::sort(err.begin(), err.end());
    const double median = err[err.size() / 2];
    MESSAGE("live homography: outline error median " << median << " px, max " << err.back() << " px over " << err.size()
                                                     << " frames");
    CHECK(median < 3.0);
    CHECK(err.back() < 10.0);

    // The mosaic's PNG is the final mosaic, and matches the wall where it has content.
    const cv::Mat mosaic = cv::imread((out.path / "mosaic.png").string(), cv::IMREAD_GRAYSCALE);
    REQUIRE(!mosaic.empty());
    CHECK(mosaic.cols == r["mosaic"]["width"]);
    CHECK(mosaic.rows == r["mosaic"]["height"]);
    const cv::Mat wall = cv::imread(kRecording + "/wall.png", cv::IMREAD_GRAYSCALE);
    REQUIRE(!wall.empty());
    cv::Mat expected;
    cv::warpPerspective(wall, expected, H_mosaic_from_wall, mosaic.size());
    cv::Mat mask;
    cv::erode(mosaic > 0, mask, cv::Mat(), cv::Point(-1, -1), 4);
    cv::Mat diff;
    cv::absdiff(mosaic, expected, diff);
    const double wall_error = cv::mean(diff, mask)[0];
    MESSAGE("mosaic " << mosaic.cols << "x" << mosaic.rows << ": mean |difference| to the wall " << wall_error);
    CHECK(wall_error < 18.0); // drift and double interpolation; a pixel of misregistration gives > 25
    CHECK_FALSE(fs::exists(out.path / "mosaic.png.part.png"));
    // The preview on the display: the mosaic with the last frame over it.
    const cv::Mat preview = cv::imread((out.path / "preview.png").string());
    REQUIRE(!preview.empty());
    CHECK(preview.cols == config.panorama.preview_width);
    CHECK(preview.rows == config.panorama.preview_height);
    CHECK(cv::countNonZero(preview.reshape(1)) > preview.total() / 2); // of 3 channels: the mosaic fills half

    nlohmann::json deterministic = r;
    deterministic.erase("display");
    deterministic["mosaic"].erase("output");
    const nlohmann::json want = test::expected_output(kExpected, deterministic);
    CHECK(deterministic["counters"] == want["counters"]);
    REQUIRE(deterministic["blends"].size() == want["blends"].size());
    for (std::size_t i = 0; i < want["blends"].size(); ++i) {
        for (const char* key : {"captured_frame", "applied_frame", "ok", "mosaic", "mosaic_frames", "shift_px"}) {
            CAPTURE(key);
            CHECK(deterministic["blends"][i][key] == want["blends"][i][key]);
        }
    }
    const auto& got = deterministic["frames"];
    const auto& exp = want["frames"];
    REQUIRE(got.size() == exp.size());
    for (std::size_t i = 0; i < got.size(); ++i) {
        CAPTURE(i);
        for (const char* key :
            {"t_ns", "frame", "tracking", "features", "capture", "blend_started", "blend_applied", "mosaic_frames"}) {
            CAPTURE(key);
            CHECK(got[i][key] == exp[i][key]);
        }
        REQUIRE(got[i].contains("outline_px") == exp[i].contains("outline_px"));
        if (got[i].contains("outline_px")) {
            for (std::size_t c = 0; c < 4; ++c) {
                for (std::size_t j = 0; j < 2; ++j) {
                    CHECK(got[i]["outline_px"][c][j].get<double>() ==
                        doctest::Approx(exp[i]["outline_px"][c][j].get<double>()).epsilon(1e-6));
                }
            }
        }
    }
}

TEST_CASE("captures by command and by the button; refused while nothing is tracked; a reset starts over")
{
    TempFolder out("ocellus_test_panorama_commands");
    Config config = panorama_config(out.path);
    config.panorama.capture_every = 0;
    config.display.backend = "none";
    PanoramaProcessor p;
    run_frames(config, true, p, [](int64_t i, PanoramaProcessor& proc) {
        if (i == 1) {
            proc.request_capture(); // the mosaic is not there yet: refused
        }
        if (i == 14) {
            proc.request_capture();
        }
        if (i == 26) {
            auto* sim = dynamic_cast<SimGpioLines*>(proc.gpio());
            REQUIRE(sim != nullptr);
            REQUIRE(sim->inject("panorama_capture", false) == 0); // active low: pressed
        }
        if (i == 28) {
            auto* sim = dynamic_cast<SimGpioLines*>(proc.gpio());
            REQUIRE(sim->inject("panorama_capture", true) == 0); // released
        }
        if (i == 40) {
            proc.request_reset();
        }
    });
    const PanoramaCounters& c = p.counters();
    CHECK(c.captures_requested == 3);
    CHECK(c.captures_refused == 1);
    CHECK(c.button_presses == 1);
    CHECK(c.resets == 1);
    const std::vector<PanoramaBlendRecord>& b = p.blends();
    // The start, the command's blend, the button's blend, the start after the reset.
    REQUIRE(b.size() == 4);
    CHECK(b[1].captured_frame == 14);
    CHECK(b[1].ok);
    CHECK(b[2].ok);
    CHECK(b[2].captured_frame >= 26);
    CHECK(b[2].captured_frame <= 27);
    CHECK(b[3].captured_frame == 40);
    CHECK(b[3].mosaic_frames == 1);
    REQUIRE(p.mosaic() != nullptr);
    CHECK(p.mosaic()->frames == 1);
    CHECK(p.frames()[1].capture);
    CHECK_FALSE(p.frames()[1].blend_started);
    CHECK(p.frames()[14].blend_started);
    CHECK(p.frames().back().tracking);
}

TEST_CASE("a frame that does not match the mosaic is refused and the mosaic kept")
{
    TempFolder out("ocellus_test_panorama_refused");
    Config config = panorama_config(out.path);
    config.display.backend = "none";
    config.panorama.max_overlap_residual = 0.5; // below any real frame's noise and interpolation
    PanoramaProcessor p;
    run_frames(config, true, p, [](int64_t, PanoramaProcessor&) {});
    const PanoramaCounters& c = p.counters();
    // The first capture is refused by the check; the mosaic stays the first frame, the camera pans
    // off it, tracking ends and the later captures are refused for that.
    CHECK(c.blends_applied == 1); // the start only
    CHECK(c.blends_failed >= 1);
    CHECK(c.blends_failed + c.captures_refused == c.captures_requested);
    REQUIRE(p.blends().size() >= 2);
    CHECK_FALSE(p.blends()[1].ok);
    CHECK(p.blends()[1].error.find("does not match the mosaic") != std::string::npos);
    REQUIRE(p.mosaic() != nullptr);
    CHECK(p.mosaic()->frames == 1);
}

TEST_CASE("live: the blend and detection workers run on their own threads")
{
    TempFolder out("ocellus_test_panorama_live");
    Config config = panorama_config(out.path);
    config.display.backend = "none";
    PanoramaProcessor p;
    run_frames(config, false, p, [](int64_t, PanoramaProcessor&) {});
    const PanoramaCounters& c = p.counters();
    CHECK(c.frames_tracked + c.frames_lost == kFrames);
    CHECK(c.blends_applied >= 2);
    CHECK(c.captures_requested == 3);
    // Live, a capture blends with the tracker's homography of its frame. On a loaded machine (the
    // sanitizers, a parallel test run) detections come late and that homography can be off, so the
    // overlap check may refuse a blend: a designed outcome, as long as it is counted and says why.
    CHECK(c.blends_applied + c.blends_failed + c.captures_refused >= c.captures_requested);
    for (const PanoramaBlendRecord& b : p.blends()) {
        CAPTURE(b.error);
        CHECK((b.ok || !b.error.empty()));
    }
    CHECK(p.results()["blend_delay_frames"] == 0);
    CHECK_FALSE(p.status_text().empty());
}

TEST_CASE("the panorama mode refuses what it cannot use, naming the key")
{
    TempFolder out("ocellus_test_panorama_errors");
    const CameraInfo camera = [] {
        CameraInfo info;
        info.name = kRecording;
        info.width = 320;
        info.height = 240;
        info.format = PixelFormat::Grey8;
        return info;
    }();
    struct Case {
        std::function<void(Config&)> change;
        const char* message;
    };
    const std::vector<Case> cases = {
        {[&](Config& c) { c.panorama.output = (out.path / "missing" / "m.png").string(); }, "panorama.output"},
        {[](Config& c) { c.panorama.max_canvas_side = 200; }, "panorama.max_canvas_side = 200"},
        {[](Config& c) { c.panorama.seam = "magic"; }, "panorama.seam"},
        {[&](Config& c) {
             c.display.backend = "file";
             c.display.file = (out.path / "none" / "p.png").string();
         },
            "display.file"},
    };
    for (const Case& k : cases) {
        Config config = panorama_config(out.path);
        k.change(config);
        PanoramaProcessor p;
        ProcessorContext context;
        context.deterministic = true;
        std::string why;
        CHECK_FALSE(p.configure(config, camera, context, &why));
        CHECK_MESSAGE(why.find(k.message) != std::string::npos, why);
    }
}

TEST_CASE("the panorama mode is registered and its keys are validated")
{
    std::string why;
    CHECK(make_processor("panorama", &why) != nullptr);
    TempFolder out("ocellus_test_panorama_keys");
    const fs::path file = out.path / "p.toml";
    std::ofstream(file) << "[general]\nmode = \"panorama\"\n[panorama]\nbands = 11\n";
    Config config;
    std::vector<ConfigError> errors;
    CHECK_FALSE(load_config(file.string(), &config, &errors));
    REQUIRE_FALSE(errors.empty());
    CHECK(errors.front().key == "panorama.bands");
    std::ofstream(file) << "[general]\nmode = \"panorama\"\n[gpio]\nprojector_line = \"a\"\npanorama_line = \"a\"\n";
    errors.clear();
    CHECK_FALSE(load_config(file.string(), &config, &errors));
    REQUIRE_FALSE(errors.empty());
    CHECK(errors.front().message.find("gpio.panorama_line") != std::string::npos);
}
