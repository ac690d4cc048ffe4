#include "modes/head.h"

#include "can/socketcan_bus.h"
#include "gpio/sim_gpio.h"
#include "head/head_model.h"
#include "modes/mode_util.h"

#include <opencv2/core.hpp>

#include <algorithm>
#include <cerrno>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <numbers>
#include <tuple>
#include <vector>

namespace ocellus {

namespace {
using head::Axis;

constexpr std::size_t kLiveResultCapacity = 10000; // as the other modes: the first minutes live
constexpr int64_t kStepNs = 1'000'000; // the drives' simulation step
constexpr int64_t kHomingLimitNs = 20'000'000'000; // give up homing after this long
constexpr double kSimStartFraction = 0.05; // simulated joints power up this fraction of their range from home
constexpr double kDegToRad = std::numbers::pi / 180.0;
constexpr double kMm = 1e-3; // joint units (m) per millimetre
constexpr int kLensLutSteps = 33; // zoom/focus look-up table: 33 x 33 grid
constexpr int64_t kSwitchDebounceNs = 2'000'000; // home and limit switches: stable for 2 ms
constexpr int64_t kDwellNs = 50'000'000; // a move has settled after this long within the window
constexpr double kSettleCounts = 2.0; // the settle window, in encoder counts
constexpr double kMoveMarginS = 10.0; // a move may take twice its profile time plus this

const char* kind_name(head::GazeCommand::Kind k)
{
    switch (k) {
    case head::GazeCommand::Kind::None: return "none";
    case head::GazeCommand::Kind::Hold: return "hold";
    case head::GazeCommand::Kind::Pursuit: return "pursuit";
    case head::GazeCommand::Kind::Saccade: return "saccade";
    }
    return "?";
}
} // namespace

bool head_drives_options(const Config& config, HeadDrivesOptions* o, std::string* why)
{
    if (config.can.backend != "sim" && config.can.backend != "socketcan") {
        *why = "head: can.backend = \"" + config.can.backend + "\": the head runs on \"sim\" or \"socketcan\"";
        return false;
    }
    *o = HeadDrivesOptions {};
    o->motion.model = head::isr_head_model();
    if (!head::parse_joints(config.head.joints, &o->motion.model, why)) {
        *why = "head.joints: " + *why;
        return false;
    }
    o->motion.pid.kp = 40.0;
    o->motion.pid.ki = 2.0;
    o->motion.pid.integral_limit = 0.02;
    o->simulated = config.can.backend == "sim";
    o->sync_period_ns = static_cast<int64_t>(config.canopen.sync_period_ms) * kStepNs;
    o->heartbeat_timeout_ns = static_cast<int64_t>(config.canopen.heartbeat_timeout_ms) * kStepNs;
    if (o->heartbeat_timeout_ns <= o->sync_period_ns) {
        *why = "head mode: canopen.heartbeat_timeout_ms (" + std::to_string(config.canopen.heartbeat_timeout_ms) +
            ") must exceed canopen.sync_period_ms (" + std::to_string(config.canopen.sync_period_ms) + ")";
        return false;
    }
    for (const auto& [axis, mm, key] : {std::tuple {Axis::LeftOca, config.head.left_oca_mm, "head.left_oca_mm"},
             std::tuple {Axis::RightOca, config.head.right_oca_mm, "head.right_oca_mm"}}) {
        const head::JointSpec& j = o->motion.model.joint(axis);
        if (j.present && (mm * kMm < j.min || mm * kMm > j.max)) {
            *why = std::string(key) + " = " + std::to_string(mm) + " is outside the " + head::to_string(axis) +
                " joint's range [" + std::to_string(j.min / kMm) + ", " + std::to_string(j.max / kMm) +
                "] mm (head.joints)";
            return false;
        }
    }
    o->motion.model.geometry.left_oca_centred_m = config.head.left_oca_mm * kMm;
    o->motion.model.geometry.right_oca_centred_m = config.head.right_oca_mm * kMm;
    o->home_at_start = config.head.home_at_start;
    o->switches_from_owner = config.head.switch_inputs == "gpio";
    for (std::size_t i = 0; i < head::kAxisCount; ++i) {
        const head::JointSpec& j = o->motion.model.joints[i];
        if (j.present) {
            o->sim_start[i] = std::clamp(j.home_position + kSimStartFraction * (j.max - j.min), j.min, j.max);
        }
    }
    return true;
}

bool open_head_switches(const Config& config, const head::HeadModel& model, HeadSwitches* out, std::string* why)
{
    if (config.head.switch_inputs != "gpio") {
        if (!config.head.limit_lines.empty()) {
            *why = "head.limit_lines: limit switches are read from GPIO only (head.switch_inputs = \"gpio\")";
            return false;
        }
        return out->configure(HeadSwitchMap {}, HeadSwitchesOptions {}, why);
    }
    HeadSwitchMap map;
    if (!parse_switch_lines(model, config.head.limit_lines, &map, why)) {
        return false;
    }
    HeadSwitchesOptions so;
    so.backend = config.gpio.backend;
    so.chip = config.gpio.chip;
    so.active_low = config.head.switches_active_low;
    // The simulated lines' clock is virtual and does not run between drive steps: no debounce there.
    so.debounce_ns = config.gpio.backend == "sim" ? 0 : kSwitchDebounceNs;
    if (!out->configure(map, so, why)) {
        return false;
    }
    if (!out->configured()) {
        *why = "head.switch_inputs = \"gpio\" but no joint has a home_line (head.joints) and head.limit_lines is empty";
        return false;
    }
    return true;
}

bool HeadHardware::configure(const Config& config, const HeadDrivesOptions& options, std::string* why)
{
    runner_.stop();
    // A second configure: the old bus and e-stop stay alive until the runner has rebuilt the drives
    // that refer to them.
    const std::unique_ptr<can::CanBus> old_bus = std::move(bus_);
    const std::unique_ptr<GpioLines> old_estop_lines = std::move(estop_lines_);
    const std::unique_ptr<GpioEstop> old_estop = std::move(estop_);
    if (!open_head_switches(config, options.motion.model, &switches_, why) ||
        !open_gpio_estop(config, &estop_lines_, &estop_, why)) {
        return false;
    }
    model_ = options.motion.model;
    HeadRunnerOptions ro;
    ro.drives = options;
    ro.drives.estop = estop_.get();
    if (!options.simulated) {
        can::SocketCanOptions so;
        so.interface = config.can.interface;
        auto bus = std::make_unique<can::SocketCanBus>(so);
        if (bus->open() < 0) {
            *why = "can.interface \"" + config.can.interface + "\": " + bus->last_error();
            return false;
        }
        bus_ = std::move(bus);
        ro.drives.bus = bus_.get();
        ro.realtime = true;
    }
    ro.poll_inputs = [this](HeadDrives& d) { (void)switches_.poll(d); }; // a failed read keeps the last levels
    if (!runner_.configure(ro, why)) {
        return false;
    }
    runner_.start();
    return true;
}

void HeadHardware::press_estop(int64_t t_ns)
{
    if (!estop_) {
        runner_.with([&](HeadDrives& d, int64_t) { d.press_estop(t_ns); });
    } else if (auto* sim = dynamic_cast<SimGpioLines*>(estop_lines_.get())) {
        const int line = sim->find("estop");
        (void)sim->inject("estop", !sim->line(line).active_low);
    }
}

bool HeadHardware::home(int64_t limit_ns, std::string* why)
{
    const int64_t give_up_ns = runner_.now_ns() + limit_ns;
    for (;;) {
        std::string failed;
        const bool homed = runner_.with([&](const HeadDrives& d, int64_t) {
            if (const std::string error = d.config_error(); !error.empty()) {
                failed = "a drive could not be configured: " + error;
                return false;
            }
            for (std::size_t i = 0; i < head::kAxisCount; ++i) {
                const auto a = static_cast<Axis>(i);
                if (d.motion().present(a) && d.motion().axis(a).homing().failed()) {
                    failed = std::string("homing failed on ") + head::to_string(a) + " (" + d.status_text() + ")";
                }
            }
            return d.homed();
        });
        if (!failed.empty()) {
            *why = failed;
            return false;
        }
        if (homed) {
            break;
        }
        const int64_t now = runner_.now_ns();
        if (now >= give_up_ns) {
            *why = "homing did not finish within " + std::to_string(limit_ns / 1'000'000'000) + " s (" +
                runner_.status_text() + ")";
            return false;
        }
        runner_.advance_to(now + kStepNs);
    }
    // Each present lens parks itself at its centred position once homed (AxisParams::park).
    std::vector<head::JointTarget> lenses;
    for (const Axis axis : {Axis::LeftOca, Axis::RightOca}) {
        if (model_.joint(axis).present) {
            lenses.push_back({axis, model_.geometry.oca_centred_m(axis)});
        }
    }
    head::JointVector q {};
    if (!lenses.empty() && !settle(lenses, &q, why)) {
        *why = "centring the lenses after homing: " + *why;
        return false;
    }
    return true;
}

bool HeadHardware::move_and_settle(
    std::span<const head::JointTarget> targets, head::JointVector* q_out, std::string* why)
{
    const bool moving = runner_.with(
        [&](HeadDrives& d, int64_t now) { return d.motion().move(targets, now) == head::CommandResult::Ok; });
    if (!moving) {
        *why = "the head refused the move (" + runner_.status_text() + ")";
        return false;
    }
    return settle(targets, q_out, why);
}

bool HeadHardware::settle(std::span<const head::JointTarget> targets, head::JointVector* q_out, std::string* why)
{
    double profile_s = 0;
    const head::JointVector q0 = runner_.with([](const HeadDrives& d, int64_t) { return d.positions(); });
    for (const head::JointTarget& t : targets) {
        const head::JointSpec& j = model_.joint(t.axis);
        const double distance = std::abs(t.position - q0[head::index(t.axis)]);
        profile_s = std::max(profile_s, distance / j.max_velocity + j.max_velocity / j.max_acceleration);
    }
    const int64_t limit_ns = static_cast<int64_t>((2.0 * profile_s + kMoveMarginS) * 1e9);
    const int64_t give_up_ns = runner_.now_ns() + limit_ns;
    int64_t settled_since_ns = -1;
    int64_t now_ns = runner_.now_ns();
    while (now_ns < give_up_ns) {
        runner_.advance_to(now_ns + kStepNs);
        bool stopped = false;
        const bool settled = runner_.with([&](const HeadDrives& d, int64_t now) {
            now_ns = now;
            *q_out = d.positions();
            stopped = d.tripped() || d.motion().any_fault();
            bool all = true;
            for (const head::JointTarget& t : targets) {
                all = all && d.motion().axis(t.axis).settled(kSettleCounts / model_.joint(t.axis).counts_per_unit);
            }
            return all;
        });
        if (stopped) {
            *why = "the head stopped: " + runner_.status_text();
            return false;
        }
        if (!settled) {
            settled_since_ns = -1;
        } else if (settled_since_ns < 0) {
            settled_since_ns = now_ns;
        } else if (now_ns - settled_since_ns >= kDwellNs) {
            return true;
        }
    }
    *why = "the head did not settle within " + std::to_string(limit_ns / 1'000'000) + " ms (" + runner_.status_text() +
        ")";
    return false;
}

bool HeadProcessor::configure(
    const Config& config, const CameraInfo& camera, const ProcessorContext& context, std::string* why)
{
    config_ = config;
    context_ = context;
    camera_on_head_ = config.camera.backend != "replay";

    // Camera intrinsics for gaze: the calibration when known, else head.focal_px and the image centre.
    const CameraCalibration& c0 = camera.calibration[0];
    gaze_params_ = head::GazeParams {};
    gaze_params_.fx_px = c0.known ? c0.fx : config.head.focal_px;
    gaze_params_.fy_px = c0.known ? c0.fy : config.head.focal_px;
    gaze_params_.cx_px = c0.known ? c0.cx : 0.5 * (camera.width - 1);
    gaze_params_.cy_px = c0.known ? c0.cy : 0.5 * (camera.height - 1);
    gaze_params_.pursuit_gain = config.head.pursuit_gain;
    gaze_params_.saccade_threshold_rad = config.head.saccade_threshold_deg * kDegToRad;
    gaze_params_.command_latency_s = config.head.command_latency_ms * 1e-3;
    if (!gaze_.configure(gaze_params_, why)) {
        *why = "head gaze: " + *why;
        return false;
    }
    lens_lut_on_ = false;
    if (!config.head.lens_model.empty()) {
        calib::ZoomFocusModel lens;
        if (!calib::read_zoom_focus_yaml(config.head.lens_model, &lens, why) ||
            !lens_lut_.configure(lens, kLensLutSteps, kLensLutSteps, why)) {
            *why = "head.lens_model: " + *why;
            return false;
        }
        lens_lut_on_ = true;
    }

    sar_.reset();
    mot_.reset();
    mot_locked_id_ = 0;
    if (config.head.target == "sar") {
        // Tracking only: the projector output and its enable line belong to the sar mode.
        Config sar_config = config;
        sar_config.display.backend = "none";
        sar_config.gpio.projector_line.clear();
        sar_ = std::make_unique<SarProcessor>();
        if (!sar_->configure(sar_config, camera, context, why)) {
            *why = "head.target = \"sar\": " + *why;
            return false;
        }
    } else if (config.head.target == "mot") {
        mot_ = std::make_unique<MotProcessor>();
        if (!mot_->configure(config, camera, context, why)) {
            *why = "head.target = \"mot\": " + *why;
            return false;
        }
    }
    head::TemplateTrackerParams tp;
    tp.image_width = camera.width;
    tp.image_height = camera.height;
    if (!tracker_.configure(tp, why)) {
        *why = "head tracker: " + *why + " (" + camera.name + " is " + std::to_string(camera.width) + "x" +
            std::to_string(camera.height) + ")";
        return false;
    }
    grey_.create(camera.height, camera.width, CV_8UC1);

    HeadDrivesOptions o;
    if (!head_drives_options(config, &o, why)) {
        return false;
    }
    if (lens_lut_on_ &&
        (!o.motion.model.joint(Axis::LeftZoom).present || !o.motion.model.joint(Axis::LeftFocus).present)) {
        *why = "head.lens_model: the camera model follows left_zoom and left_focus, and head.joints removes one";
        return false;
    }
    model_ = o.motion.model;
    if (!hw_.configure(config, o, why)) {
        *why = "head drives: " + *why;
        return false;
    }
    // Homing before the first frame (the encoders are incremental).
    homing_failed_ = false;
    homing_s_ = -1.0;
    if (config.head.home_at_start) {
        const int64_t t0 = hw_.runner().now_ns();
        if (!hw_.home(kHomingLimitNs, why)) {
            homing_failed_ = true;
            *why = "head: " + *why;
            return false;
        }
        homing_s_ = static_cast<double>(hw_.runner().now_ns() - t0) * 1e-9;
    }
    refresh_camera_model();
    hw_.runner().with([this](const HeadDrives& d, int64_t) { latch_state(d); });
    capacity_ = context.expected_frames > 0 ? static_cast<std::size_t>(context.expected_frames) : kLiveResultCapacity;
    frames_.clear();
    frames_.reserve(capacity_);
    first_capture_ns_ = -1;
    return true;
}

int HeadProcessor::post_request(const head::Request& request)
{
    std::lock_guard lock(operator_mutex_);
    if (operator_pending_ >= kOperatorQueue) {
        return -EBUSY;
    }
    operator_queue_[operator_pending_++] = request;
    return 0;
}

std::string HeadProcessor::last_operator_reply() const
{
    std::lock_guard lock(operator_mutex_);
    return operator_reply_.data();
}

void HeadProcessor::refresh_camera_model()
{
    hw_.runner().with([this](const HeadDrives& d, int64_t) { refresh_camera_model(d.motion()); });
}

void HeadProcessor::refresh_camera_model(const head::HeadMotion& m)
{
    if (!lens_lut_on_) {
        return;
    }
    const calib::Intrinsics k = lens_lut_.lookup(m.axis(Axis::LeftZoom).position(), m.axis(Axis::LeftFocus).position());
    if (gaze_.set_intrinsics(k.fx_px, k.fy_px, k.cx_px, k.cy_px)) {
        gaze_params_.fx_px = k.fx_px;
        gaze_params_.fy_px = k.fy_px;
        gaze_params_.cx_px = k.cx_px;
        gaze_params_.cy_px = k.cy_px;
    } else {
        ++lens_rejects_;
    }
}

void HeadProcessor::advance_to(int64_t head_ns)
{
    hw_.runner().advance_to(head_ns);
}

void HeadProcessor::latch_state(const HeadDrives& d)
{
    std::lock_guard lock(state_mutex_);
    state_.joints = d.positions();
    state_.homed = d.homed();
    state_.tripped = d.tripped() || d.motion().any_fault();
}

HeadDriveState HeadProcessor::drive_state() const
{
    std::lock_guard lock(state_mutex_);
    return state_;
}

void HeadProcessor::start()
{
    if (sar_) {
        sar_->start();
    }
    if (mot_) {
        mot_->start();
    }
    if (!context_.deterministic) {
        if (server_.open(config_.head.bind_address, config_.head.udp_port) != 0) {
            last_error_ = server_.last_error();
        }
    }
}

void HeadProcessor::stop()
{
    server_.close();
    hw_.runner().stop(); // real drives: quick stop, then the thread ends
    if (sar_) {
        sar_->stop();
    }
    if (mot_) {
        mot_->stop();
    }
}

bool HeadProcessor::find_target(int64_t frame_index, const Capture& capture, head::TrackResult* out)
{
    *out = {};
    if (sar_) {
        sar_->process(frame_index, capture);
        const SarFrameResult& s = sar_->last();
        if (s.tracking) {
            // The object's centre: where the outline's diagonals cross (a homography keeps incidence).
            const std::array<cv::Point2f, 4>& c = s.corners_px;
            const cv::Point2f d1 = c[2] - c[0];
            const cv::Point2f d2 = c[3] - c[1];
            const float den = d1.x * d2.y - d1.y * d2.x;
            if (std::abs(den) > 1e-6f) {
                const cv::Point2f w = c[1] - c[0];
                const float a = (w.x * d2.y - w.y * d2.x) / den;
                out->found = true;
                out->u_px = c[0].x + a * d1.x;
                out->v_px = c[0].y + a * d1.y;
                out->score = s.features;
            }
        }
        return true;
    }
    if (mot_) {
        mot_->process(frame_index, capture);
        const std::span<const mot::TrackOutput> tracks = mot_->last_tracks();
        const int wanted = config_.head.target_id > 0 ? config_.head.target_id : mot_locked_id_;
        const mot::TrackOutput* chosen = nullptr;
        for (const mot::TrackOutput& t : tracks) {
            if (t.id == wanted) {
                chosen = &t;
            }
        }
        if (chosen == nullptr && config_.head.target_id == 0) {
            for (const mot::TrackOutput& t : tracks) { // the oldest
                if (chosen == nullptr || t.age_frames > chosen->age_frames) {
                    chosen = &t;
                }
            }
        }
        mot_locked_id_ = chosen != nullptr ? chosen->id : 0;
        if (chosen != nullptr) {
            out->found = true;
            out->u_px = chosen->left_px + 0.5 * chosen->width_px;
            out->v_px = chosen->top_px + 0.5 * chosen->height_px;
            out->score = chosen->id;
        }
        return true;
    }
    const ImageView& view = capture.frames[0].view();
    const ImageView* grey = &view;
    ImageView converted;
    if (view.format != PixelFormat::Grey8) {
        to_grey(view, grey_);
        converted = view_of(grey_, view.t_ns);
        grey = &converted;
    }
    if (!tracker_.initialised()) {
        if (!tracker_.init(*grey, gaze_params_.cx_px, gaze_params_.cy_px, &last_error_)) {
            return false;
        }
    }
    *out = tracker_.track(*grey);
    return true;
}

void HeadProcessor::decide(const head::TrackResult& tr, int64_t t_capture, std::chrono::steady_clock::time_point t0,
    HeadDrives& drives, int64_t head_now, HeadFrameResult* r)
{
    head::HeadMotion& m = drives.motion();
    r->found = tr.found;
    r->u_px = tr.u_px;
    r->v_px = tr.v_px;
    r->score = tr.score;
    r->pan_rad = m.axis(Axis::NeckPan).position();
    r->tilt_rad = m.axis(Axis::NeckTilt).position();
    head::GazeObservation o;
    o.t_capture_ns = t_capture;
    o.target_valid = tr.found;
    o.u_px = tr.u_px;
    o.v_px = tr.v_px;
    o.pan_rad = camera_on_head_ ? r->pan_rad : 0.0;
    o.tilt_rad = camera_on_head_ ? r->tilt_rad : 0.0;
    // Real drives: decided now on their clock. Simulated: at the capture's time in a deterministic replay,
    // live after the measured processing.
    const int64_t now = hw_.runner().realtime() ? head_now
        : context_.deterministic                ? t_capture
                                                : t_capture + static_cast<int64_t>(ms_since(t0) * 1e6);
    const head::GazeCommand c = gaze_.update(o, now, r->pan_rad, r->tilt_rad);
    r->command = c.kind;
    r->target_pan_rad = c.predicted_pan;
    r->target_tilt_rad = c.predicted_tilt;
    r->tripped = drives.tripped() || m.any_fault();
    if (!tr.found) {
        ++lost_frames_;
    }
    if (!r->tripped) {
        if (c.kind == head::GazeCommand::Kind::Saccade) {
            const head::JointTarget t[] = {
                {Axis::NeckPan,
                    std::clamp(c.pan, m.model().joint(Axis::NeckPan).min, m.model().joint(Axis::NeckPan).max)},
                {Axis::NeckTilt,
                    std::clamp(c.tilt, m.model().joint(Axis::NeckTilt).min, m.model().joint(Axis::NeckTilt).max)}};
            r->refused += m.move(t, now) == head::CommandResult::Ok ? 0 : 1;
            ++saccades_;
        } else if (c.kind == head::GazeCommand::Kind::Pursuit) {
            r->refused += m.move_velocity(Axis::NeckPan, c.pan, now) == head::CommandResult::Ok ? 0 : 1;
            r->refused += m.move_velocity(Axis::NeckTilt, c.tilt, now) == head::CommandResult::Ok ? 0 : 1;
            ++pursuit_;
        } else if (c.kind == head::GazeCommand::Kind::Hold) {
            // The gaze drives the neck only: a lost target leaves the eyes and the lens to their commands.
            m.axis(Axis::NeckPan).stop(now);
            m.axis(Axis::NeckTilt).stop(now);
        }
    }
    refused_ += static_cast<uint64_t>(r->refused);
    if (tr.found && c.kind == head::GazeCommand::Kind::Pursuit) {
        const double pan_target = o.pan_rad - std::atan((tr.u_px - gaze_params_.cx_px) / gaze_params_.fx_px);
        const double tilt_target = o.tilt_rad + std::atan((gaze_params_.cy_px - tr.v_px) / gaze_params_.fy_px);
        const double e = std::hypot(pan_target - r->pan_rad, tilt_target - r->tilt_rad);
        error_sum2_ += e * e;
        ++error_n_;
    }
    {
        // Operator commands (HTTP) on the frame thread, after the gaze decision: a move of a joint the
        // gaze controls lasts until the next gaze command.
        std::lock_guard lock(operator_mutex_);
        for (std::size_t i = 0; i < operator_pending_; ++i) {
            const std::string reply = execute_request(operator_queue_[i], drives, gaze_params_, head_now);
            std::snprintf(operator_reply_.data(), operator_reply_.size(), "%s", reply.c_str());
        }
        operator_pending_ = 0;
    }
    if (!context_.deterministic && server_.fd() >= 0) {
        (void)server_.poll(
            0, [&](const head::Request& req) { return execute_request(req, drives, gaze_params_, head_now); });
    }
    latch_state(drives);
}

void HeadProcessor::process(int64_t frame_index, const Capture& capture)
{
    ++frames_seen_;
    if (capture.cameras < 1) {
        return;
    }
    if (first_capture_ns_ < 0) {
        first_capture_ns_ = capture.t_ns;
        // On real drives a live camera's timestamps are CLOCK_MONOTONIC already, the runner's clock.
        const bool same_clock = hw_.runner().realtime() && camera_on_head_;
        capture_offset_ns_ = same_clock ? 0 : hw_.runner().now_ns() - capture.t_ns;
    }
    // Simulated drives follow the captures' clock (a replay's timestamps, or the live camera's); real
    // drives run on their own, and a replay is paced to them.
    const int64_t t_capture = capture.t_ns + capture_offset_ns_;
    advance_to(t_capture);
    const int64_t estop_frame = config_.head.sim_estop_frame;
    if (estop_frame >= 0 && frame_index == estop_frame) {
        const int64_t t = hw_.runner().now_ns();
        hw_.press_estop(t);
        advance_to(t + kStepNs); // the edge reaches the supervisor
    }

    refresh_camera_model();
    auto t0 = std::chrono::steady_clock::now();
    head::TrackResult tr;
    if (!find_target(frame_index, capture, &tr)) {
        return;
    }
    track_ms_.record(ms_since(t0));

    t0 = std::chrono::steady_clock::now();
    HeadFrameResult r;
    r.t_ns = capture.t_ns;
    r.frame = frame_index;
    hw_.runner().with([&](HeadDrives& drives, int64_t head_now) { decide(tr, t_capture, t0, drives, head_now, &r); });
    control_ms_.record(ms_since(t0));
    last_ = r;
    if (frames_.size() < capacity_) {
        frames_.push_back(r);
    }
}

StageTimings HeadProcessor::stage_timings() const
{
    return {{"track", &track_ms_}, {"gaze_drives", &control_ms_}};
}

uint64_t HeadProcessor::digest() const
{
    uint64_t h = kFnvOffset;
    for (const HeadFrameResult& r : frames_) {
        const double values[] = {r.u_px, r.v_px, r.score, r.target_pan_rad, r.target_tilt_rad, r.pan_rad, r.tilt_rad};
        const int ints[] = {r.found, static_cast<int>(r.command), r.tripped, r.refused};
        fnv1a(&h, &r.t_ns, sizeof r.t_ns);
        fnv1a(&h, values, sizeof values);
        fnv1a(&h, ints, sizeof ints);
    }
    return h;
}

nlohmann::json HeadProcessor::results() const
{
    nlohmann::json frames = nlohmann::json::array();
    for (const HeadFrameResult& r : frames_) {
        frames.push_back({{"t_ns", r.t_ns}, {"frame", r.frame}, {"found", r.found}, {"u_px", r.u_px}, {"v_px", r.v_px},
            {"score", r.score}, {"command", kind_name(r.command)},
            {"target_deg", {r.target_pan_rad / kDegToRad, r.target_tilt_rad / kDegToRad}},
            {"head_deg", {r.pan_rad / kDegToRad, r.tilt_rad / kDegToRad}}, {"tripped", r.tripped},
            {"refused", r.refused}});
    }
    char digest_text[17];
    std::snprintf(digest_text, sizeof digest_text, "%016llx", static_cast<unsigned long long>(digest()));
    const nlohmann::json totals = {{"frames_seen", frames_seen_}, {"frames_kept", frames_.size()},
        {"lost_frames", lost_frames_}, {"saccades", saccades_}, {"pursuit", pursuit_}, {"refused", refused_},
        {"homing_s", homing_s_}, {"homing_failed", homing_failed_},
        {"pursuit_rms_error_deg",
            error_n_ > 0 ? std::sqrt(error_sum2_ / static_cast<double>(error_n_)) / kDegToRad : -1.0},
        {"camera_on_head", camera_on_head_}, {"lens_model", lens_lut_on_}, {"lens_rejects", lens_rejects_}};
    HeadDrivesCounters k;
    std::string drive_status;
    hw_.runner().with([&](const HeadDrives& d, int64_t) {
        k = d.counters();
        drive_status = d.status_text();
    });
    const HeadRunnerCounters rc = hw_.runner().counters();
    const HeadServerCounters& s = server_.counters();
    return {{"camera",
                {{"fx_px", gaze_params_.fx_px}, {"fy_px", gaze_params_.fy_px}, {"cx_px", gaze_params_.cx_px},
                    {"cy_px", gaze_params_.cy_px}}},
        {"totals", totals}, {"digest", digest_text}, {"frames", frames},
        {"drives",
            {{"status", drive_status}, {"bus", hw_.on_bus() ? config_.can.interface : "sim"},
                {"realtime", hw_.runner().realtime()}, {"steps", rc.steps}, {"late_steps", rc.late_steps},
                {"max_late_ms", static_cast<double>(rc.max_late_ns) * 1e-6}, {"control_cycles", k.control_cycles},
                {"drive_commands", k.drive_commands}, {"command_errors", k.command_errors}, {"faults", k.faults}}},
        {"server",
            {{"datagrams", s.datagrams}, {"malformed", s.malformed}, {"refused", s.refused}, {"replies", s.replies}}},
        {"last_error", last_error_}};
}

std::string HeadProcessor::status_text() const
{
    char text[256];
    std::snprintf(text, sizeof text, "%s, target %s, pan %.1f tilt %.1f deg; %s", kind_name(last_.command),
        last_.found ? "found" : "lost", last_.pan_rad / kDegToRad, last_.tilt_rad / kDegToRad,
        hw_.runner().status_text().c_str());
    return text;
}

} // namespace ocellus
