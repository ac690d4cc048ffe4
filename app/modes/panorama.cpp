#include "modes/panorama.h"

#include "core/image.h"
#include "modes/mode_util.h"
#include "modes/sar.h"
#include "sar/threshold.h"

#include <system_error>

#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>

#include <algorithm>
#include <cerrno>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <optional>

namespace ocellus {

namespace {

constexpr std::size_t kLiveResultCapacity = 10000;
constexpr std::size_t kMaxBlendRecords = 1000;
constexpr double kMaxOutlineImages = 64.0;
constexpr int64_t kButtonDebounceNs = 20'000'000;
constexpr const char* kButtonLineName = "panorama_capture";

double rounded(double v, double step)
{
    return std::round(v / step) * step;
}

// Writes `image` to `path` through a file beside it, renamed over it: a reader never sees half a PNG.
bool write_png_atomically(const std::string& path, const cv::Mat& image, std::string* why)
{
    const std::string part = path + ".part.png";
    try {
        if (!cv::imwrite(part, image)) {
            *why = "panorama.output = \"" + path + "\": cannot write " + part;
            return false;
        }
    } catch (const cv::Exception& e) {
        *why = "panorama.output = \"" + path + "\": " + e.what();
        return false;
    }
    std::error_code ec;
    std::filesystem::rename(part, path, ec);
    if (ec) {
        *why = "panorama.output = \"" + path + "\": " + ec.message();
        std::filesystem::remove(part, ec);
        return false;
    }
    return true;
}

} // namespace

PanoramaProcessor::~PanoramaProcessor()
{
    stop();
}

bool PanoramaProcessor::configure(
    const Config& config, const CameraInfo& camera, const ProcessorContext& context, std::string* why)
{
    const PanoramaConfig& p = config.panorama;
    context_ = context;
    camera_ = camera;
    sar::ThresholdMethod method = sar::ThresholdMethod::Otsu;
    if (!sar::parse_threshold_method(config.sar.threshold_method, &method)) {
        *why = "sar.threshold_method = \"" + config.sar.threshold_method + "\" is not a threshold method";
        return false;
    }
    detector_params_ = sar_detector_params(config.sar);
    if (!detector_params_.valid(why)) {
        *why = "sar.features, sar.verified_points: " + *why;
        return false;
    }
    tracker_params_ = sar_tracker_params(config.sar, camera, method);
    tracker_params_.estimate_pose = false;
    // The mosaic is larger than the view: its outline may reach as far as the canvas limit allows.
    const double reach =
        std::clamp(static_cast<double>(p.max_canvas_side) / std::max(1, std::min(camera.width, camera.height)), 1.0,
            kMaxOutlineImages);
    tracker_params_.outline = {reach, reach * reach};
    if (!tracker_params_.valid(why)) {
        *why = "panorama: " + *why + " (sar.max_features, sar.min_tracked, sar.lk_window_px, sar.lk_levels)";
        return false;
    }
    panorama_params_ = {};
    if (!sar::parse_seam_method(p.seam, &panorama_params_.seam)) {
        *why = "panorama.seam = \"" + p.seam + "\" is not a seam method (dp, voronoi, graphcut)";
        return false;
    }
    panorama_params_.max_canvas_side = p.max_canvas_side;
    panorama_params_.bands = p.bands;
    panorama_params_.gain_compensation = p.gain_compensation;
    panorama_params_.max_overlap_residual = p.max_overlap_residual;
    if (!panorama_params_.valid(why)) {
        *why = "panorama: " + *why;
        return false;
    }
    if (std::max(camera.width, camera.height) > p.max_canvas_side) {
        *why = "panorama.max_canvas_side = " + std::to_string(p.max_canvas_side) + " is smaller than the camera's " +
            std::to_string(camera.width) + "x" + std::to_string(camera.height) + " frames";
        return false;
    }
    if (!preview_.configure(cv::Size(p.preview_width, p.preview_height), why)) {
        *why = "panorama.preview_width, panorama.preview_height: " + *why;
        return false;
    }
    output_path_ = p.output;
    if (!output_path_.empty()) {
        const std::filesystem::path folder = std::filesystem::path(output_path_).parent_path();
        if (!folder.empty() && !std::filesystem::is_directory(folder)) {
            *why = "panorama.output = \"" + output_path_ + "\": folder " + folder.string() + " does not exist";
            return false;
        }
    }
    capture_every_ = p.capture_every;
    blend_delay_frames_ = p.blend_delay_frames;

    // The preview's output.
    display_.reset();
    std::unique_ptr<Display> display;
    if (!open_output_display(config, p.preview_width, p.preview_height,
            "panorama.preview_width x panorama.preview_height", &display, &display_backend_, why)) {
        return false;
    }
    if (display) {
        display_ = std::make_unique<DisplayWorker>(
            std::move(display), p.preview_width, p.preview_height, context.deterministic);
    }

    // The capture button.
    gpio_.reset();
    button_line_ = -1;
    if (!config.gpio.panorama_line.empty()) {
        GpioOptions go;
        go.chip = config.gpio.chip;
        LineConfig line;
        line.name = kButtonLineName;
        line.line = config.gpio.panorama_line;
        line.direction = LineDirection::Input;
        line.active_low = config.gpio.panorama_active_low;
        line.edges = LineEdges::Rising; // a press
        line.debounce = DebounceMode::Leading; // the press counts at once, its bounces do not
        line.debounce_ns = kButtonDebounceNs;
        go.lines.push_back(line);
        if (open_gpio_lines(config.gpio.backend, go, gpio_, why) < 0) {
            *why = "gpio.panorama_line \"" + config.gpio.panorama_line + "\": " + *why;
            return false;
        }
        button_line_ = gpio_->find(kButtonLineName);
    }

    const StageMode mode = context.deterministic ? StageMode::Deterministic : StageMode::Live;
    blend_stage_ = std::make_unique<SlowStage<BlendJob, BlendDone>>(
        mode, blend_delay_frames_, [this](const BlendJob& job) { return run_blend(job); });
    detect_stage_ = std::make_unique<SlowStage<DetectJob, DetectDone>>(
        mode, config.sar.detect_delay_frames, [](const DetectJob& job) {
            DetectDone out;
            out.generation = job.model->generation;
            job.model->detector.detect(job.grey, job.tracker_frame,
                std::span<const cv::Point2f>(job.quad.data(), static_cast<std::size_t>(job.quad_points)), &out.result);
            return out;
        });
    bgr_.create(camera.height, camera.width, CV_8UC3);
    snapshot_.create(camera.height, camera.width, CV_8UC1);
    preview_image_.create(p.preview_height, p.preview_width, CV_8UC3);
    preview_image_.setTo(cv::Scalar::all(0));
    capacity_ = context.expected_frames > 0 ? static_cast<std::size_t>(context.expected_frames) : kLiveResultCapacity;
    frames_.clear();
    frames_.reserve(capacity_);
    blends_.clear();
    counters_ = {};
    current_.reset();
    next_generation_ = 1;
    blend_in_flight_ = false;
    tracker_ready_ = false;
    frames_seen_ = 0;
    captures_taken_ = capture_requests_.load();
    resets_taken_ = reset_requests_.load();
    return true;
}

void PanoramaProcessor::start()
{
    blend_stage_->start();
    detect_stage_->start();
    if (display_) {
        display_->start();
    }
}

void PanoramaProcessor::stop()
{
    if (detect_stage_) {
        detect_stage_->stop();
    }
    if (blend_stage_) {
        blend_stage_->stop();
    }
    if (display_) {
        display_->stop();
        latch_display_counters();
    }
}

PanoramaProcessor::BlendDone PanoramaProcessor::run_blend(const BlendJob& job) const
{
    const auto t0 = std::chrono::steady_clock::now();
    BlendDone d;
    d.frame = job.frame;
    d.start = job.start;
    d.epoch = job.epoch;
    auto next = std::make_shared<MosaicModel>();
    next->generation = job.generation;
    if (job.start) {
        next->mosaic = sar::start_mosaic(job.frame_bgr);
    } else if (sar::blend_frame(
                   job.base->mosaic, job.frame_bgr, job.H_mosaic_from_frame, panorama_params_, &d.outcome, &d.error)) {
        next->mosaic = std::move(d.outcome.mosaic);
        d.outcome.mosaic = {};
    } else {
        d.job_ms = ms_since(t0);
        return d;
    }
    const double frame_area = static_cast<double>(camera_.width) * camera_.height;
    if (!sar::build_mosaic_model(next->mosaic, detector_params_, frame_area, &next->model, &d.error) ||
        !next->detector.configure(detector_params_, &next->model, &d.error)) {
        d.error = "the mosaic cannot be tracked: " + d.error;
        d.job_ms = ms_since(t0);
        return d;
    }
    if (!output_path_.empty()) {
        (void)write_png_atomically(output_path_, next->mosaic.image, &d.output_error);
    }
    d.ok = true;
    d.next = std::move(next);
    d.job_ms = ms_since(t0);
    return d;
}

void PanoramaProcessor::apply_blend(int64_t frame_index, BlendDone& done, PanoramaFrameResult* rec)
{
    PanoramaBlendRecord b;
    b.captured_frame = done.frame;
    b.applied_frame = frame_index;
    b.ok = done.ok;
    b.error = done.error;
    b.overlap_fraction = done.outcome.overlap_fraction;
    b.shift_px = done.outcome.shift_px;
    b.overlap_residual = done.outcome.overlap_residual;
    b.gain = done.outcome.gain;
    b.blend_ms = done.job_ms;
    blend_ms_.record(done.job_ms);
    if (!done.output_error.empty()) {
        ++counters_.output_errors;
        last_error_ = done.output_error;
    }
    std::string why;
    if (done.ok) {
        if (done.start || !tracker_ready_) {
            done.ok = tracker_.configure(tracker_params_, &done.next->model, &why);
        } else {
            done.ok = tracker_.rebase(&done.next->model, cv::Point2f(done.outcome.shift_px), &why);
        }
        if (!done.ok) {
            b.ok = false;
            b.error = "the tracker refused the mosaic: " + why;
        }
    }
    if (done.ok) {
        current_ = std::move(done.next); // the old mosaic is freed here, or by a detection still holding it
        tracker_ready_ = true;
        preview_.set_mosaic(current_->mosaic, cv::Size(camera_.width, camera_.height));
        b.mosaic_width = current_->mosaic.image.cols;
        b.mosaic_height = current_->mosaic.image.rows;
        b.mosaic_frames = current_->mosaic.frames;
        ++counters_.blends_applied;
        rec->blend_applied = true;
    } else {
        ++counters_.blends_failed;
        last_error_ = "capture at frame " + std::to_string(done.frame) + " not blended: " + b.error;
        if (!current_) {
            tracker_ready_ = false; // the first frame could not start a mosaic: the next one tries
        }
    }
    if (blends_.size() < kMaxBlendRecords) {
        blends_.push_back(std::move(b));
    }
}

bool PanoramaProcessor::poll_button()
{
    if (!gpio_ || button_line_ < 0) {
        return false;
    }
    bool pressed = false;
    GpioEvent ev;
    int rc = 0;
    while ((rc = gpio_->wait(ev, 0)) == 0) {
        if (ev.line == button_line_ && ev.active) {
            pressed = true;
            ++counters_.button_presses;
        }
    }
    if (rc != -EAGAIN) {
        ++counters_.gpio_errors;
        last_error_ = "gpio.panorama_line: " + gpio_->last_error();
    }
    return pressed;
}

void PanoramaProcessor::process(int64_t frame_index, const Capture& capture)
{
    ++frames_seen_;
    const Frame& frame = capture.frames[0];
    PanoramaFrameResult rec;
    rec.t_ns = capture.t_ns;
    rec.frame = frame_index;
    to_bgr(frame.view(), bgr_);

    // A reset: the next frame starts a new mosaic; blends and detections still running are void.
    const uint32_t resets = reset_requests_.load(std::memory_order_relaxed);
    if (resets != resets_taken_) {
        resets_taken_ = resets;
        ++counters_.resets;
        ++epoch_;
        current_.reset();
        tracker_ready_ = false;
    }

    // A finished blend (or the start of the mosaic).
    if (std::optional<BlendDone> done = blend_stage_->collect(frame_index)) {
        blend_in_flight_ = false;
        if (done->epoch == epoch_) {
            apply_blend(frame_index, *done, &rec);
        }
    }
    if (!current_ && !blend_in_flight_) {
        BlendJob job;
        job.frame = frame_index;
        job.start = true;
        job.epoch = epoch_;
        job.frame_bgr = bgr_.clone();
        job.generation = next_generation_++;
        blend_in_flight_ = blend_stage_->submit(frame_index, std::move(job));
    }

    // The tracking step, with a detection result if one against this mosaic finished.
    const sar::TrackResult* r = nullptr;
    if (tracker_ready_) {
        std::optional<DetectDone> det = detect_stage_->collect(frame_index);
        const sar::DetectionResult* arrived = nullptr;
        if (det) {
            if (det->generation == current_->generation) {
                arrived = &det->result;
            } else {
                ++counters_.detections_void;
            }
        }
        r = &tracker_.track(frame.view(), arrived);
        track_ms_.record(r->times.lk_ms + r->times.transfer_ms + r->times.filter_ms + r->times.threshold_ms);
    } else if (std::optional<DetectDone> det = detect_stage_->collect(frame_index)) {
        ++counters_.detections_void;
    }
    const bool tracking = r != nullptr && r->tracking;
    counters_.frames_tracked += tracking ? 1 : 0;
    counters_.frames_lost += tracking ? 0 : 1;
    cv::Matx33d H = cv::Matx33d::eye();
    if (tracking) {
        H = sar::mosaic_from_cam(r->H_cam_from_obj, current_->mosaic.image.size());
        // Reported as it falls, convex or not (the tracker accepted the pose).
        (void)sar::frame_outline(H, cv::Size(camera_.width, camera_.height), &rec.outline_px);
    }

    // A capture: the schedule, a command, the button.
    bool want = capture_every_ > 0 && frame_index > 0 && frame_index % capture_every_ == 0;
    const uint32_t requests = capture_requests_.load(std::memory_order_relaxed);
    if (requests != captures_taken_) {
        captures_taken_ = requests;
        want = true;
    }
    want = poll_button() || want;
    if (want) {
        ++counters_.captures_requested;
        rec.capture = true;
        if (!tracking) {
            ++counters_.captures_refused;
            last_error_ = "capture at frame " + std::to_string(frame_index) + " refused: the mosaic is not tracked";
        } else if (blend_in_flight_) {
            ++counters_.captures_refused;
            last_error_ = "capture at frame " + std::to_string(frame_index) + " refused: a blend is still running";
        } else {
            BlendJob job;
            job.frame = frame_index;
            job.frame_bgr = bgr_.clone();
            job.H_mosaic_from_frame = H;
            job.base = current_;
            job.epoch = epoch_;
            job.generation = next_generation_++;
            if (blend_stage_->submit(frame_index, std::move(job))) {
                blend_in_flight_ = true;
                rec.blend_started = true;
            } else {
                ++counters_.captures_refused;
                last_error_ = "capture at frame " + std::to_string(frame_index) + " refused: the blend worker is busy";
            }
        }
    }

    // The preview, every frame.
    const auto t0 = std::chrono::steady_clock::now();
    preview_.render(bgr_, tracking ? &H : nullptr, preview_image_);
    preview_ms_.record(ms_since(t0));
    show_preview();

    // The detection step on the worker.
    if (tracker_ready_ && tracker_.detection_due()) {
        tracker_.grey().copyTo(snapshot_);
        DetectJob job;
        job.tracker_frame = tracker_.last().frame_index;
        job.grey = snapshot_;
        const std::span<const cv::Point2f> quad = tracker_.detection_quad();
        job.quad_points = static_cast<int>(std::min(quad.size(), job.quad.size()));
        std::copy_n(quad.begin(), job.quad_points, job.quad.begin());
        job.model = current_;
        tracker_.detection_started();
        if (detect_stage_->submit(frame_index, std::move(job))) {
            ++counters_.detections_run;
        } else {
            tracker_.detection_cancelled();
            ++counters_.detections_skipped;
        }
    }

    rec.tracking = tracking;
    rec.features = r != nullptr ? r->features : 0;
    rec.mosaic_frames = current_ ? current_->mosaic.frames : 0;
    last_ = rec;
    if (frames_.size() < capacity_) {
        frames_.push_back(rec);
    }
}

void PanoramaProcessor::show_preview()
{
    if (!display_) {
        return;
    }
    cv::cvtColor(preview_image_, display_->acquire(), cv::COLOR_BGR2BGRA);
    if (display_->submit() != 0) {
        last_error_ = display_->last_error();
    }
    latch_display_counters();
}

void PanoramaProcessor::latch_display_counters()
{
    const DisplayWorkerCounters c = display_->counters();
    counters_.display_frames = c.shown;
    counters_.display_errors = c.errors;
    counters_.display_dropped = c.dropped;
}

StageTimings PanoramaProcessor::stage_timings() const
{
    StageTimings t = {{"track", &track_ms_}, {"preview", &preview_ms_}, {"blend", &blend_ms_}};
    if (display_) {
        t.emplace_back("display", &display_->show_ms());
    }
    if (detect_stage_) {
        t.emplace_back("detect", &detect_stage_->timing());
    }
    return t;
}

uint64_t PanoramaProcessor::digest() const
{
    uint64_t h = kFnvOffset;
    for (const PanoramaFrameResult& r : frames_) {
        const uint8_t flags[] = {r.tracking, r.capture, r.blend_started, r.blend_applied};
        fnv1a(&h, &r.t_ns, sizeof r.t_ns);
        fnv1a(&h, flags, sizeof flags);
        fnv1a(&h, &r.features, sizeof r.features);
        fnv1a(&h, &r.mosaic_frames, sizeof r.mosaic_frames);
        fnv1a(&h, r.outline_px.data(), sizeof r.outline_px);
    }
    return h;
}

nlohmann::json PanoramaProcessor::results() const
{
    nlohmann::json frames = nlohmann::json::array();
    for (const PanoramaFrameResult& r : frames_) {
        nlohmann::json f = {{"t_ns", r.t_ns}, {"frame", r.frame}, {"tracking", r.tracking}, {"features", r.features},
            {"capture", r.capture}, {"blend_started", r.blend_started}, {"blend_applied", r.blend_applied},
            {"mosaic_frames", r.mosaic_frames}};
        if (r.tracking) {
            nlohmann::json outline = nlohmann::json::array();
            for (const cv::Point2f& p : r.outline_px) {
                outline.push_back({rounded(p.x, 0.01), rounded(p.y, 0.01)});
            }
            f["outline_px"] = outline;
        }
        frames.push_back(std::move(f));
    }
    nlohmann::json blends = nlohmann::json::array();
    for (const PanoramaBlendRecord& b : blends_) {
        blends.push_back({{"captured_frame", b.captured_frame}, {"applied_frame", b.applied_frame}, {"ok", b.ok},
            {"error", b.error}, {"mosaic", {b.mosaic_width, b.mosaic_height}}, {"mosaic_frames", b.mosaic_frames},
            {"shift_px", {b.shift_px.x, b.shift_px.y}}, {"overlap_fraction", rounded(b.overlap_fraction, 1e-3)},
            {"overlap_residual", rounded(b.overlap_residual, 1e-2)}, {"gain", rounded(b.gain, 1e-3)}});
    }
    const PanoramaCounters& k = counters_;
    const nlohmann::json counters = {{"frames_tracked", k.frames_tracked}, {"frames_lost", k.frames_lost},
        {"captures_requested", k.captures_requested}, {"captures_refused", k.captures_refused},
        {"blends_applied", k.blends_applied}, {"blends_failed", k.blends_failed}, {"output_errors", k.output_errors},
        {"resets", k.resets}, {"detections_run", k.detections_run}, {"detections_skipped", k.detections_skipped},
        {"detections_void", k.detections_void}, {"display_frames", k.display_frames},
        {"display_errors", k.display_errors}, {"display_dropped", k.display_dropped},
        {"button_presses", k.button_presses}, {"gpio_errors", k.gpio_errors}};
    char digest_text[17];
    std::snprintf(digest_text, sizeof digest_text, "%016llx", static_cast<unsigned long long>(digest()));
    const sar::Mosaic* m = mosaic();
    return {{"frames_seen", frames_seen_}, {"frames_kept", frames_.size()}, {"counters", counters},
        {"mosaic",
            {{"width", m ? m->image.cols : 0}, {"height", m ? m->image.rows : 0}, {"frames", m ? m->frames : 0},
                {"output", output_path_}}},
        {"seam", sar::seam_method_name(panorama_params_.seam)}, {"bands", panorama_params_.bands},
        {"blend_delay_frames", context_.deterministic ? blend_delay_frames_ : 0},
        {"display", {{"backend", display_backend_}, {"name", display_ ? display_->display().info().name : ""}}},
        {"button", button_line_ >= 0}, {"last_error", last_error_}, {"digest", digest_text}, {"blends", blends},
        {"frames", frames}};
}

std::string PanoramaProcessor::status_text() const
{
    char text[128];
    const sar::Mosaic* m = mosaic();
    std::snprintf(text, sizeof text, "%s, mosaic %dx%d of %d frames, %llu captures refused",
        last_.tracking ? "tracking" : "searching", m ? m->image.cols : 0, m ? m->image.rows : 0, m ? m->frames : 0,
        static_cast<unsigned long long>(counters_.captures_refused));
    return text;
}

} // namespace ocellus
