// ocellus: the appliance binary. Subcommands run the daemon, replay and record recordings, and
// check configurations. Exit status: 0 success, 1 runtime failure, 2 bad usage or configuration.

#include "camera/replay_camera.h"
#include "camera/v4l2_enumerate.h"
#include "config/config.h"
#include "head/calibrate_rotation.h"
#include "http/surface.h"
#include "modes/modes.h"
#include "modes/sar.h"
#include "runtime/log.h"
#include "runtime/notify.h"
#include "runtime/pipeline.h"
#include "runtime/record.h"
#include "runtime/signals.h"
#include "runtime/sources.h"
#include "sar/calibrate_projector.h"
#include "version.h"

#include <system_error>

#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <limits>
#include <optional>
#include <string>
#include <vector>

namespace ocellus {
namespace {

constexpr int kExitOk = 0;
constexpr int kExitFailure = 1;
constexpr int kExitUsage = 2;
constexpr int64_t kMaxPort = 65535;

const char* const kUsage = R"(usage: ocellus [-v|-q] <command> [options]

commands:
  run --config FILE [--report FILE.json] [--http-port N]
                                                run the configured pipeline (the daemon); --http-port
                                                serves the operator surface on port N (0: any free one)
  replay --config FILE --input PATH --report FILE.json [--max-frames N] [--realtime] [--http-port N]
                                                replay a recording through the pipeline (with the
                                                operator surface on port N)
  record --config FILE --output DIR [--frames N]
                                                record the configured camera as an ASL folder
  calibrate rotation --config FILE [--eye left|right] [--output FILE.yml] [--ros-camera-info FILE.yaml] [--force]
                                                pure-rotation self-calibration of one of the head's cameras
                                                (left by default; right: a stereo camera's second stream):
                                                the eye pans and tilts through head.calib_*; exit 1 when
                                                the parallax check flags a translation (--force: write anyway)
  calibrate oca --config FILE [--eye left|right] [--output FILE.yml] [--ros-camera-info FILE.yaml] [--force]
                                                optical-centre adjustment: the eye's lens moves along its axis
                                                to the position of least parallax (one rotation sweep per
                                                position), then the rotation calibration there; prints the
                                                head.left_oca_mm / right_oca_mm to set; exit 1 when it does
                                                not converge or parallax remains (--force: write anyway)
  calibrate projector --config FILE --capture DIR/POSE --projector WxH [--settle-ms N] [--force]
                                                one pose on the device: every pattern shown on the configured
                                                display (the projector), the camera frame exposed N ms (250)
                                                after it kept as DIR/POSE/NN.png
  calibrate projector --patterns DIR --projector WxH [--force]
                                                write the Gray-code patterns to project: DIR/NN.png in the
                                                projection order (00 white, 01 black, then the code)
  calibrate projector --captures DIR --projector WxH --board COLSxROWS --square M
                      [--camera-calibration FILE] --output FILE.yaml [--force]
                                                projector-camera calibration for sar.projector_calibration:
                                                DIR/<pose>/NN.png, one folder per chessboard pose (COLSxROWS
                                                inner corners of M metres), each holding the camera's
                                                capture of every pattern under the pattern's name; an
                                                existing output is replaced only with --force
  check-config FILE                             validate a configuration, start nothing
  config-reference                              print every configuration key (markdown)
  list-cameras                                  list V4L2 capture devices
  version                                       version, git hash and enabled features

options:
  -v  debug logging      -q  warnings and errors only
)";

// Fetches the value of `--name VALUE`; reports a usage error when it is missing.
bool take_value(const std::vector<std::string>& argv, std::size_t* i, std::string* out)
{
    if (*i + 1 >= argv.size()) {
        std::fprintf(stderr, "ocellus: %s needs a value\n", argv[*i].c_str());
        return false;
    }
    *out = argv[++*i];
    return true;
}

bool parse_count(const std::string& option, const std::string& text, int64_t* out)
{
    char* end = nullptr;
    errno = 0;
    const long long v = std::strtoll(text.c_str(), &end, 10);
    if (errno != 0 || end == text.c_str() || *end != '\0' || v < 0) {
        std::fprintf(stderr, "ocellus: %s: '%s' is not a non-negative integer\n", option.c_str(), text.c_str());
        return false;
    }
    *out = v;
    return true;
}

// Fetches the value of `--name N` as a non-negative integer.
bool take_count(const std::vector<std::string>& argv, std::size_t* i, std::optional<int64_t>* out)
{
    std::string text;
    int64_t n = 0;
    if (!take_value(argv, i, &text) || !parse_count(argv[*i - 1], text, &n)) {
        return false;
    }
    *out = n;
    return true;
}

bool load(const std::string& path, Config* config)
{
    std::vector<ConfigError> errors;
    if (!load_config(path, config, &errors)) {
        for (const ConfigError& e : errors) {
            std::fprintf(stderr, "%s\n", e.to_string().c_str());
        }
        return false;
    }
    return true;
}

void apply_log_level(const Config& config, std::optional<LogLevel> forced)
{
    LogLevel level = LogLevel::Info;
    if (forced) {
        level = *forced;
    } else if (!parse_log_level(config.general.log_level, &level)) {
        level = LogLevel::Info;
    }
    set_log_level(level);
}

bool write_json(const std::string& path, const nlohmann::json& json)
{
    const std::string tmp = path + ".tmp";
    {
        std::ofstream out(tmp);
        if (!out) {
            OCELLUS_LOG_ERROR("cannot write %s: %s", tmp.c_str(), std::generic_category().message(errno).c_str());
            return false;
        }
        out << json.dump(2) << '\n';
        if (!out.good()) {
            OCELLUS_LOG_ERROR("cannot write %s", tmp.c_str());
            return false;
        }
    }
    std::error_code ec;
    std::filesystem::rename(tmp, path, ec);
    if (ec) {
        OCELLUS_LOG_ERROR("cannot rename %s to %s: %s", tmp.c_str(), path.c_str(), ec.message().c_str());
        return false;
    }
    return true;
}

int run_pipeline_command(const Config& config, const std::string& report_path)
{
    std::string why;
    std::unique_ptr<ModeProcessor> processor = make_processor(config.general.mode, &why);
    if (!processor) {
        std::fprintf(stderr, "%s: %s\n", config.path.c_str(), why.c_str());
        return kExitUsage;
    }
    std::unique_ptr<Camera> camera = open_camera(config, &why);
    if (!camera) {
        std::fprintf(stderr, "%s\n", why.c_str());
        return kExitFailure;
    }
    ProcessorContext context;
    context.deterministic = replay_is_deterministic(config);
    context.detect_delay_frames = config.replay.detect_delay_frames;
    context.expected_frames = std::max<int64_t>(0, replay_capture_count(*camera));
    if (config.replay.max_frames > 0 &&
        (context.expected_frames == 0 || config.replay.max_frames < context.expected_frames)) {
        context.expected_frames = config.replay.max_frames;
    }
    if (!processor->configure(config, camera->info(), context, &why)) {
        std::fprintf(stderr, "%s: %s\n", config.path.c_str(), why.c_str());
        return kExitUsage;
    }

    install_stop_signals();
    Notifier notifier;
    PipelineOptions options;
    options.deterministic = context.deterministic;
    options.max_frames = config.replay.max_frames;
    options.timeout_ms = config.camera.timeout_ms;
    OCELLUS_LOG_INFO("%s mode on %s (%dx%d %s, %s)", config.general.mode.c_str(), camera->info().name.c_str(),
        camera->info().width, camera->info().height, std::string(to_string(camera->info().format)).c_str(),
        context.deterministic ? "replay, deterministic" : "live");
    std::unique_ptr<OperatorSurface> surface;
    if (config.http.enabled) {
        surface = OperatorSurface::create(config, camera->info(), *processor, &why);
        if (!surface) {
            std::fprintf(stderr, "%s\n", why.c_str());
            return kExitFailure;
        }
        options.observer = surface.get();
        surface->start();
    }
    PipelineResult result;
    run_pipeline(*camera, *processor, options, notifier, &result);
    if (surface) {
        surface->stop();
    }
    notifier.stopping();
    OCELLUS_LOG_INFO("processed %llu of %llu frames (%llu dropped, %llu skipped) in %.2f s, %.1f fps",
        static_cast<unsigned long long>(result.frames_processed), static_cast<unsigned long long>(result.frames_in),
        static_cast<unsigned long long>(result.frames_dropped), static_cast<unsigned long long>(result.camera.skipped),
        result.wall_s, result.fps);
    if (!report_path.empty()) {
        if (!write_json(report_path, make_report(result, *processor, camera->info(), config.general.mode))) {
            return kExitFailure;
        }
        OCELLUS_LOG_INFO("report written to %s", report_path.c_str());
    }
    if (!result.ok) {
        OCELLUS_LOG_ERROR("%s", result.error.c_str());
        return kExitFailure;
    }
    return kExitOk;
}

int cmd_version()
{
    std::printf("ocellus %s (git %s) %s\n", OCELLUS_VERSION, OCELLUS_GIT_HASH, OCELLUS_SYSTEM_PROCESSOR);
    std::printf("modes: %s\n", available_modes());
    std::printf("features: replay record%s%s%s\n", OCELLUS_WITH_LIBCAMERA ? " libcamera" : "",
        OCELLUS_WITH_GPIOD ? " libgpiod" : "", OCELLUS_WITH_SYSTEMD ? " systemd" : "");
    return kExitOk;
}

int cmd_list_cameras()
{
    std::string why;
    std::vector<V4l2DeviceInfo> devices;
    if (int rc = enumerate_v4l2_devices("/dev", &devices, &why); rc < 0) {
        std::fprintf(stderr, "ocellus: list-cameras: %s\n", why.c_str());
        return kExitFailure;
    }
    if (devices.empty()) {
        std::printf("no V4L2 capture devices under /dev\n");
    }
    for (const V4l2DeviceInfo& d : devices) {
        std::printf("%s: %s (driver %s, bus %s)%s\n", d.path.c_str(), d.card.c_str(), d.driver.c_str(), d.bus.c_str(),
            d.capture ? "" : " [no capture]");
        for (const std::string& format : d.formats) {
            std::printf("    %s\n", format.c_str());
        }
    }
    return kExitOk;
}

// The arguments `ocellus calibrate rotation` and `calibrate oca` share, the config loaded and the
// camera opened; kExitOk to go on, else the exit code.
struct EyeCalibrationSetup {
    Config config;
    RotationCalibrationRequest request;
    std::unique_ptr<Camera> camera;
};
int setup_eye_calibration(const char* target, const std::vector<std::string>& args, std::size_t i,
    std::optional<LogLevel> forced, EyeCalibrationSetup* out)
{
    std::string config_path;
    RotationCalibrationRequest& request = out->request;
    bool output_given = false;
    for (; i < args.size(); ++i) {
        const std::string& a = args[i];
        bool ok = true;
        if (a == "--config") {
            ok = take_value(args, &i, &config_path);
        } else if (a == "--output") {
            ok = take_value(args, &i, &request.yaml_path);
            output_given = true;
        } else if (a == "--ros-camera-info") {
            ok = take_value(args, &i, &request.ros_camera_info_path);
        } else if (a == "--force") {
            request.force = true;
        } else if (a == "--eye") {
            std::string eye;
            ok = take_value(args, &i, &eye);
            if (ok && eye != "left" && eye != "right") {
                std::fprintf(stderr, "ocellus calibrate %s: --eye %s: want left or right\n", target, eye.c_str());
                return kExitUsage;
            }
            request.eye = eye == "right" ? RotationEye::Right : RotationEye::Left;
        } else {
            std::fprintf(stderr, "ocellus calibrate %s: unknown argument %s\n%s", target, a.c_str(), kUsage);
            return kExitUsage;
        }
        if (!ok) {
            return kExitUsage;
        }
    }
    if (config_path.empty()) {
        std::fprintf(stderr, "ocellus calibrate %s: --config FILE is required\n", target);
        return kExitUsage;
    }
    if (!load(config_path, &out->config)) {
        return kExitUsage;
    }
    apply_log_level(out->config, forced);
    if (!output_given) {
        request.yaml_path = out->config.head.calib_output;
    }
    std::string why;
    out->camera = open_camera(out->config, &why);
    if (!out->camera) {
        std::fprintf(stderr, "ocellus calibrate %s: %s\n", target, why.c_str());
        return kExitFailure;
    }
    return kExitOk;
}

void print_eye_calibration(const RotationCalibrationReport& r, const RotationCalibrationRequest& request)
{
    const calib::Intrinsics& k = r.session.calib.K;
    const calib::ParallaxResult& p = r.session.parallax;
    std::printf("views %d, tracks %d, observations %d (%d outliers), head moved for %.1f s, reached the schedule "
                "within %.4f deg\n",
        r.session.views, r.session.tracks, r.session.calib.observations, r.session.calib.outliers, r.settle_s,
        r.max_orientation_error_deg);
    std::printf("fx %.3f fy %.3f cx %.3f cy %.3f k1 %.5f px, rms %.3f px\n", k.fx_px, k.fy_px, k.cx_px, k.cy_px, k.k1,
        r.session.calib.rms_px);
    std::printf("parallax: %s (z %.2f, parallax rms %.3f px over %d pairs)\n",
        p.flag ? "FLAGGED, the centre of projection translates" : "none, a pure rotation", p.z, p.parallax_rms_px,
        p.pairs);
    if (r.written) {
        if (!request.yaml_path.empty()) {
            std::printf("calibration written to %s\n", request.yaml_path.c_str());
        }
        if (!request.ros_camera_info_path.empty()) {
            std::printf("camera_info written to %s\n", request.ros_camera_info_path.c_str());
        }
    }
}

// `ocellus calibrate rotation`.
int calibrate_rotation_target(const std::vector<std::string>& args, std::size_t i, std::optional<LogLevel> forced)
{
    EyeCalibrationSetup setup;
    if (const int rc = setup_eye_calibration("rotation", args, i, forced, &setup); rc != kExitOk) {
        return rc;
    }
    RotationCalibrationReport r;
    std::string why;
    if (!calibrate_head_rotation(setup.config, *setup.camera, setup.request, &r, &why)) {
        std::fprintf(stderr, "ocellus calibrate rotation: %s\n", why.c_str());
        return kExitFailure;
    }
    print_eye_calibration(r, setup.request);
    if (r.session.parallax.flag && !setup.request.force) {
        std::fprintf(stderr,
            "ocellus calibrate rotation: parallax flagged: the camera does not rotate about its centre of projection "
            "(adjust the optical centre, or --force to write the calibration anyway); nothing written\n");
        return kExitFailure;
    }
    return kExitOk;
}

// `ocellus calibrate oca`.
int calibrate_oca_target(const std::vector<std::string>& args, std::size_t i, std::optional<LogLevel> forced)
{
    EyeCalibrationSetup setup;
    if (const int rc = setup_eye_calibration("oca", args, i, forced, &setup); rc != kExitOk) {
        return rc;
    }
    OcaCalibrationReport r;
    std::string why;
    if (!calibrate_head_oca(setup.config, *setup.camera, setup.request, &r, &why)) {
        std::fprintf(stderr, "ocellus calibrate oca: %s\n", why.c_str());
        return kExitFailure;
    }
    for (const calib::OcaSample& m : r.search.samples) {
        std::printf("lens %8.3f mm: parallax score %8.4f +- %.4f px^2 (z %.2f%s)\n", m.position_mm, m.score_px2,
            m.score_se_px2, m.z, m.flag ? ", flagged" : "");
    }
    const char* verdict = r.search.converged ? "converged"
        : r.search.beyond_range              ? "BEYOND THE RANGE: the lens stops at its end"
                                             : "NOT CONVERGED within head.oca_max_sweeps";
    std::printf("least parallax at %.3f mm (%s; started at %.3f mm, curvature %.4f px^2/mm^2, z %.1f)\n", r.lens_mm,
        verdict, r.start_mm, r.search.curvature_px2_per_mm2, r.search.curvature_z);
    std::printf("check at the result: ");
    print_eye_calibration(r.at_result, setup.request);
    const bool good = r.search.converged && !r.at_result.session.parallax.flag;
    if (good) {
        std::printf("set in the config: %s = %.3f\n", r.key, r.lens_mm);
        return kExitOk;
    }
    std::fprintf(stderr, "ocellus calibrate oca: %s%s\n",
        r.at_result.session.parallax.flag ? "parallax still flagged at the result" : "the search did not converge",
        r.at_result.written ? " (written: --force)" : "; nothing written");
    return setup.request.force ? kExitOk : kExitFailure;
}

// Parses "WxH" (positive integers) for `option`.
bool parse_size(const std::string& option, const std::string& text, cv::Size* out)
{
    const std::size_t x = text.find('x');
    int64_t w = 0;
    int64_t h = 0;
    if (x == std::string::npos || !parse_count(option, text.substr(0, x), &w) ||
        !parse_count(option, text.substr(x + 1), &h) || w < 1 || h < 1 || w > std::numeric_limits<int>::max() ||
        h > std::numeric_limits<int>::max()) {
        std::fprintf(stderr, "ocellus: %s: '%s' is not WIDTHxHEIGHT\n", option.c_str(), text.c_str());
        return false;
    }
    *out = cv::Size(static_cast<int>(w), static_cast<int>(h));
    return true;
}

// `ocellus calibrate projector`: --patterns writes the images to project, --captures calibrates.
int calibrate_projector_target(const std::vector<std::string>& args, std::size_t i, std::optional<LogLevel> forced)
{
    set_log_level(forced.value_or(LogLevel::Info));
    std::string patterns_dir;
    std::string config_path;
    std::string text;
    ProjectorCalibrationRequest request;
    ProjectorCaptureRequest capture;
    for (; i < args.size(); ++i) {
        const std::string& a = args[i];
        bool ok = true;
        if (a == "--patterns") {
            ok = take_value(args, &i, &patterns_dir);
        } else if (a == "--config") {
            ok = take_value(args, &i, &config_path);
        } else if (a == "--capture") {
            ok = take_value(args, &i, &capture.pose_dir);
        } else if (a == "--settle-ms") {
            char* end = nullptr;
            ok = take_value(args, &i, &text);
            const long v = ok ? std::strtol(text.c_str(), &end, 10) : 0;
            if (ok && (end == text.c_str() || *end != '\0' || v < 0 || v > 10000)) {
                std::fprintf(stderr, "ocellus: --settle-ms: '%s' is not a whole number of milliseconds 0..10000\n",
                    text.c_str());
                ok = false;
            }
            capture.settle_ms = static_cast<int>(v);
        } else if (a == "--captures") {
            ok = take_value(args, &i, &request.captures_dir);
        } else if (a == "--projector") {
            ok = take_value(args, &i, &text) && parse_size(a, text, &request.projector_size);
        } else if (a == "--board") {
            ok = take_value(args, &i, &text) && parse_size(a, text, &request.board_inner_corners);
        } else if (a == "--square") {
            char* end = nullptr;
            ok = take_value(args, &i, &text);
            request.square_size_m = ok ? std::strtod(text.c_str(), &end) : 0;
            if (ok && (end == text.c_str() || *end != '\0' || !(request.square_size_m > 0))) {
                std::fprintf(stderr, "ocellus: --square: '%s' is not a positive length in metres\n", text.c_str());
                ok = false;
            }
        } else if (a == "--camera-calibration") {
            ok = take_value(args, &i, &request.camera_calibration_path);
        } else if (a == "--output") {
            ok = take_value(args, &i, &request.output_path);
        } else if (a == "--force") {
            request.force = true;
        } else {
            std::fprintf(stderr, "ocellus calibrate projector: unknown argument %s\n%s", a.c_str(), kUsage);
            return kExitUsage;
        }
        if (!ok) {
            return kExitUsage;
        }
    }
    const int steps =
        (patterns_dir.empty() ? 0 : 1) + (request.captures_dir.empty() ? 0 : 1) + (capture.pose_dir.empty() ? 0 : 1);
    if (steps != 1 || request.projector_size.area() == 0) {
        std::fprintf(stderr,
            "ocellus calibrate projector: one of --patterns DIR, --capture DIR (with --config) or "
            "--captures DIR, and --projector WxH, are required\n");
        return kExitUsage;
    }
    std::string why;
    if (!capture.pose_dir.empty()) {
        if (config_path.empty()) {
            std::fprintf(
                stderr, "ocellus calibrate projector: --capture needs --config FILE (its camera and display)\n");
            return kExitUsage;
        }
        Config config;
        if (!load(config_path, &config)) {
            return kExitUsage;
        }
        apply_log_level(config, forced);
        capture.projector_size = request.projector_size;
        capture.force = request.force;
        std::unique_ptr<Display> display;
        std::string backend;
        if (!open_output_display(config, capture.projector_size.width, capture.projector_size.height, "--projector",
                &display, &backend, &why)) {
            std::fprintf(stderr, "ocellus calibrate projector: %s\n", why.c_str());
            return kExitFailure;
        }
        if (!display) {
            std::fprintf(stderr,
                "ocellus calibrate projector: display.backend = \"none\": the patterns need the "
                "projector (file or drm)\n");
            return kExitFailure;
        }
        std::unique_ptr<Camera> camera = open_camera(config, &why);
        if (!camera || camera->start() != 0) {
            std::fprintf(
                stderr, "ocellus calibrate projector: %s\n", camera ? camera->last_error().c_str() : why.c_str());
            return kExitFailure;
        }
        int written = 0;
        const bool ok = capture_projector_patterns(*camera, *display, capture, &written, &why);
        camera->stop();
        display->close();
        if (!ok) {
            std::fprintf(stderr, "ocellus calibrate projector: %s\n", why.c_str());
            return kExitFailure;
        }
        std::printf("%d patterns shown on %s and captured from %s into %s\n", written, backend.c_str(),
            camera->info().name.c_str(), capture.pose_dir.c_str());
        return kExitOk;
    }
    if (!patterns_dir.empty()) {
        int written = 0;
        if (!write_projector_patterns(patterns_dir, request.projector_size, request.force, &written, &why)) {
            std::fprintf(stderr, "ocellus calibrate projector: %s\n", why.c_str());
            return kExitFailure;
        }
        std::printf("%d patterns for a %dx%d projector written to %s (00 white, 01 black, 02..%02d Gray code)\n",
            written, request.projector_size.width, request.projector_size.height, patterns_dir.c_str(), written - 1);
        return kExitOk;
    }
    if (request.board_inner_corners.area() == 0 || !(request.square_size_m > 0) || request.output_path.empty()) {
        std::fprintf(stderr,
            "ocellus calibrate projector: --captures needs --board COLSxROWS, --square M and "
            "--output FILE.yaml\n");
        return kExitUsage;
    }
    calib::ProjectorCalibration r;
    if (!calibrate_projector_captures(request, &r, &why)) {
        std::fprintf(stderr, "ocellus calibrate projector: %s\n", why.c_str());
        return kExitFailure;
    }
    std::printf("poses %zu:", r.poses.size());
    for (std::size_t k = 0; k < r.poses.size(); ++k) {
        std::printf(" %s %d corners%s", r.poses[k].c_str(), r.corners_per_pose[k], k + 1 < r.poses.size() ? "," : "\n");
    }
    const cv::Matx33d& Kc = r.camera.camera_matrix;
    const cv::Matx33d& Kp = r.projector_matrix;
    const cv::Matx44d& X = r.T_proj_from_cam;
    std::printf("camera (%s) fx %.3f fy %.3f cx %.3f cy %.3f px, rms %.3f px\n", r.camera_given ? "given" : "Zhang",
        Kc(0, 0), Kc(1, 1), Kc(0, 2), Kc(1, 2), r.camera.rms_px);
    std::printf("projector %dx%d fx %.3f fy %.3f cx %.3f cy %.3f px, rms %.3f px\n", r.projector_width,
        r.projector_height, Kp(0, 0), Kp(1, 1), Kp(0, 2), Kp(1, 2), r.projector_rms_px);
    std::printf("T_proj_from_cam t %.1f %.1f %.1f mm, stereo rms %.3f px\n", X(0, 3) * 1e3, X(1, 3) * 1e3,
        X(2, 3) * 1e3, r.stereo_rms_px);
    std::printf("calibration written to %s\n", request.output_path.c_str());
    return kExitOk;
}

// `ocellus calibrate TARGET ...`: one entry per calibration target.
struct CalibrateTarget {
    const char* name;
    int (*run)(const std::vector<std::string>& args, std::size_t i, std::optional<LogLevel> forced);
};
constexpr CalibrateTarget kCalibrateTargets[] = {
    {"rotation", calibrate_rotation_target},
    {"oca", calibrate_oca_target},
    {"projector", calibrate_projector_target},
};

int cmd_calibrate(const std::vector<std::string>& args, std::size_t i, std::optional<LogLevel> forced)
{
    std::string names;
    for (const CalibrateTarget& t : kCalibrateTargets) {
        names += names.empty() ? t.name : std::string(", ") + t.name;
        if (i < args.size() && args[i] == t.name) {
            return t.run(args, i + 1, forced);
        }
    }
    std::fprintf(stderr, "ocellus calibrate: %s%s (targets: %s)\n",
        i < args.size() ? "unknown target " : "a target is required", i < args.size() ? args[i].c_str() : "",
        names.c_str());
    return kExitUsage;
}

int main_impl(int argc, char** argv)
{
    std::vector<std::string> args(argv + 1, argv + argc);
    std::optional<LogLevel> forced_level;
    std::size_t i = 0;
    for (; i < args.size() && args[i].size() > 1 && args[i][0] == '-'; ++i) {
        if (args[i] == "-v") {
            forced_level = LogLevel::Debug;
        } else if (args[i] == "-q") {
            forced_level = LogLevel::Warning;
        } else if (args[i] == "-h" || args[i] == "--help") {
            std::fputs(kUsage, stdout);
            return kExitOk;
        } else {
            std::fprintf(stderr, "ocellus: unknown option %s\n%s", args[i].c_str(), kUsage);
            return kExitUsage;
        }
    }
    if (i >= args.size()) {
        std::fputs(kUsage, stderr);
        return kExitUsage;
    }
    const std::string command = args[i++];
    set_log_level(forced_level.value_or(LogLevel::Info));

    if (command == "version") {
        return cmd_version();
    }
    if (command == "config-reference") {
        std::fputs(config_reference_markdown().c_str(), stdout);
        return kExitOk;
    }
    if (command == "list-cameras") {
        return cmd_list_cameras();
    }
    if (command == "calibrate") {
        return cmd_calibrate(args, i, forced_level);
    }
    if (command == "check-config") {
        if (i + 1 != args.size()) {
            std::fprintf(stderr, "usage: ocellus check-config FILE\n");
            return kExitUsage;
        }
        Config config;
        if (!load(args[i], &config)) {
            return kExitUsage;
        }
        std::printf("%s: ok (mode %s)\n", args[i].c_str(), config.general.mode.c_str());
        return kExitOk;
    }

    std::string config_path;
    std::string report;
    std::string input;
    std::string output;
    std::optional<int64_t> max_frames;
    std::optional<int64_t> frames;
    std::optional<int64_t> http_port;
    bool realtime = false;
    for (; i < args.size(); ++i) {
        const std::string& a = args[i];
        bool ok = true;
        if (a == "--config") {
            ok = take_value(args, &i, &config_path);
        } else if (a == "--report" && (command == "run" || command == "replay")) {
            ok = take_value(args, &i, &report);
        } else if (a == "--input" && command == "replay") {
            ok = take_value(args, &i, &input);
        } else if (a == "--max-frames" && command == "replay") {
            ok = take_count(args, &i, &max_frames);
        } else if (a == "--http-port" && (command == "run" || command == "replay")) {
            ok = take_count(args, &i, &http_port);
            if (ok && *http_port > kMaxPort) {
                std::fprintf(stderr, "ocellus %s: --http-port %lld is not a TCP port\n", command.c_str(),
                    static_cast<long long>(*http_port));
                ok = false;
            }
        } else if (a == "--realtime" && command == "replay") {
            realtime = true;
        } else if (a == "--output" && command == "record") {
            ok = take_value(args, &i, &output);
        } else if (a == "--frames" && command == "record") {
            ok = take_count(args, &i, &frames);
        } else {
            std::fprintf(stderr, "ocellus %s: unknown argument %s\n%s", command.c_str(), a.c_str(), kUsage);
            return kExitUsage;
        }
        if (!ok) {
            return kExitUsage;
        }
    }
    if (command != "run" && command != "replay" && command != "record") {
        std::fprintf(stderr, "ocellus: unknown command %s\n%s", command.c_str(), kUsage);
        return kExitUsage;
    }
    if (config_path.empty()) {
        std::fprintf(stderr, "ocellus %s: --config FILE is required\n", command.c_str());
        return kExitUsage;
    }
    Config config;
    if (!load(config_path, &config)) {
        return kExitUsage;
    }
    apply_log_level(config, forced_level);

    if (http_port) {
        config.http.enabled = true;
        config.http.port = static_cast<int>(*http_port);
    }
    if (command == "run") {
        return run_pipeline_command(config, report);
    }
    if (command == "replay") {
        if (input.empty() || report.empty()) {
            std::fprintf(stderr, "ocellus replay: --input PATH and --report FILE.json are required\n");
            return kExitUsage;
        }
        config.camera.backend = "replay";
        config.camera.input = input;
        config.replay.realtime = realtime;
        if (max_frames) {
            config.replay.max_frames = *max_frames;
        }
        return run_pipeline_command(config, report);
    }
    // record
    if (output.empty()) {
        std::fprintf(stderr, "ocellus record: --output DIR is required\n");
        return kExitUsage;
    }
    install_stop_signals();
    Notifier notifier;
    const RecordResult r = run_record(config, output, frames.value_or(config.record.frames), notifier);
    notifier.stopping();
    OCELLUS_LOG_INFO("wrote %llu frames to %s", static_cast<unsigned long long>(r.frames_written), output.c_str());
    if (!r.ok) {
        OCELLUS_LOG_ERROR("%s", r.error.c_str());
        return kExitFailure;
    }
    return kExitOk;
}

} // namespace
} // namespace ocellus

int main(int argc, char** argv)
{
    try {
        return ocellus::main_impl(argc, argv);
    } catch (const std::exception& e) {
        std::fprintf(stderr, "ocellus: fatal: %s\n", e.what());
        return 1;
    }
}
