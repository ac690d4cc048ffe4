// Tests of the configuration loader: defaults, the shipped files, every kind of error with its exact
// position and key, error collection, path resolution and the generated key reference.

#include "config/config.h"

#include <doctest/doctest.h>

#include <algorithm>
#include <filesystem>
#include <fstream>
#include <string>
#include <unistd.h>
#include <vector>

namespace ocellus {
namespace {

namespace fs = std::filesystem;

// Every key of the configuration, written out by hand: a second list, so a key dropped from the
// schema (or added without a test) shows up here.
const std::vector<std::string> kAllKeys = {
    "general.mode",
    "general.log_level",
    "camera.backend",
    "camera.input",
    "camera.device",
    "camera.width",
    "camera.height",
    "camera.format",
    "camera.rate_hz",
    "camera.buffers",
    "camera.timeout_ms",
    "camera.controls",
    "camera.dmabuf",
    "camera.mjpg_decode",
    "camera.reconnect_initial_ms",
    "camera.reconnect_max_ms",
    "camera.stereo",
    "camera.device_right",
    "camera.max_skew_ms",
    "camera.libcamera_id",
    "camera.calibration",
    "replay.realtime",
    "replay.loop",
    "replay.max_frames",
    "replay.on_error",
    "replay.preload",
    "replay.detect_delay_frames",
    "record.output",
    "record.frames",
    "record.fsync",
    "monitor.dark_level",
    "monitor.bright_level",
    "monitor.tile_px",
    "monitor.min_eigenvalue",
    "monitor.texture_every",
    "can.backend",
    "can.interface",
    "can.bitrate",
    "canopen.left_node",
    "canopen.right_node",
    "canopen.counts_per_rev",
    "canopen.sync_period_ms",
    "canopen.heartbeat_timeout_ms",
    "canopen.command_timeout_ms",
    "gpio.backend",
    "gpio.chip",
    "gpio.estop_line",
    "gpio.estop_active_low",
    "gpio.reset_line",
    "gpio.reset_active_low",
    "gpio.projector_line",
    "gpio.projector_active_low",
    "gpio.panorama_line",
    "gpio.panorama_active_low",
    "sar.object",
    "sar.features",
    "sar.min_tracked",
    "sar.detect_every",
    "sar.interval_frames",
    "sar.threshold_method",
    "sar.object_width_m",
    "sar.content",
    "sar.camera_calibration",
    "sar.projector_calibration",
    "sar.max_features",
    "sar.verified_points",
    "sar.lk_window_px",
    "sar.lk_levels",
    "sar.duplicate_px",
    "sar.detect_delay_frames",
    "panorama.capture_every",
    "panorama.output",
    "panorama.blend_delay_frames",
    "panorama.max_canvas_side",
    "panorama.bands",
    "panorama.seam",
    "panorama.gain_compensation",
    "panorama.max_overlap_residual",
    "panorama.preview_width",
    "panorama.preview_height",
    "agv.max_disparity",
    "agv.census_width",
    "agv.census_height",
    "agv.aggregation",
    "agv.p1",
    "agv.p2",
    "agv.camera_height_m",
    "agv.camera_tilt_deg",
    "agv.corridor_width_m",
    "agv.ttc_slow_s",
    "agv.ttc_stop_s",
    "agv.uniqueness_percent",
    "agv.lr_check",
    "agv.speckle_window_px",
    "agv.speckle_range_px",
    "agv.half_resolution",
    "agv.row_range",
    "agv.max_object_height_m",
    "agv.min_obstacle_height_m",
    "agv.stop_distance_m",
    "agv.interleave",
    "agv.landmarks",
    "agv.lines",
    "agv.start_x_m",
    "agv.start_y_m",
    "agv.start_yaw_deg",
    "agv.speed_mps",
    "agv.slow_speed_mps",
    "agv.wheel_radius_m",
    "agv.track_m",
    "agv.wheel_acceleration_radps2",
    "agv.wheel_quick_stop_radps2",
    "agv.sim_estop_frame",
    "head.bind_address",
    "head.udp_port",
    "head.home_at_start",
    "head.joints",
    "head.focal_px",
    "head.pursuit_gain",
    "head.saccade_threshold_deg",
    "head.command_latency_ms",
    "head.sim_estop_frame",
    "head.calib_pan_deg",
    "head.calib_tilt_deg",
    "head.calib_pan_views",
    "head.calib_tilt_views",
    "head.calib_output",
    "head.left_oca_mm",
    "head.right_oca_mm",
    "head.oca_probe_mm",
    "head.oca_tolerance_mm",
    "head.oca_max_sweeps",
    "head.switch_inputs",
    "head.limit_lines",
    "head.switches_active_low",
    "head.lens_model",
    "head.target",
    "head.target_id",
    "slam.sigma_u_px",
    "slam.sigma_v_px",
    "slam.sigma_d_px",
    "slam.depth_std_max_m",
    "slam.gate_sigma",
    "slam.accept_fraction",
    "slam.first_estimate_jacobians",
    "slam.features",
    "slam.method",
    "slam.matcher",
    "slam.max_disparity",
    "slam.init_frames",
    "slam.max_landmarks",
    "slam.max_depth_m",
    "slam.odometry_sigma_v_mps",
    "slam.odometry_sigma_omega_radps",
    "slam.loop_bound_m",
    "slam.loop_max_dissimilarity",
    "slam.loop_min_unseen_frames",
    "slam.retire_after",
    "slam.retire_rejected_fraction",
    "slam.recycle_unseen_frames",
    "slam.output_dir",
    "slam.grid_resolution_m",
    "slam.grid_size_m",
    "mot.detector",
    "mot.detections",
    "mot.particles",
    "mot.association",
    "mot.histogram_bins",
    "mot.lambda",
    "mot.detect_every",
    "mot.detect_scale",
    "mot.ground_homography",
    "mot.motion_compensation",
    "mot.dynamics_sigma",
    "mot.damping",
    "mot.detection_sigma",
    "mot.detection_likelihood_px",
    "mot.gate",
    "mot.max_spread",
    "mot.max_missed_frames",
    "mot.max_occluded_frames",
    "mot.birth_max_iou",
    "mot.confirm_frames",
    "http.enabled",
    "http.bind_address",
    "http.port",
    "http.token",
    "http.max_connections",
    "http.max_request_bytes",
    "http.stream_fps",
    "http.jpeg_quality",
    "http.record_dir",
    "display.backend",
    "display.file",
    "display.device",
    "display.connector",
    "display.mode",
};

std::string joined(const std::vector<ConfigError>& errors)
{
    std::string text;
    for (const ConfigError& e : errors) {
        text += e.to_string() + "\n";
    }
    return text;
}

// A temporary folder removed at the end of the test.
struct TempDir {
    fs::path path;
    TempDir()
    {
        std::string pattern = (fs::temp_directory_path() / "ocellus-config-XXXXXX").string();
        REQUIRE(::mkdtemp(pattern.data()) != nullptr);
        path = pattern;
    }
    ~TempDir()
    {
        std::error_code ec;
        fs::remove_all(path, ec);
    }
    fs::path write(const std::string& name, const std::string& text) const
    {
        const fs::path file = path / name;
        std::ofstream(file) << text;
        return file;
    }
};

TEST_CASE("an empty file gives the in-code defaults")
{
    const char* const kTexts[] = {"", "\n\n", "# only a comment\n", "[camera]\n[agv]\n"};
    for (const char* text : kTexts) {
        SUBCASE(text)
        {
            Config config;
            config.camera.width = 1; // overwritten: keys left out take their defaults
            std::vector<ConfigError> errors;
            REQUIRE_MESSAGE(parse_config(text, "empty.toml", &config, &errors), joined(errors));
            CHECK(errors.empty());
            Config expected;
            expected.path = "empty.toml";
            CHECK(config == expected);
        }
    }
}

TEST_CASE("the full list of defaults is itself a valid file")
{
    // Proves every default lies inside its own range and satisfies the rules between keys.
    const std::string text = config_defaults_toml();
    Config config;
    std::vector<ConfigError> errors;
    REQUIRE_MESSAGE(parse_config(text, "defaults.toml", &config, &errors), joined(errors));
    Config expected;
    expected.path = "defaults.toml";
    CHECK(config == expected);
    for (const std::string& key : kAllKeys) {
        const std::string leaf = key.substr(key.find('.') + 1);
        CHECK_MESSAGE(text.find("\n" + leaf + " = ") != std::string::npos, key);
    }
}

TEST_CASE("every shipped config loads")
{
    const fs::path folder = fs::path(OCELLUS_SOURCE_DIR) / "config";
    std::vector<fs::path> files;
    for (const auto& entry : fs::directory_iterator(folder)) {
        if (entry.path().extension() == ".toml") {
            files.push_back(entry.path());
        }
    }
    std::sort(files.begin(), files.end());
    REQUIRE(files.size() >= 6);
    for (const fs::path& file : files) {
        SUBCASE(file.filename().string().c_str())
        {
            Config config;
            std::vector<ConfigError> errors;
            REQUIRE_MESSAGE(load_config(file.string(), &config, &errors), joined(errors));
            CHECK(config.path == file.string());
            const std::string stem = file.stem().string();
            CHECK(config.general.mode == (stem == "ocellus" ? "monitor" : stem));
            if (!config.camera.input.empty()) {
                CHECK(fs::path(config.camera.input).is_absolute());
            }
        }
    }
}

TEST_CASE("the embedded default replays the bundled recording")
{
    const fs::path file = fs::path(OCELLUS_SOURCE_DIR) / "config" / "ocellus.toml";
    Config config;
    std::vector<ConfigError> errors;
    REQUIRE_MESSAGE(load_config(file.string(), &config, &errors), joined(errors));
    CHECK(config.general.mode == "monitor");
    CHECK(config.camera.backend == "replay");
    CHECK(fs::path(config.camera.input) ==
        (fs::absolute(OCELLUS_SOURCE_DIR) / "tests/data/recordings/default").lexically_normal());
    CHECK_FALSE(config.replay.realtime);
    CHECK(config.can.backend == "sim");
    CHECK(config.gpio.backend == "sim");
}

struct ErrorCase {
    const char* name;
    const char* text;
    int line;
    int column;
    const char* key;
    const char* message; // a part of the message
};

// Line 1..6 of every case are valid, so the error position is not trivially 1:1.
#define PREAMBLE "[general]\nmode = \"monitor\"\n[camera]\nwidth = 640\nheight = 480\n[replay]\n"

const ErrorCase kErrorCases[] = {
    {"unknown key in a table", PREAMBLE "loop = true\nlooop = true\n", 8, 1, "replay.looop",
        "unknown key 'looop' in [replay]; did you mean 'loop'?"},
    {"unknown key on line 7", PREAMBLE "relatime = true\n", 7, 1, "replay.relatime", "did you mean 'realtime'?"},
    {"unknown key lists the table's keys", PREAMBLE "zzzz = 1\n", 7, 1, "replay.zzzz",
        "[replay] accepts: realtime, loop, max_frames, on_error, preload, detect_delay_frames"},
    {"a key in the wrong table", "[camera]\nrealtime = true\n", 2, 1, "camera.realtime",
        "unknown key 'realtime' in [camera]; 'realtime' belongs in [replay]; [camera] accepts:"},
    {"unknown key without a near name", PREAMBLE "frobnicate = 1\n", 7, 1, "replay.frobnicate",
        "unknown key 'frobnicate' in [replay]; [replay] accepts:"},
    {"transposed letters are a near miss", "[camera]\nwidht = 640\n", 2, 1, "camera.widht", "did you mean 'width'?"},
    {"unknown top-level key", "# comment\nmdoe = \"sar\"\n", 2, 1, "mdoe",
        "unknown key 'mdoe' at the top level; did you mean 'mode' in [general]?; the top level holds "
        "only tables; the tables are [general], [camera], [replay]"},
    {"a table's key at the top level", "width = 640\n", 1, 1, "width", "did you mean 'width' in [camera]?"},
    {"unknown key in [general]", "[general]\nmodes = \"sar\"\n", 2, 1, "general.modes",
        "unknown key 'modes' in [general]; did you mean 'mode'?; [general] accepts: mode, log_level"},
    {"unknown table", PREAMBLE "loop = true\n[camer]\nwidth = 1\n", 8, 2, "camer",
        "unknown table [camer]; did you mean [camera]?; the tables are [general], [camera], [replay]"},
    {"unknown table without a near name", "[network]\n", 1, 2, "network", "unknown table [network]"},
    {"unknown array of tables", "[[plugins]]\nname = \"x\"\n", 1, 3, "plugins", "unknown table [plugins]"},
    {"unknown sub-table", PREAMBLE "[camera.extra]\nx = 1\n", 7, 9, "camera.extra", "unknown table [camera.extra]"},
    {"a table given as a value", "camera = 5\n", 1, 1, "camera", "expected table, got integer"},
    {"integer got string", PREAMBLE "max_frames = \"ten\"\n", 7, 14, "replay.max_frames",
        "expected integer, got string"},
    {"integer got float", "[camera]\nwidth = 640.0\n", 2, 9, "camera.width", "expected integer, got float"},
    {"float got string", "[camera]\nrate_hz = \"fast\"\n", 2, 11, "camera.rate_hz", "expected float, got string"},
    {"boolean got integer", PREAMBLE "loop = 1\n", 7, 8, "replay.loop", "expected boolean, got integer"},
    {"string got integer", "[general]\nmode = 3\n", 2, 8, "general.mode", "expected string, got integer"},
    {"string got array", "[camera]\ninput = [\"a\"]\n", 2, 9, "camera.input", "expected string, got array"},
    {"string got date", "[general]\nlog_level = 2024-01-01\n", 2, 13, "general.log_level", "expected string, got date"},
    {"integer out of range", "[camera]\nwidth = 0\n", 2, 9, "camera.width", "camera.width = 0 is outside 16..8192"},
    {"integer far out of range", "[camera]\nwidth = 9223372036854775807\n", 2, 9, "camera.width",
        "camera.width = 9223372036854775807 is outside 16..8192"},
    {"float at an open end", "[camera]\nrate_hz = 0.0\n", 2, 11, "camera.rate_hz",
        "camera.rate_hz = 0 is outside (0, 1000]"},
    {"float above the range", "[slam]\naccept_fraction = 1.5\n", 2, 19, "slam.accept_fraction",
        "slam.accept_fraction = 1.5 is outside (0, 1]"},
    {"float nan", "[camera]\nrate_hz = nan\n", 2, 11, "camera.rate_hz", "camera.rate_hz = nan is outside (0, 1000]"},
    {"float inf", "[agv]\ncamera_tilt_deg = -inf\n", 2, 19, "agv.camera_tilt_deg",
        "agv.camera_tilt_deg = -inf is outside [-90, 90]"},
    {"port out of range", "[head]\nudp_port = 65536\n", 2, 12, "head.udp_port",
        "head.udp_port = 65536 is outside 1..65535"},
    {"not a multiple of 16", "[agv]\nmax_disparity = 100\n", 2, 17, "agv.max_disparity",
        "agv.max_disparity = 100 is not a multiple of 16"},
    {"census width even", "[agv]\ncensus_width = 8\n", 2, 16, "agv.census_width", "agv.census_width = 8 is not odd"},
    {"census height too large", "[agv]\ncensus_height = 9\n", 2, 17, "agv.census_height",
        "agv.census_height = 9 is outside 3..7"},
    {"bad choice", "[camera]\nformat = \"GRAY\"\n", 2, 10, "camera.format",
        "camera.format = \"GRAY\" is not one of \"GREY\", \"Y16\", \"YUYV\", \"NV12\", \"MJPG\", "
        "\"BGR3\", \"auto\"; did you mean \"GREY\"?"},
    {"bad mode", "[general]\nmode = \"follow\"\n", 2, 8, "general.mode",
        "general.mode = \"follow\" is not one of \"monitor\", \"sar\", \"panorama\", \"agv\", \"head\", \"slam\", "
        "\"mot\""},
    {"choices are case-sensitive", "[can]\nbackend = \"SocketCAN\"\n", 2, 11, "can.backend",
        "is not one of \"sim\", \"socketcan\""},
    {"p1 not below p2, p2 later", "[agv]\np1 = 50\np2 = 40\n", 3, 6, "agv.p2",
        "agv.p1 = 50 must be less than agv.p2 = 40"},
    {"p1 not below p2, p1 later", "[agv]\np2 = 40\np1 = 50\n", 3, 6, "agv.p1",
        "agv.p1 = 50 must be less than agv.p2 = 40"},
    {"p1 above the default p2", "[agv]\n\np1 = 200\n", 3, 6, "agv.p1", "must be less than agv.p2 = 120"},
    {"ttc stop not below slow", "[agv]\nttc_slow_s = 1\nttc_stop_s = 2\n", 3, 14, "agv.ttc_stop_s",
        "agv.ttc_stop_s must be less than agv.ttc_slow_s"},
    {"dark not below bright", "[monitor]\nbright_level = 10\ndark_level = 10\n", 3, 14, "monitor.dark_level",
        "monitor.dark_level = 10 must be less than monitor.bright_level = 10"},
    {"min_tracked above features", "[sar]\nmin_tracked = 600\n", 2, 15, "sar.min_tracked",
        "sar.min_tracked = 600 must not exceed sar.features = 500"},
    {"reset button without an e-stop line", "[gpio]\nreset_line = \"GPIO27\"\n", 2, 14, "gpio.reset_line",
        "gpio.reset_line = \"GPIO27\" needs gpio.estop_line"},
    {"reset button on the e-stop line", "[gpio]\nestop_line = \"GPIO17\"\nreset_line = \"GPIO17\"\n", 3, 14,
        "gpio.reset_line", "gpio.reset_line and gpio.estop_line are both \"GPIO17\""},
    {"file detector needs detections", "[mot]\ndetector = \"file\"\n", 2, 12, "mot.detector",
        "mot.detector = \"file\" needs mot.detections"},
    {"syntax error", PREAMBLE "loop = \n", 7, 8, "", "syntax error:"},
    {"syntax error: unterminated string", "[general]\nmode = \"monitor\n", 2, 16, "", "syntax error:"},
    {"syntax error: duplicate key", "[camera]\nwidth = 640\nwidth = 320\n", 3, 9, "", "syntax error:"},
    {"syntax error: duplicate table", "[camera]\n[camera]\n", 2, 1, "", "syntax error:"},
    {"syntax error: invalid UTF-8", "[general]\nmode = \"\xff\"\n", 2, 8, "", "syntax error:"},
};

TEST_CASE("each kind of error names the file, line, column and key")
{
    for (const ErrorCase& c : kErrorCases) {
        SUBCASE(c.name)
        {
            Config config;
            std::vector<ConfigError> errors;
            CHECK_FALSE(parse_config(c.text, "bad.toml", &config, &errors));
            REQUIRE_MESSAGE(errors.size() == 1, joined(errors));
            const ConfigError& e = errors.front();
            INFO(e.to_string());
            CHECK(e.file == "bad.toml");
            CHECK(e.line == c.line);
            CHECK(e.column == c.column);
            CHECK(e.key == c.key);
            CHECK(e.message.find(c.message) != std::string::npos);
            const std::string prefix = "bad.toml:" + std::to_string(c.line) + ":" + std::to_string(c.column) + ": ";
            CHECK(e.to_string().rfind(prefix, 0) == 0);
        }
    }
}

TEST_CASE("to_string has the file:line:column: key: message form")
{
    CHECK(ConfigError {"a.toml", 7, 1, "camera.widht", "unknown key"}.to_string() ==
        "a.toml:7:1: camera.widht: unknown key");
    CHECK(ConfigError {"a.toml", 3, 5, "", "syntax error: x"}.to_string() == "a.toml:3:5: syntax error: x");
    CHECK(ConfigError {"a.toml", 0, 0, "", "cannot open: x"}.to_string() == "a.toml: cannot open: x");
}

TEST_CASE("every error in a file is reported, in file order")
{
    const char* const kText = "[general]\n"
                              "mode = \"fly\"\n" // 2: bad choice
                              "[camera]\n"
                              "width = \"wide\"\n" // 4: wrong type
                              "height = 1\n" // 5: out of range
                              "colour = true\n" // 6: unknown key
                              "[agv]\n"
                              "p1 = 500\n"
                              "p2 = 400\n" // 9: rule
                              "[tuning]\n" // 10: unknown table
                              "[mot]\n"
                              "particles = 0\n"; // 12: out of range
    Config config;
    std::vector<ConfigError> errors;
    CHECK_FALSE(parse_config(kText, "many.toml", &config, &errors));
    INFO(joined(errors));
    REQUIRE(errors.size() == 7);
    const int kLines[] = {2, 4, 5, 6, 9, 10, 12};
    const char* const kKeys[] = {
        "general.mode", "camera.width", "camera.height", "camera.colour", "agv.p2", "tuning", "mot.particles"};
    for (std::size_t i = 0; i < errors.size(); ++i) {
        CHECK(errors[i].line == kLines[i]);
        CHECK(errors[i].key == kKeys[i]);
    }
}

TEST_CASE("a rule is not checked when one of its keys already failed")
{
    Config config;
    std::vector<ConfigError> errors;
    CHECK_FALSE(parse_config("[agv]\np1 = 5000\np2 = 40\n", "x.toml", &config, &errors));
    REQUIRE(errors.size() == 1);
    CHECK(errors[0].key == "agv.p1");
}

TEST_CASE("errors are appended and out is unchanged on error")
{
    Config config;
    config.path = "previous.toml";
    config.general.mode = "agv";
    config.camera.width = 1280;
    const Config before = config;
    std::vector<ConfigError> errors = {ConfigError {"earlier.toml", 1, 1, "", "kept"}};
    // Valid keys first: they must not leak into `out` when a later key fails.
    CHECK_FALSE(
        parse_config("[general]\nmode = \"slam\"\n[camera]\nheight = 720\nwidth = 1\n", "x.toml", &config, &errors));
    CHECK(config == before);
    REQUIRE(errors.size() == 2);
    CHECK(errors[0].message == "kept");
    CHECK(errors[1].key == "camera.width");
}

TEST_CASE("null out or errors are allowed")
{
    std::vector<ConfigError> errors;
    CHECK(parse_config("[general]\nmode = \"sar\"\n", "x.toml", nullptr, &errors));
    CHECK_FALSE(parse_config("[general]\nmode = 1\n", "x.toml", nullptr, &errors));
    CHECK(errors.size() == 1);
    Config config;
    CHECK_FALSE(parse_config("[general]\nmode = 1\n", "x.toml", &config, nullptr));
    CHECK(load_config("/nonexistent/ocellus.toml", nullptr, nullptr) == false);
}

TEST_CASE("a file that cannot be read is an error naming it")
{
    TempDir dir;
    struct Case {
        const char* name;
        std::string path;
        const char* message;
    };
    const Case kCases[] = {
        {"missing", (dir.path / "missing.toml").string(), "cannot open: No such file or directory"},
        {"a directory", dir.path.string(), "cannot read: is a directory"},
    };
    for (const Case& c : kCases) {
        SUBCASE(c.name)
        {
            Config config;
            const Config before = config;
            std::vector<ConfigError> errors;
            CHECK_FALSE(load_config(c.path, &config, &errors));
            CHECK(config == before);
            REQUIRE(errors.size() == 1);
            CHECK(errors[0].file == c.path);
            CHECK(errors[0].line == 0);
            CHECK(errors[0].message == c.message);
            CHECK(errors[0].to_string() == c.path + ": " + c.message);
        }
    }
    if (::geteuid() != 0) {
        SUBCASE("unreadable")
        {
            const fs::path file = dir.write("secret.toml", "[general]\nmode = \"sar\"\n");
            fs::permissions(file, fs::perms::none);
            std::vector<ConfigError> errors;
            CHECK_FALSE(load_config(file.string(), nullptr, &errors));
            REQUIRE(errors.size() == 1);
            CHECK(errors[0].message == "cannot open: Permission denied");
        }
    }
}

TEST_CASE("load_config reports errors with the path it was given")
{
    TempDir dir;
    const fs::path file = dir.write("typo.toml", "[general]\nmode = \"sar\"\n[sar]\nfeatures = 500\n\n\nfeatres = 3\n");
    std::vector<ConfigError> errors;
    CHECK_FALSE(load_config(file.string(), nullptr, &errors));
    REQUIRE(errors.size() == 1);
    CHECK(errors[0].to_string().rfind(
              file.string() + ":7:1: sar.featres: unknown key 'featres' in [sar]; did you mean 'features'?", 0) == 0);
}

TEST_CASE("relative paths are resolved against the file's folder")
{
    struct Case {
        const char* name;
        const char* file;
        const char* value;
        const char* expected;
    };
    const Case kCases[] = {
        {"parent folder", "/etc/ocellus/ocellus.toml", "../recordings/a", "/etc/recordings/a"},
        {"same folder", "/etc/ocellus/ocellus.toml", "./a/./b", "/etc/ocellus/a/b"},
        {"absolute stays", "/etc/ocellus/ocellus.toml", "/data/rec", "/data/rec"},
        {"empty stays empty", "/etc/ocellus/ocellus.toml", "", ""},
        {"relative name", "conf/x.toml", "rec", "conf/rec"},
        {"bare name keeps the path", "x.toml", "rec/a", "rec/a"},
    };
    for (const Case& c : kCases) {
        SUBCASE(c.name)
        {
            const std::string text = std::string("[camera]\ninput = \"") + c.value + "\"\n" + "[record]\noutput = \"" +
                c.value + "\"\n" + "[sar]\nobject = \"" + c.value + "\"\n" + "[mot]\ndetections = \"" + c.value +
                "\"\n";
            Config config;
            std::vector<ConfigError> errors;
            REQUIRE_MESSAGE(parse_config(text, c.file, &config, &errors), joined(errors));
            CHECK(config.camera.input == c.expected);
            CHECK(config.record.output == c.expected);
            CHECK(config.sar.object == c.expected);
            CHECK(config.mot.detections == c.expected);
        }
    }
    SUBCASE("strings that are not paths are kept")
    {
        Config config;
        std::vector<ConfigError> errors;
        REQUIRE(parse_config(
            "[camera]\ndevice = \"video3\"\n[gpio]\nchip = \"chip1\"\n", "/etc/ocellus/x.toml", &config, &errors));
        CHECK(config.camera.device == "video3");
        CHECK(config.gpio.chip == "chip1");
    }
    SUBCASE("load_config resolves against the absolute folder")
    {
        TempDir dir;
        const fs::path file = dir.write("x.toml", "[camera]\ninput = \"rec\"\n");
        Config config;
        std::vector<ConfigError> errors;
        REQUIRE(load_config(file.string(), &config, &errors));
        CHECK(config.camera.input == (dir.path / "rec").string());
    }
}

TEST_CASE("values of every type are stored")
{
    const char* const kText = "[general]\nmode = \"agv\"\nlog_level = \"debug\"\n"
                              "[camera]\nrate_hz = 25\nwidth = 1280\n" // a float key accepts an integer literal
                              "[replay]\nmax_frames = 1000000000\nloop = true\n"
                              "[agv]\ncamera_tilt_deg = -5\nttc_slow_s = 2.5\nttc_stop_s = 0.5\n"
                              "[gpio]\nestop_active_low = false\nestop_line = \"GPIO17\"\n"
                              "[head]\nudp_port = 65535\n";
    Config config;
    std::vector<ConfigError> errors;
    REQUIRE_MESSAGE(parse_config(kText, "x.toml", &config, &errors), joined(errors));
    CHECK(config.general.mode == "agv");
    CHECK(config.general.log_level == "debug");
    CHECK(config.camera.rate_hz == 25.0);
    CHECK(config.camera.width == 1280);
    CHECK(config.replay.max_frames == 1000000000);
    CHECK(config.replay.loop);
    CHECK(config.agv.camera_tilt_deg == -5.0);
    CHECK(config.agv.ttc_slow_s == 2.5);
    CHECK(config.agv.ttc_stop_s == 0.5);
    CHECK_FALSE(config.gpio.estop_active_low);
    CHECK(config.gpio.estop_line == "GPIO17");
    CHECK(config.head.udp_port == 65535);
}

TEST_CASE("a float key accepts an integer literal")
{
    struct Case {
        const char* text;
        double expected;
    };
    const Case kCases[] = {
        {"[camera]\nrate_hz = 25\n", 25.0},
        {"[camera]\nrate_hz = 1000\n", 1000.0},
        {"[camera]\nrate_hz = 12.5\n", 12.5},
        {"[camera]\nrate_hz = 1e2\n", 100.0},
    };
    for (const Case& c : kCases) {
        SUBCASE(c.text)
        {
            Config config;
            std::vector<ConfigError> errors;
            REQUIRE_MESSAGE(parse_config(c.text, "x.toml", &config, &errors), joined(errors));
            CHECK(config.camera.rate_hz == c.expected);
        }
    }
}

TEST_CASE("dotted keys and inline tables are the same keys")
{
    Config config;
    std::vector<ConfigError> errors;
    REQUIRE_MESSAGE(
        parse_config("camera.width = 320\nagv = { p1 = 5, p2 = 50 }\n", "x.toml", &config, &errors), joined(errors));
    CHECK(config.camera.width == 320);
    CHECK(config.agv.p1 == 5);
    CHECK(config.agv.p2 == 50);
    errors.clear();
    CHECK_FALSE(parse_config("camera.widht = 320\n", "x.toml", &config, &errors));
    REQUIRE(errors.size() == 1);
    CHECK(errors[0].key == "camera.widht");
    CHECK(errors[0].line == 1);
}

TEST_CASE("config_reference_markdown lists every key")
{
    const std::string markdown = config_reference_markdown();
    CHECK(markdown.rfind("| Key | Type | Default | Range or choices | Meaning |\n|---|", 0) == 0);
    std::size_t rows = 0;
    for (std::size_t at = markdown.find("\n| `"); at != std::string::npos; at = markdown.find("\n| `", at + 1)) {
        ++rows;
    }
    CHECK(rows == kAllKeys.size());
    for (const std::string& key : kAllKeys) {
        CHECK_MESSAGE(markdown.find("\n| `" + key + "` | ") != std::string::npos, key);
    }
    struct Row {
        const char* key;
        const char* row;
    };
    const Row kRows[] = {
        {"camera.width", "| `camera.width` | integer | `640` | 16..8192 | Frame width in pixels. |"},
        {"camera.rate_hz", "| `camera.rate_hz` | float | `30.0` | (0, 1000] |"},
        {"camera.input", "| `camera.input` | string (path) | `\"\"` |  |"},
        {"camera.backend", "| `camera.backend` | string | `\"replay\"` | `\"replay\"`, `\"v4l2\"`, `\"libcamera\"` |"},
        {"agv.max_disparity", "| `agv.max_disparity` | integer | `112` | 16..256, multiple of 16 |"},
        {"agv.census_width", "| `agv.census_width` | integer | `9` | 3..9, odd |"},
        {"replay.realtime", "| `replay.realtime` | boolean | `false` |  |"},
    };
    for (const Row& r : kRows) {
        CHECK_MESSAGE(markdown.find(r.row) != std::string::npos, r.key);
    }
    CHECK(markdown.find("- `agv.p1` < `agv.p2`") != std::string::npos);
}

} // namespace
} // namespace ocellus

TEST_CASE("the README's configuration reference is the one the binary prints")
{
    // After adding or changing a key: paste the output of `ocellus config-reference` over the table in
    // the README's Configuration section.
    std::ifstream in(std::string(OCELLUS_SOURCE_DIR) + "/README.md");
    REQUIRE(in);
    const std::string readme((std::istreambuf_iterator<char>(in)), std::istreambuf_iterator<char>());
    const std::string markdown = ocellus::config_reference_markdown();
    CHECK_MESSAGE(readme.find(markdown) != std::string::npos,
        "README.md's configuration table differs from `ocellus config-reference`: paste its output over it");
}
