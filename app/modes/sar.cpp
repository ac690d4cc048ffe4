#include "modes/sar.h"

#include "calib/calib_io.h"
#include "calib/projector_calib.h"
#include "display/drm_display.h"
#include "display/file_display.h"
#include "modes/mode_util.h"
#include "sar/threshold.h"

#include <opencv2/calib3d.hpp>
#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <optional>
#include <span>

namespace ocellus {

namespace {

constexpr std::size_t kLiveResultCapacity = 10000; // as the other modes: the first minutes live
constexpr const char* kProjectorLineName = "projector_enable";

double rounded(double v, double step)
{
    return std::round(v / step) * step;
}

nlohmann::json vec3(const cv::Vec3d& v, double step)
{
    return {rounded(v[0], step), rounded(v[1], step), rounded(v[2], step)};
}

cv::Vec3d rotation_vector(const cv::Matx33d& R)
{
    cv::Vec3d r;
    cv::Rodrigues(R, r);
    return r;
}

bool read_image(const std::string& key, const std::string& path, cv::Mat* out, std::string* why)
{
    try {
        *out = cv::imread(path, cv::IMREAD_COLOR);
    } catch (const cv::Exception&) {
        out->release();
    }
    if (out->empty()) {
        *why = key + " = \"" + path + "\": cannot read the image (" +
            (std::filesystem::exists(path) ? "not an image OpenCV decodes" : "no such file") + ")";
        return false;
    }
    return true;
}

// The camera's intrinsics: a calibration file when given, else what the camera reports.
bool camera_intrinsics(const Config& config, const CameraInfo& camera, SarGeometry* g, std::string* why)
{
    const std::string& path = config.sar.camera_calibration;
    if (!path.empty()) {
        calib::CameraCalibration c;
        if (!calib::read_calibration_yaml(path, &c, why)) {
            *why = "sar.camera_calibration: " + *why;
            return false;
        }
        if (c.image_width > 0 && (c.image_width != camera.width || c.image_height != camera.height)) {
            *why = "sar.camera_calibration = \"" + path + "\" is for " + std::to_string(c.image_width) + "x" +
                std::to_string(c.image_height) + " images, the camera delivers " + std::to_string(camera.width) +
                "x" + std::to_string(camera.height);
            return false;
        }
        g->K_cam = c.camera_matrix;
        g->dist_cam = c.distortion;
        return true;
    }
    const CameraCalibration& k = camera.calibration[0];
    if (!k.known || !(k.fx > 0) || !(k.fy > 0)) {
        *why = "sar.camera_calibration: " + camera.name +
            " reports no intrinsics (no cam0/sensor.yaml); set sar.camera_calibration to a calibration YAML";
        return false;
    }
    g->K_cam = cv::Matx33d(k.fx, 0, k.cx, 0, k.fy, k.cy, 0, 0, 1);
    g->dist_cam.assign(std::begin(k.distortion), std::end(k.distortion));
    if (std::all_of(g->dist_cam.begin(), g->dist_cam.end(), [](double d) { return d == 0.0; })) {
        g->dist_cam.clear();
    }
    return true;
}


} // namespace

bool open_output_display(const Config& config, int width, int height, const std::string& size_from,
    std::unique_ptr<Display>* out, std::string* backend, std::string* why)
{
    *backend = config.display.backend;
    if (*backend == "auto") {
        *backend = config.camera.backend == "replay" ? "file" : "drm";
    }
    if (*backend == "none") {
        return true;
    }
    if (*backend == "file") {
        const std::filesystem::path file(config.display.file);
        const std::filesystem::path folder = file.parent_path();
        if (config.display.file.empty() || (!folder.empty() && !std::filesystem::is_directory(folder))) {
            *why = "display.file = \"" + config.display.file + "\": " +
                (config.display.file.empty() ? std::string("empty") : "folder " + folder.string() + " does not exist");
            return false;
        }
        FileDisplayOptions o;
        o.path = config.display.file;
        o.width = width;
        o.height = height;
        if (open_file_display(o, *out, why) < 0) {
            *why = "display.file = \"" + config.display.file + "\": " + *why;
            return false;
        }
        return true;
    }
    DrmDisplayOptions o;
    o.device = config.display.device;
    o.connector = config.display.connector;
    o.mode = config.display.mode;
    if (open_drm_display(o, *out, why) < 0) {
        *why = "display.backend = \"drm\" (display.device \"" + o.device + "\", display.connector \"" + o.connector +
            "\", display.mode \"" + o.mode + "\"): " + *why;
        return false;
    }
    const DisplayInfo& info = (*out)->info();
    if (info.width < width || info.height < height) {
        *why = "display.mode: " + info.name + " shows " + std::to_string(info.width) + "x" +
            std::to_string(info.height) + ", smaller than " + std::to_string(width) + "x" + std::to_string(height) +
            " (" + size_from + ")";
        (*out)->close();
        out->reset();
        return false;
    }
    return true;
}

sar::DetectorParams sar_detector_params(const SarConfig& c)
{
    sar::DetectorParams dp;
    dp.object_features = c.features;
    dp.scene_features = c.features;
    dp.verified_points = c.verified_points;
    return dp;
}

sar::PlanarTrackerParams sar_tracker_params(const SarConfig& c, const CameraInfo& camera, sar::ThresholdMethod method)
{
    const sar::DetectorParams dp = sar_detector_params(c);
    sar::PlanarTrackerParams tp;
    tp.image_width = camera.width;
    tp.image_height = camera.height;
    tp.max_features = c.max_features;
    tp.max_new_features = dp.scene_features + dp.verified_points;
    tp.min_tracked = c.min_tracked;
    tp.detect_interval_frames = c.detect_every;
    tp.lk_window_px = c.lk_window_px;
    tp.lk_levels = c.lk_levels;
    tp.duplicate_px = c.duplicate_px;
    tp.threshold.histogram.method = method;
    tp.threshold.interval_frames = c.interval_frames;
    tp.threshold.max_features = std::max(tp.threshold.max_features, c.max_features);
    return tp;
}

bool read_projector_calibration(const std::string& path, SarGeometry* g, std::string* why)
{
    calib::ProjectorCalibration c;
    if (!calib::read_projector_calibration_yaml(path, &c, why)) {
        return false;
    }
    const cv::Matx44d& X = c.T_proj_from_cam;
    g->projector_width = c.projector_width;
    g->projector_height = c.projector_height;
    g->K_proj = c.projector_matrix;
    g->T_proj_from_cam.R = X.get_minor<3, 3>(0, 0);
    g->T_proj_from_cam.t = cv::Vec3d(X(0, 3), X(1, 3), X(2, 3));
    return true;
}

SarProcessor::~SarProcessor()
{
    stop();
}

bool SarProcessor::configure(
    const Config& config, const CameraInfo& camera, const ProcessorContext& context, std::string* why)
{
    const SarConfig& c = config.sar;
    context_ = context;
    context_.detect_delay_frames = c.detect_delay_frames;
    if (c.object.empty()) {
        *why = "sar.object: the sar mode needs the image of the planar object to track (set sar.object)";
        return false;
    }
    cv::Mat object;
    if (!read_image("sar.object", c.object, &object, why)) {
        return false;
    }
    if (c.content.empty()) {
        content_ = object;
    } else if (!read_image("sar.content", c.content, &content_, why)) {
        return false;
    }
    sar::ThresholdMethod method = sar::ThresholdMethod::Otsu;
    if (!sar::parse_threshold_method(c.threshold_method, &method)) {
        *why = "sar.threshold_method = \"" + c.threshold_method + "\" is not a threshold method";
        return false;
    }
    threshold_method_ = c.threshold_method;

    // Geometry: camera intrinsics, then the projector (calibrated, or at the camera).
    geometry_ = {};
    if (!camera_intrinsics(config, camera, &geometry_, why)) {
        return false;
    }
    if (c.projector_calibration.empty()) {
        geometry_.projector_width = camera.width;
        geometry_.projector_height = camera.height;
        geometry_.K_proj = geometry_.K_cam;
    } else if (!read_projector_calibration(c.projector_calibration, &geometry_, why)) {
        *why = "sar.projector_calibration: " + *why;
        return false;
    }

    // The object model and the detection step.
    const sar::DetectorParams dp = sar_detector_params(c);
    if (!sar::build_object_model(object, dp, &model_, why)) {
        *why = "sar.object = \"" + c.object + "\": " + *why;
        return false;
    }
    if (!detector_.configure(dp, &model_, why)) {
        *why = "sar.features: " + *why;
        return false;
    }
    const double world_per_object_px = c.object_width_m / object.cols;
    object_width_m_ = c.object_width_m;

    // The tracking step.
    sar::PlanarTrackerParams tp = sar_tracker_params(c, camera, method);
    tp.pose.K_cam = geometry_.K_cam;
    tp.pose.dist_cam = geometry_.dist_cam;
    tp.pose.world_per_object_px = world_per_object_px;
    if (!tracker_.configure(tp, &model_, why)) {
        *why = "sar: " + *why + " (sar.max_features, sar.min_tracked, sar.lk_window_px, sar.lk_levels, "
                                "sar.camera_calibration)";
        return false;
    }

    // The projection image.
    sar::RendererParams rp;
    rp.projector_width = geometry_.projector_width;
    rp.projector_height = geometry_.projector_height;
    rp.K_proj = geometry_.K_proj;
    rp.T_proj_from_cam = geometry_.T_proj_from_cam;
    rp.object_px = model_.size_px;
    rp.world_per_object_px = world_per_object_px;
    if (!renderer_.configure(rp, why)) {
        *why = "sar.projector_calibration: " + *why;
        return false;
    }
    snapshot_.create(camera.height, camera.width, CV_8UC1);

    // The projector output and its enable line.
    display_.reset();
    std::unique_ptr<Display> display;
    if (!open_output_display(config, geometry_.projector_width, geometry_.projector_height,
            "the projector resolution, sar.projector_calibration", &display, &display_backend_, why)) {
        return false;
    }
    if (display) {
        display_ = std::make_unique<DisplayWorker>(
            std::move(display), geometry_.projector_width, geometry_.projector_height, context.deterministic);
    }
    gpio_.reset();
    projector_line_ = -1;
    projector_on_ = false;
    if (!config.gpio.projector_line.empty()) {
        GpioOptions go;
        go.chip = config.gpio.chip;
        LineConfig line;
        line.name = kProjectorLineName;
        line.line = config.gpio.projector_line;
        line.direction = LineDirection::Output;
        line.active_low = config.gpio.projector_active_low;
        line.safe_level = false; // the projector is off unless the mode turns it on
        go.lines.push_back(line);
        if (open_gpio_lines(config.gpio.backend, go, gpio_, why) < 0) {
            *why = "gpio.projector_line \"" + config.gpio.projector_line + "\": " + *why;
            return false;
        }
        projector_line_ = gpio_->find(kProjectorLineName);
    }

    detect_stage_ = std::make_unique<SlowStage<DetectJob, sar::DetectionResult>>(
        context.deterministic ? StageMode::Deterministic : StageMode::Live, context_.detect_delay_frames,
        [this](const DetectJob& job) {
            sar::DetectionResult out;
            detector_.detect(job.grey, job.tracker_frame,
                std::span<const cv::Point2f>(job.quad.data(), static_cast<std::size_t>(job.quad_points)), &out);
            return out;
        });
    capacity_ = context.expected_frames > 0 ? static_cast<std::size_t>(context.expected_frames) : kLiveResultCapacity;
    frames_.clear();
    frames_.reserve(capacity_);
    counters_ = {};
    frames_seen_ = 0;
    was_tracking_ = false;
    showing_ = false;
    return true;
}

void SarProcessor::start()
{
    if (detect_stage_) {
        detect_stage_->start();
    }
    if (display_) {
        display_->start();
    }
}

void SarProcessor::stop()
{
    if (detect_stage_) {
        detect_stage_->stop();
    }
    set_projector(false);
    show_black();
    if (display_) {
        display_->stop(); // after the black frame is on screen
        take_display_counters();
    }
}

void SarProcessor::take_display_counters()
{
    const DisplayWorkerCounters c = display_->counters();
    counters_.display_frames = c.shown;
    counters_.display_errors = c.errors;
    counters_.display_dropped = c.dropped;
}

void SarProcessor::set_projector(bool on)
{
    if (on == projector_on_) {
        return;
    }
    if (gpio_ && projector_line_ >= 0) {
        if (gpio_->set(projector_line_, on) < 0) {
            ++counters_.gpio_errors;
            last_error_ = gpio_->last_error();
            if (on) {
                return; // stays off
            }
        }
    }
    projector_on_ = on;
    ++(on ? counters_.projector_enables : counters_.projector_disables);
}

void SarProcessor::show_black()
{
    if (!display_ || !showing_) {
        return;
    }
    display_->acquire().setTo(cv::Scalar::all(0));
    if (display_->submit() == 0) {
        showing_ = false;
    } else {
        last_error_ = display_->last_error();
    }
}

void SarProcessor::process(int64_t frame_index, const Capture& capture)
{
    ++frames_seen_;
    const Frame& frame = capture.frames[0];
    SarFrameResult rec;
    rec.t_ns = capture.t_ns;
    rec.frame = frame_index;

    // A detection result that takes effect at this frame.
    std::optional<sar::DetectionResult> arrived = detect_stage_->collect(frame_index);
    const int rejected_before = tracker_.rejected_results();

    // The tracking step.
    const sar::TrackResult& r = tracker_.track(frame.view(), arrived ? &*arrived : nullptr);
    track_ms_.record(r.times.lk_ms + r.times.transfer_ms);
    filter_ms_.record(r.times.filter_ms + r.times.threshold_ms);
    pnp_ms_.record(r.times.pnp_ms);
    if (arrived) {
        rec.detection_arrived = true;
        if (!arrived->ok()) {
            ++counters_.detections_empty;
        } else if (tracker_.rejected_results() != rejected_before) {
            ++counters_.detections_rejected;
        } else {
            ++counters_.detections_applied;
        }
    }
    counters_.features_added += static_cast<uint64_t>(r.added);
    counters_.duplicates += static_cast<uint64_t>(r.duplicates);
    if (r.tracking) {
        ++counters_.frames_tracked;
    } else {
        ++counters_.frames_lost;
        counters_.losses += was_tracking_ ? 1 : 0;
    }
    was_tracking_ = r.tracking;

    // Projector pose and the projection image.
    bool live = false;
    if (r.tracking && r.pose_ok) {
        rec.T_proj_from_world = geometry_.T_proj_from_cam * r.T_cam_from_world;
        const auto t0 = std::chrono::steady_clock::now();
        renderer_.render(content_, r.T_cam_from_world);
        if (display_) {
            // Into the worker's free buffer (projector-sized: no allocation), then handed over.
            cv::cvtColor(renderer_.image(), display_->acquire(), cv::COLOR_BGR2BGRA);
            render_ms_.record(ms_since(t0));
            const auto shown_before = static_cast<int64_t>(display_->counters().shown);
            if (display_->submit() == 0) {
                rec.display_frame = context_.deterministic ? shown_before : -1;
                showing_ = true;
                live = true;
            } else {
                last_error_ = display_->last_error();
            }
        } else {
            render_ms_.record(ms_since(t0));
            live = true;
        }
    }
    set_projector(live);
    if (!live) {
        show_black();
    }
    if (display_) {
        take_display_counters();
    }

    // The detection step, on the worker, on a copy of this frame's grey image.
    if (tracker_.detection_due()) {
        tracker_.grey().copyTo(snapshot_);
        DetectJob job;
        job.tracker_frame = r.frame_index;
        job.grey = snapshot_;
        const std::span<const cv::Point2f> quad = tracker_.detection_quad();
        job.quad_points = static_cast<int>(std::min(quad.size(), job.quad.size()));
        std::copy_n(quad.begin(), job.quad_points, job.quad.begin());
        tracker_.detection_started();
        if (detect_stage_->submit(frame_index, std::move(job))) {
            ++counters_.detections_run;
            rec.detection_started = true;
        } else {
            tracker_.detection_cancelled();
            ++counters_.detections_skipped;
        }
    }

    rec.tracking = r.tracking;
    rec.pose_ok = r.pose_ok;
    rec.projector_on = projector_on_;
    rec.features = r.features;
    rec.added = r.added;
    rec.duplicates = r.duplicates;
    rec.threshold_px = r.threshold_px;
    rec.t_nor = r.t_nor;
    if (r.tracking) {
        rec.corners_px = r.corners_px;
    }
    if (r.pose_ok) {
        rec.T_cam_from_world = r.T_cam_from_world;
    }
    last_ = rec;
    if (frames_.size() < capacity_) {
        frames_.push_back(rec);
    }
}

StageTimings SarProcessor::stage_timings() const
{
    StageTimings t = {{"track", &track_ms_}, {"filter", &filter_ms_}, {"pnp", &pnp_ms_}, {"render", &render_ms_}};
    if (display_) {
        t.emplace_back("display", &display_->show_ms());
    }
    if (detect_stage_) {
        t.emplace_back("detect", &detect_stage_->timing());
    }
    return t;
}

uint64_t SarProcessor::digest() const
{
    uint64_t h = kFnvOffset;
    for (const SarFrameResult& r : frames_) {
        const uint8_t flags[] = {r.tracking, r.pose_ok, r.projector_on, r.detection_started, r.detection_arrived};
        fnv1a(&h, &r.t_ns, sizeof r.t_ns);
        fnv1a(&h, flags, sizeof flags);
        fnv1a(&h, &r.features, sizeof r.features);
        fnv1a(&h, &r.added, sizeof r.added);
        fnv1a(&h, &r.duplicates, sizeof r.duplicates);
        fnv1a(&h, &r.threshold_px, sizeof r.threshold_px);
        fnv1a(&h, r.corners_px.data(), sizeof r.corners_px);
        fnv1a(&h, r.T_cam_from_world.R.val, sizeof r.T_cam_from_world.R.val);
        fnv1a(&h, r.T_cam_from_world.t.val, sizeof r.T_cam_from_world.t.val);
    }
    return h;
}

nlohmann::json SarProcessor::results() const
{
    constexpr double kPx = 0.01;
    constexpr double kMetre = 1e-4;
    constexpr double kRad = 1e-4;
    nlohmann::json frames = nlohmann::json::array();
    for (const SarFrameResult& r : frames_) {
        nlohmann::json f = {{"t_ns", r.t_ns}, {"frame", r.frame}, {"tracking", r.tracking}, {"features", r.features},
            {"added", r.added}, {"duplicates", r.duplicates}, {"threshold_px", rounded(r.threshold_px, 1e-3)},
            {"t_nor", rounded(r.t_nor, 1e-6)}, {"pose_ok", r.pose_ok}, {"projector", r.projector_on},
            {"detection_started", r.detection_started}, {"detection_arrived", r.detection_arrived},
            {"display_frame", r.display_frame}};
        if (r.tracking) {
            nlohmann::json corners = nlohmann::json::array();
            for (const cv::Point2f& p : r.corners_px) {
                corners.push_back({rounded(p.x, kPx), rounded(p.y, kPx)});
            }
            f["corners_px"] = corners;
        }
        if (r.pose_ok) {
            f["cam_t_m"] = vec3(r.T_cam_from_world.t, kMetre);
            f["cam_r_rad"] = vec3(rotation_vector(r.T_cam_from_world.R), kRad);
            f["proj_t_m"] = vec3(r.T_proj_from_world.t, kMetre);
            f["proj_r_rad"] = vec3(rotation_vector(r.T_proj_from_world.R), kRad);
        }
        frames.push_back(std::move(f));
    }
    const SarCounters& k = counters_;
    const nlohmann::json counters = {{"frames_tracked", k.frames_tracked}, {"frames_lost", k.frames_lost},
        {"losses", k.losses}, {"detections_run", k.detections_run}, {"detections_skipped", k.detections_skipped},
        {"detections_applied", k.detections_applied}, {"detections_empty", k.detections_empty},
        {"detections_rejected", k.detections_rejected}, {"features_added", k.features_added},
        {"duplicates", k.duplicates}, {"display_frames", k.display_frames}, {"display_errors", k.display_errors},
        {"display_dropped", k.display_dropped},
        {"projector_enables", k.projector_enables}, {"projector_disables", k.projector_disables},
        {"gpio_errors", k.gpio_errors}};
    char digest_text[17];
    std::snprintf(digest_text, sizeof digest_text, "%016llx", static_cast<unsigned long long>(digest()));
    nlohmann::json out = {{"frames_seen", frames_seen_}, {"frames_kept", frames_.size()}, {"counters", counters},
        {"threshold_method", threshold_method_}, {"t_nor", rounded(tracker_.last().t_nor, 1e-6)},
        {"detect_delay_frames", context_.deterministic ? context_.detect_delay_frames : 0},
        {"object_features", model_.p_w.size()},
        {"projector", {{"width", geometry_.projector_width}, {"height", geometry_.projector_height},
                          {"line", projector_line_ >= 0}, {"on", projector_on_}}},
        {"display", {{"backend", display_backend_}, {"name", display_ ? display_->display().info().name : ""}}},
        {"last_error", last_error_}, {"digest", digest_text}, {"frames", frames}};
    return out;
}

std::string SarProcessor::status_text() const
{
    const sar::TrackResult& r = tracker_.last();
    char text[128];
    if (r.tracking) {
        std::snprintf(text, sizeof text, "tracking, %d features, t_nor %.4f, projector %s", r.features, r.t_nor,
            projector_on_ ? "on" : "off");
    } else {
        std::snprintf(text, sizeof text, "searching, %llu detections, projector %s",
            static_cast<unsigned long long>(counters_.detections_run), projector_on_ ? "on" : "off");
    }
    return text;
}

} // namespace ocellus
