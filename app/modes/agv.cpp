#include "modes/agv.h"

#include "modes/mode_util.h"
#include "recording/asl.h"

#include <opencv2/core.hpp>

#include <chrono>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <numbers>
#include <sstream>

namespace ocellus {

namespace {
constexpr std::size_t kLiveResultCapacity = 10000; // as the monitor mode: the first minutes live
constexpr std::size_t kFeedbackSamplesPerFrame = 256; // drive feedback drained per frame (live)
constexpr double kDegToRad = std::numbers::pi / 180.0;

std::string trim(const std::string& s)
{
    const auto b = s.find_first_not_of(" \t");
    if (b == std::string::npos) {
        return {};
    }
    const auto e = s.find_last_not_of(" \t");
    return s.substr(b, e - b + 1);
}

std::vector<std::string> split(const std::string& s, char sep)
{
    std::vector<std::string> out;
    std::string part;
    std::istringstream in(s);
    while (std::getline(in, part, sep)) {
        out.push_back(trim(part));
    }
    return out;
}

bool parse_numbers(const std::string& text, std::vector<double>* out)
{
    out->clear();
    for (const std::string& p : split(text, ',')) {
        char* end = nullptr;
        const double v = std::strtod(p.c_str(), &end);
        if (p.empty() || end == nullptr || *end != '\0' || !std::isfinite(v)) {
            return false;
        }
        out->push_back(v);
    }
    return true;
}

// Height (z of the translation) and downward tilt of cam0 from its T_BS, when T_BS is a vehicle-frame
// mounting (x forward, y left, z up). The camera's optical axis is T_BS's third column.
bool mounting_from_calibration(const CameraCalibration& c, double* height_m, double* tilt_rad)
{
    const double z = c.T_BS[11];
    if (!(z > 0.0)) {
        return false;
    }
    *height_m = z;
    *tilt_rad = std::atan2(-c.T_BS[10], c.T_BS[2]);
    return true;
}

const char* kind_name(char k)
{
    return k == 'A' ? "A" : "B";
}
} // namespace

bool parse_agv_map(const std::string& landmarks, const std::string& lines, agv::AgvMap* map, std::string* why)
{
    map->landmarks.clear();
    map->lines.clear();
    std::vector<double> v;
    for (const std::string& entry : split(landmarks, ';')) {
        if (entry.empty()) {
            continue;
        }
        const auto colon = entry.find(':');
        std::string rest = colon == std::string::npos ? "" : entry.substr(colon + 1);
        bool on_floor = false;
        if (const auto comma = rest.rfind(','); comma != std::string::npos && trim(rest.substr(comma + 1)) == "floor") {
            on_floor = true;
            rest = rest.substr(0, comma);
        }
        char* end = nullptr;
        const std::string id_text = colon == std::string::npos ? "" : trim(entry.substr(0, colon));
        const long id = std::strtol(id_text.c_str(), &end, 10);
        if (id_text.empty() || *end != '\0' || !parse_numbers(rest, &v) || v.size() != 4) {
            *why = "agv.landmarks: \"" + entry + "\" is not id:x,y,z,facing_deg[,floor]";
            return false;
        }
        agv::MapLandmark lm;
        lm.id = static_cast<int>(id);
        lm.position_m = cv::Vec3d(v[0], v[1], v[2]);
        lm.facing_yaw_rad = v[3] * kDegToRad;
        lm.on_floor = on_floor;
        map->landmarks.push_back(lm);
    }
    for (const std::string& entry : split(lines, ';')) {
        if (entry.empty()) {
            continue;
        }
        if (!parse_numbers(entry, &v) || v.size() != 4) {
            *why = "agv.lines: \"" + entry + "\" is not x1,y1,x2,y2";
            return false;
        }
        agv::MapLine line;
        line.a_m = cv::Vec2d(v[0], v[1]);
        line.b_m = cv::Vec2d(v[2], v[3]);
        map->lines.push_back(line);
    }
    std::string reason;
    if (!map->valid(&reason)) {
        *why = "agv.landmarks/agv.lines: " + reason;
        return false;
    }
    return true;
}

agv::AgvParams agv_params(const AgvConfig& agv, const agv::StereoCamera& cam)
{
    agv::AgvParams p;
    p.camera = cam;
    p.floor.max_disparity_px = agv.max_disparity;
    p.obstacles.min_height_m = agv.min_obstacle_height_m;
    p.collision.corridor_width_m = agv.corridor_width_m;
    p.collision.ttc_slow_s = agv.ttc_slow_s;
    p.collision.ttc_stop_s = agv.ttc_stop_s;
    p.collision.stop_distance_m = agv.stop_distance_m;
    p.interleave = agv.interleave;
    return p;
}

StereoParams agv_stereo_params(const AgvConfig& agv, const agv::StereoCamera& cam)
{
    StereoParams sp;
    sp.num_disparities = agv.max_disparity;
    sp.census.window_width = agv.census_width;
    sp.census.window_height = agv.census_height;
    sp.aggregation = agv.aggregation == "wta" ? StereoAggregation::Box
        : agv.aggregation == "sgm8"           ? StereoAggregation::Sgm8
                                              : StereoAggregation::Sgm4;
    sp.p1 = agv.p1;
    sp.p2 = agv.p2;
    sp.uniqueness_percent = agv.uniqueness_percent;
    sp.lr_check = agv.lr_check;
    sp.speckle_window_px = agv.speckle_window_px;
    sp.speckle_range_px = agv.speckle_range_px;
    sp.half_resolution = agv.half_resolution;
    sp.row_range.enabled = agv.row_range;
    sp.row_range.camera_height_m = cam.height_m;
    sp.row_range.tilt_rad = cam.tilt_rad;
    sp.row_range.focal_px = cam.f_px;
    sp.row_range.baseline_m = cam.baseline_m;
    sp.row_range.cy_px = cam.cy_px;
    sp.row_range.max_height_m = agv.max_object_height_m;
    return sp;
}

bool AgvProcessor::configure(
    const Config& config, const CameraInfo& camera, const ProcessorContext& context, std::string* why)
{
    config_ = config;
    context_ = context;
    if (camera.cameras < 2) {
        *why = "agv mode needs a stereo camera (camera.stereo, or a recording with cam0 and cam1); " + camera.name +
            " has one view";
        return false;
    }
    if (camera.format != PixelFormat::Grey8) {
        *why = std::string("agv mode needs grey frames; ") + camera.name + " delivers " +
            std::string(to_string(camera.format));
        return false;
    }
    const CameraCalibration& c0 = camera.calibration[0];
    const CameraCalibration& c1 = camera.calibration[1];
    if (!c0.known || !c1.known) {
        *why = "agv mode needs the calibration of both cameras (sensor.yaml of cam0 and cam1 in " + camera.name +
            ", or camera.calibration for a live camera)";
        return false;
    }
    const double baseline_m = std::hypot(c1.T_BS[3] - c0.T_BS[3], c1.T_BS[7] - c0.T_BS[7], c1.T_BS[11] - c0.T_BS[11]);
    if (!(baseline_m > 0.0)) {
        *why = "agv mode: the T_BS of cam0 and cam1 in " + camera.name + " give no baseline";
        return false;
    }
    agv::StereoCamera cam;
    cam.width_px = camera.width;
    cam.height_px = camera.height;
    cam.f_px = c0.fx;
    cam.cx_px = c0.cx;
    cam.cy_px = c0.cy;
    cam.baseline_m = baseline_m;
    if (!mounting_from_calibration(c0, &cam.height_m, &cam.tilt_rad)) {
        cam.height_m = config.agv.camera_height_m;
        cam.tilt_rad = config.agv.camera_tilt_deg * kDegToRad;
    }

    const StereoParams sp = agv_stereo_params(config.agv, cam);
    if (!matcher_.configure(sp, camera.width, camera.height, why)) {
        *why = "agv stereo: " + *why;
        return false;
    }

    params_ = agv_params(config.agv, cam);
    agv::AgvMap map;
    if (!parse_agv_map(config.agv.landmarks, config.agv.lines, &map, why)) {
        return false;
    }
    if (!navigator_.configure(params_, map, why)) {
        *why = "agv navigator: " + *why;
        return false;
    }

    // Odometry: the recording's file when replaying one that has it.
    odometry_.clear();
    odometry_next_ = 0;
    odometry_from_file_ = false;
    const std::string odometry_path = config.camera.input + "/odometry.csv";
    if (config.camera.backend == "replay" && std::filesystem::is_regular_file(odometry_path)) {
        std::string text;
        if (!asl::read_text_file(odometry_path, &text, why)) {
            return false;
        }
        asl::OdometryFile file = asl::parse_odometry(text, odometry_path);
        if (!file.problems.empty() && config.replay.on_error == "fail") {
            *why = file.problems.front().to_string();
            return false;
        }
        odometry_ = std::move(file.samples);
        odometry_from_file_ = true;
    } else {
        odometry_.resize(kFeedbackSamplesPerFrame);
    }

    if (!drives_.configure(config, why)) {
        return false;
    }
    drives_.set_publish_odometry(!odometry_from_file_ && !context.deterministic);
    capacity_ = context.expected_frames > 0 ? static_cast<std::size_t>(context.expected_frames) : kLiveResultCapacity;
    frames_.clear();
    frames_.reserve(capacity_);
    return true;
}

void AgvProcessor::start()
{
    agv::Pose2D start;
    start.x_m = config_.agv.start_x_m;
    start.y_m = config_.agv.start_y_m;
    start.yaw_rad = config_.agv.start_yaw_deg * kDegToRad;
    navigator_.reset_pose(start, odometry_from_file_ && !odometry_.empty() ? odometry_.front().t_ns : 0);
    drives_.start();
}

void AgvProcessor::stop()
{
    drives_.stop();
}

void AgvProcessor::process(int64_t frame_index, const Capture& capture)
{
    ++frames_seen_;
    if (capture.cameras < 2) {
        ++mono_frames_;
        return;
    }
    const ImageView left = capture.frames[0].view();
    const ImageView right = capture.frames[1].view();
    auto t0 = std::chrono::steady_clock::now();
    if (!matcher_.compute(left, right, &last_error_)) {
        ++failed_frames_;
        return;
    }
    stereo_ms_.record(ms_since(t0));

    // Odometry since the previous frame.
    std::span<const OdometrySample> odometry;
    if (odometry_from_file_) {
        const std::size_t begin = odometry_next_;
        while (odometry_next_ < odometry_.size() && odometry_[odometry_next_].t_ns <= capture.t_ns) {
            ++odometry_next_;
        }
        odometry = std::span<const OdometrySample>(odometry_.data() + begin, odometry_next_ - begin);
    } else if (!context_.deterministic) {
        odometry = std::span<const OdometrySample>(odometry_.data(), drives_.drain_odometry(odometry_));
    }

    t0 = std::chrono::steady_clock::now();
    agv::AgvOutput out;
    if (!navigator_.process(
            capture.t_ns, left.mat(), matcher_.disparity_q4(), matcher_.validity(), odometry, &out, &last_error_)) {
        ++failed_frames_;
        return;
    }
    (out.kind == agv::FrameKind::A_Landmarks ? navigate_a_ms_ : navigate_b_ms_).record(ms_since(t0));

    const int64_t estop_frame = config_.agv.sim_estop_frame;
    if (estop_frame >= 0 && frame_index == estop_frame) {
        drives_.press_estop(capture.t_ns);
    }
    const bool scheduled_estop = estop_frame >= 0 && frame_index >= estop_frame;
    const bool estop =
        scheduled_estop || (!context_.deterministic && (drives_.estop_pressed() || drives_.estop_latched()));

    AgvFrameResult r;
    r.t_ns = capture.t_ns;
    r.frame = frame_index;
    r.kind = out.kind == agv::FrameKind::A_Landmarks ? 'A' : 'B';
    r.obstacles = static_cast<int>(out.obstacles.size());
    r.in_corridor = out.collision.has_obstacle;
    r.distance_m = out.collision.has_obstacle ? out.collision.distance_m : -1.0;
    r.ttc_s = std::isfinite(out.collision.ttc_s) ? out.collision.ttc_s : -1.0;
    r.command = estop ? agv::SpeedCommand::Stop : out.command;
    r.estop = estop;
    r.v_cmd_mps = r.command == agv::SpeedCommand::Normal ? config_.agv.speed_mps
        : r.command == agv::SpeedCommand::Slow           ? config_.agv.slow_speed_mps
                                                         : 0.0;
    r.wheels = wheel_speeds(r.v_cmd_mps, 0.0, drives_.wheel_radius_m(), drives_.track_m());
    r.pose = out.pose;
    r.landmarks = static_cast<int>(out.landmarks.size());
    r.line_found = out.lines.found;
    r.position_corrected = out.position_corrected;
    r.yaw_corrected = out.yaw_corrected;
    r.corrections_rejected = out.corrections_rejected;
    r.odometry_samples = static_cast<int>(odometry.size());
    r.valid_fraction =
        static_cast<double>(cv::countNonZero(matcher_.validity())) / static_cast<double>(matcher_.validity().total());

    if (!drives_.command({capture.t_ns, r.v_cmd_mps, 0.0})) {
        ++commands_refused_;
    }
    ++counts_[static_cast<int>(r.command)];
    estop_frames_ += r.estop ? 1 : 0;
    position_corrections_ += r.position_corrected ? 1 : 0;
    yaw_corrections_ += r.yaw_corrected ? 1 : 0;
    corrections_rejected_ += static_cast<uint64_t>(r.corrections_rejected);
    if (r.command == agv::SpeedCommand::Slow && first_slow_frame_ < 0) {
        first_slow_frame_ = frame_index;
    }
    if (r.command == agv::SpeedCommand::Stop && first_stop_frame_ < 0) {
        first_stop_frame_ = frame_index;
    }
    last_ = r;
    last_obstacles_ = out.obstacles;
    last_landmarks_ = out.landmarks;
    last_floor_ = out.floor;
    if (frames_.size() < capacity_) {
        frames_.push_back(r);
    }
}

StageTimings AgvProcessor::stage_timings() const
{
    return {{"stereo", &stereo_ms_}, {"floor_obstacles_landmarks", &navigate_a_ms_},
        {"floor_obstacles_lines", &navigate_b_ms_}};
}

uint64_t AgvProcessor::digest() const
{
    uint64_t h = kFnvOffset;
    for (const AgvFrameResult& r : frames_) {
        const double values[] = {r.distance_m, r.ttc_s, r.v_cmd_mps, r.wheels.left_radps, r.wheels.right_radps,
            r.pose.x_m, r.pose.y_m, r.pose.yaw_rad, r.valid_fraction};
        const int ints[] = {r.obstacles, r.in_corridor, static_cast<int>(r.command), r.estop, r.landmarks, r.line_found,
            r.position_corrected, r.yaw_corrected, r.corrections_rejected, r.odometry_samples, r.kind};
        fnv1a(&h, &r.t_ns, sizeof r.t_ns);
        fnv1a(&h, values, sizeof values);
        fnv1a(&h, ints, sizeof ints);
    }
    return h;
}

nlohmann::json AgvProcessor::results() const
{
    nlohmann::json frames = nlohmann::json::array();
    for (const AgvFrameResult& r : frames_) {
        frames.push_back({{"t_ns", r.t_ns}, {"frame", r.frame}, {"kind", kind_name(r.kind)}, {"obstacles", r.obstacles},
            {"in_corridor", r.in_corridor}, {"distance_m", r.distance_m}, {"ttc_s", r.ttc_s},
            {"command", agv::to_string(r.command)}, {"estop", r.estop}, {"v_cmd_mps", r.v_cmd_mps},
            {"wheels_radps", {r.wheels.left_radps, r.wheels.right_radps}},
            {"pose", {r.pose.x_m, r.pose.y_m, r.pose.yaw_rad}}, {"landmarks", r.landmarks},
            {"line_found", r.line_found}, {"position_corrected", r.position_corrected},
            {"yaw_corrected", r.yaw_corrected}, {"corrections_rejected", r.corrections_rejected},
            {"odometry_samples", r.odometry_samples}, {"valid_fraction", r.valid_fraction}});
    }
    char digest_text[17];
    std::snprintf(digest_text, sizeof digest_text, "%016llx", static_cast<unsigned long long>(digest()));
    const agv::StereoCamera& cam = params_.camera;
    nlohmann::json totals = {{"frames_seen", frames_seen_}, {"frames_kept", frames_.size()},
        {"mono_frames", mono_frames_}, {"failed_frames", failed_frames_}, {"normal", counts_[0]}, {"slow", counts_[1]},
        {"stop", counts_[2]}, {"estop_frames", estop_frames_}, {"first_slow_frame", first_slow_frame_},
        {"first_stop_frame", first_stop_frame_}, {"position_corrections", position_corrections_},
        {"yaw_corrections", yaw_corrections_}, {"corrections_rejected", corrections_rejected_},
        {"odometry", odometry_from_file_ ? "recording" : (context_.deterministic ? "none" : "drives")}};
    return {{"camera",
                {{"f_px", cam.f_px}, {"cx_px", cam.cx_px}, {"cy_px", cam.cy_px}, {"baseline_m", cam.baseline_m},
                    {"height_m", cam.height_m}, {"tilt_rad", cam.tilt_rad}}},
        {"simd", StereoMatcher::simd_target()}, {"totals", totals}, {"digest", digest_text}, {"frames", frames},
        {"drives", drives_.report()}, {"commands_refused", commands_refused_}, {"last_error", last_error_}};
}

std::string AgvProcessor::status_text() const
{
    char ttc[24] = "none";
    if (last_.ttc_s >= 0.0) {
        std::snprintf(ttc, sizeof ttc, "%.1f s", last_.ttc_s);
    }
    char text[256];
    std::snprintf(text, sizeof text, "%s%s, obstacles %d, ttc %s; %s", agv::to_string(last_.command),
        last_.estop ? " (e-stop)" : "", last_.obstacles, ttc, drives_.status_text().c_str());
    return text;
}

} // namespace ocellus
