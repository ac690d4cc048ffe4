#include "head/calibrate_rotation.h"

#include "actuators/head_drives.h"
#include "camera/camera.h"
#include "can/can_bus.h"
#include "core/image.h"
#include "head/kinematics.h"
#include "modes/head.h"

#include <opencv2/core.hpp>

#include <cerrno>
#include <cmath>
#include <numbers>

namespace ocellus {

namespace {
using head::Axis;

constexpr double kDegToRad = std::numbers::pi / 180.0;
constexpr double kMm = 1e-3; // joint units (m) per millimetre
constexpr int64_t kHomingLimitNs = 20'000'000'000; // give up homing after this long
constexpr double kScheduleCheckRad = 1e-9; // the eye's kinematics must reproduce the schedule to this
constexpr int kCaptureTimeoutMs = 2000;
constexpr double kSettledSearchS = 2.0; // take_settled_capture(): frames of this long at most
constexpr int64_t kUnknownPeriodNs = 100'000'000; // a frame period when neither rate nor interval is known

struct EyeTarget {
    double pan_rad = 0;
    double tilt_rad = 0;
};

// The joints, the kinematic pose and the names of the calibrated eye.
struct EyeAxes {
    Axis pan;
    Axis tilt;
    Axis oca; // the optical-centre adjustment (lens along the optical axis)
    const char* name; // "left", "right"
    const char* ros_camera_name;
    const head::CameraPose& pose(const head::HeadPoses& p) const { return pan == Axis::LeftPan ? p.left : p.right; }
    // The eye's camera orientation (R_base_from_cam) with its pan and tilt at these values, the other
    // joints at q.
    Eigen::Matrix3d orientation(
        const head::HeadModel& model, head::JointVector q, double pan_rad, double tilt_rad) const
    {
        q[head::index(pan)] = pan_rad;
        q[head::index(tilt)] = tilt_rad;
        return pose(head::forward_kinematics(model.geometry, q)).R_base_from_cam;
    }
};

EyeAxes eye_axes(RotationEye eye)
{
    if (eye == RotationEye::Right) {
        return {Axis::RightPan, Axis::RightTilt, Axis::RightOca, "right", "right_eye"};
    }
    return {Axis::LeftPan, Axis::LeftTilt, Axis::LeftOca, "left", "left_eye"};
}

// The eye's pan and tilt for each scheduled orientation (the schedule is pan about the camera's y axis,
// then tilt about the panned x axis: Q = Ry(a) Rx(b)), checked against the forward kinematics.
bool eye_targets(const head::HeadModel& model, const EyeAxes& eye, const head::JointVector& q_now,
    const std::vector<Eigen::Quaterniond>& schedule, std::vector<EyeTarget>* out, std::string* why)
{
    const Eigen::Matrix3d R_rest = eye.orientation(model, q_now, 0, 0);
    out->clear();
    for (std::size_t i = 0; i < schedule.size(); ++i) {
        const Eigen::Matrix3d Q = schedule[i].toRotationMatrix();
        const double a = std::atan2(Q(0, 2), Q(2, 2));
        const double b = std::asin(std::clamp(-Q(1, 2), -1.0, 1.0));
        // Positive eye pan turns left (about the base's z, up = the camera's -y); positive tilt looks up.
        const EyeTarget t {-a, b};
        const Eigen::Matrix3d R = R_rest.transpose() * eye.orientation(model, q_now, t.pan_rad, t.tilt_rad);
        if (Eigen::AngleAxisd(R.transpose() * Q).angle() > kScheduleCheckRad) {
            *why = "view " + std::to_string(i) + ": the " + eye.name +
                " eye's pan and tilt cannot produce the scheduled orientation (it has a roll; "
                "the schedule must not)";
            return false;
        }
        for (const auto& [axis, value] : {std::pair {eye.pan, t.pan_rad}, std::pair {eye.tilt, t.tilt_rad}}) {
            const head::JointSpec& j = model.joint(axis);
            if (value < j.min || value > j.max) {
                *why = "view " + std::to_string(i) + ": " + head::to_string(axis) + " " +
                    std::to_string(value / kDegToRad) + " deg is outside the joint's range [" +
                    std::to_string(j.min / kDegToRad) + ", " + std::to_string(j.max / kDegToRad) +
                    "] (head.calib_pan_deg / head.calib_tilt_deg)";
                return false;
            }
        }
        out->push_back(t);
    }
    return true;
}

bool take_frame(Camera& camera, bool live, std::size_t stream, cv::Mat* grey, std::string* why)
{
    Capture capture;
    if (live) {
        if (take_settled_capture(camera, can::monotonic_ns(), kCaptureTimeoutMs, &capture, why) != 0) {
            return false;
        }
    } else {
        const int rc = camera.next(capture, kCaptureTimeoutMs);
        if (rc == -ENODATA) {
            *why = "too few views: the camera (" + camera.info().name + ") ran out of frames";
            return false;
        }
        if (rc < 0) {
            *why = "camera " + camera.info().name + ": " + camera.last_error();
            return false;
        }
    }
    to_grey(capture.frames[stream].view(), *grey);
    *grey = grey->clone(); // the frame goes back to the camera
    return true;
}

// The head homed and the camera streaming, for one eye: sweeps of the rotation schedule, lens moves.
class EyeSession {
public:
    EyeSession(const Config& config, Camera& camera, const RotationCalibrationRequest& request) :
        config_(config), camera_(camera), request_(request), eye_(eye_axes(request.eye))
    {
    }
    EyeSession(const EyeSession&) = delete;
    EyeSession& operator=(const EyeSession&) = delete;
    ~EyeSession() { finish(); }

    // lens: the eye's optical-centre joint must be present too.
    bool start(const char* what, bool lens, std::string* why)
    {
        if (config_.general.mode != "head") {
            *why = config_.path + ": general.mode is \"" + config_.general.mode + "\": no head is configured (the " +
                what + " needs general.mode = \"head\")";
            return false;
        }
        HeadDrivesOptions options;
        if (!head_drives_options(config_, &options, why)) {
            *why = config_.path + ": " + *why;
            return false;
        }
        const head::HeadModel& model = options.motion.model;
        for (const Axis a : {eye_.pan, eye_.tilt, eye_.oca}) {
            if (!model.joint(a).present && (a != eye_.oca || lens)) {
                *why = config_.path + ": head.joints: the " + what + " " + (a == eye_.oca ? "moves" : "turns") +
                    " the " + eye_.name + " eye" + (a == eye_.oca ? "'s lens" : "") + ", and this head has no " +
                    head::to_string(a) + " joint";
                return false;
            }
        }
        // A stereo camera gives the right eye its second stream; a single camera is the calibrated eye's.
        stream_ = request_.eye == RotationEye::Right && camera_.info().cameras > 1 ? 1 : 0;
        const calib::ScheduleParams schedule_params = rotation_schedule_from(config_.head);
        if (!schedule_params.valid(why)) {
            *why = config_.path + ": head.calib_*: " + *why;
            return false;
        }
        schedule_ = calib::make_rotation_schedule(schedule_params);

        options.home_at_start = true; // incremental encoders: the orientations mean nothing unhomed
        if (!hw_.configure(config_, options, why)) {
            *why = "head drives: " + *why;
            return false;
        }
        configured_ = true;
        if (!hw_.home(kHomingLimitNs, why)) {
            return false;
        }
        const head::JointVector q_home = hw_.runner().with([](const HeadDrives& d, int64_t) { return d.positions(); });
        if (!eye_targets(hw_.model(), eye_, q_home, schedule_, &targets_, why)) {
            *why = config_.path + ": " + *why;
            return false;
        }
        R_rest_ = eye_.orientation(hw_.model(), q_home, 0, 0);
        live_ = config_.camera.backend != "replay";
        if (camera_.start() < 0) {
            *why = "camera " + camera_.info().name + ": " + camera_.last_error();
            return false;
        }
        streaming_ = true;
        t_start_ns_ = hw_.runner().now_ns();
        return true;
    }

    // One sweep of the schedule, calibrated and checked for parallax.
    bool sweep(calib::RotationSessionResult* out, std::string* why)
    {
        std::size_t view = 0;
        const calib::CaptureAt capture = [&](const Eigen::Quaterniond& target, calib::CapturedView* v,
                                             std::string* reason) {
            const EyeTarget& t = targets_[view++];
            const head::JointTarget move[] = {{eye_.pan, t.pan_rad}, {eye_.tilt, t.tilt_rad}};
            head::JointVector q {};
            if (!hw_.move_and_settle(move, &q, reason)) {
                return false;
            }
            const Eigen::Matrix3d R = eye_.pose(head::forward_kinematics(hw_.model().geometry, q)).R_base_from_cam;
            v->q_world_from_camera = Eigen::Quaterniond(R).normalized();
            const double err =
                Eigen::AngleAxisd((R_rest_.transpose() * R).transpose() * target.toRotationMatrix()).angle();
            max_orientation_error_deg_ = std::max(max_orientation_error_deg_, err / kDegToRad);
            if (request_.before_capture) {
                request_.before_capture(q);
            }
            return take_frame(camera_, live_, stream_, &v->grey, reason);
        };
        calib::RotationSessionParams params;
        params.calib.rotations_known = true;
        return calib::run_rotation_session(schedule_, capture, params, out, why);
    }

    // Moves the eye's lens (optical-centre joint) to position_mm.
    bool move_lens(double position_mm, std::string* why)
    {
        const head::JointTarget move[] = {{eye_.oca, position_mm * kMm}};
        head::JointVector q {};
        return hw_.move_and_settle(move, &q, why);
    }

    // Camera stopped, drives quick-stopped (real drives); the report's figures. Idempotent.
    void finish()
    {
        if (streaming_) {
            camera_.stop();
            streaming_ = false;
        }
        if (configured_) {
            hw_.runner().stop();
            settle_s_ = static_cast<double>(hw_.runner().now_ns() - t_start_ns_) * 1e-9;
            configured_ = false;
        }
    }

    bool write(const calib::RotationSessionResult& session, std::string* why) const
    {
        const calib::CameraCalibration c =
            calib::to_calibration(session.calib.K, camera_.info().width, camera_.info().height, session.calib.rms_px);
        if (!request_.yaml_path.empty() && !calib::write_calibration_yaml(request_.yaml_path, c, why)) {
            return false;
        }
        return request_.ros_camera_info_path.empty() ||
            calib::write_ros_camera_info(request_.ros_camera_info_path, c, eye_.ros_camera_name, why);
    }

    void fill(RotationCalibrationReport* r) const
    {
        r->scheduled_views = static_cast<int>(schedule_.size());
        r->settle_s = settle_s_;
        r->max_orientation_error_deg = max_orientation_error_deg_;
    }
    const head::JointSpec& lens_joint() const { return hw_.model().joint(eye_.oca); }
    double lens_start_mm() const { return hw_.model().geometry.oca_centred_m(eye_.oca) / kMm; }
    const char* lens_key() const { return eye_.oca == Axis::LeftOca ? "head.left_oca_mm" : "head.right_oca_mm"; }

private:
    const Config& config_;
    Camera& camera_;
    const RotationCalibrationRequest& request_;
    EyeAxes eye_;
    HeadHardware hw_;
    std::vector<Eigen::Quaterniond> schedule_;
    std::vector<EyeTarget> targets_;
    Eigen::Matrix3d R_rest_ = Eigen::Matrix3d::Identity();
    std::size_t stream_ = 0;
    bool live_ = false;
    bool configured_ = false;
    bool streaming_ = false;
    int64_t t_start_ns_ = 0;
    double settle_s_ = 0;
    double max_orientation_error_deg_ = 0;
};

} // namespace

int take_settled_capture(Camera& camera, int64_t settled_ns, int timeout_ms, Capture* out, std::string* why)
{
    const double rate_hz = camera.info().rate_hz;
    const int max_frames = rate_hz > 0 ? static_cast<int>(std::ceil(kSettledSearchS * rate_hz)) + 4 : 64;
    int64_t previous_ns = -1;
    int64_t first_ns = -1;
    for (int k = 0; k < max_frames; ++k) {
        out->reset();
        const int rc = camera.next(*out, timeout_ms);
        if (rc < 0) {
            *why = "camera " + camera.info().name + ": " +
                (rc == -ENODATA ? std::string("ran out of frames") : camera.last_error());
            return -1;
        }
        const int64_t t = out->t_ns;
        first_ns = first_ns < 0 ? t : first_ns;
        int64_t period_ns = kUnknownPeriodNs;
        if (rate_hz > 0) {
            period_ns = static_cast<int64_t>(1e9 / rate_hz);
        } else if (previous_ns >= 0 && t > previous_ns) {
            period_ns = t - previous_ns;
        }
        previous_ns = t;
        if (t >= settled_ns + period_ns) {
            return 0;
        }
    }
    out->reset();
    *why = "camera " + camera.info().name + ": no frame exposed after the head settled in " +
        std::to_string(max_frames) + " frames (timestamps " + std::to_string(first_ns) + " .. " +
        std::to_string(previous_ns) + " ns, settled at " + std::to_string(settled_ns) +
        " ns on CLOCK_MONOTONIC): the camera must stamp its frames on CLOCK_MONOTONIC";
    return -1;
}

calib::ScheduleParams rotation_schedule_from(const HeadConfig& h)
{
    calib::ScheduleParams s;
    s.pan_max_deg = h.calib_pan_deg;
    s.tilt_max_deg = h.calib_tilt_deg;
    s.pan_steps = h.calib_pan_views;
    s.tilt_steps = h.calib_tilt_views;
    s.roll_deg = 0;
    return s;
}

bool calibrate_head_rotation(const Config& config, Camera& camera, const RotationCalibrationRequest& request,
    RotationCalibrationReport* report, std::string* why)
{
    *report = {};
    EyeSession session(config, camera, request);
    if (!session.start("rotation calibration", false, why)) {
        session.fill(report);
        return false;
    }
    const bool ok = session.sweep(&report->session, why);
    session.finish();
    session.fill(report);
    if (!ok) {
        return false;
    }
    if (report->session.parallax.flag && !request.force) {
        return true; // nothing written: the caller reports the verdict
    }
    if (!session.write(report->session, why)) {
        return false;
    }
    report->written = true;
    return true;
}

bool calibrate_head_oca(const Config& config, Camera& camera, const RotationCalibrationRequest& request,
    OcaCalibrationReport* report, std::string* why)
{
    *report = {};
    EyeSession session(config, camera, request);
    if (!session.start("optical-centre adjustment", true, why)) {
        return false;
    }
    const head::JointSpec& lens = session.lens_joint();
    calib::OcaSearchParams sp;
    sp.lo_mm = lens.min / kMm;
    sp.hi_mm = lens.max / kMm;
    sp.start_mm = session.lens_start_mm();
    sp.probe_mm = config.head.oca_probe_mm;
    sp.tolerance_mm = config.head.oca_tolerance_mm;
    sp.max_sweeps = config.head.oca_max_sweeps;
    report->key = session.lens_key();
    report->start_mm = sp.start_mm;
    if (!sp.valid(why)) {
        *why = config.path + ": head.oca_probe_mm, head.oca_tolerance_mm, head.oca_max_sweeps: " + *why;
        return false;
    }
    const calib::OcaMeasure measure = [&](double x_mm, calib::OcaSample* out, std::string* reason) {
        calib::RotationSessionResult r;
        if (!session.move_lens(x_mm, reason) || !session.sweep(&r, reason)) {
            return false;
        }
        *out = calib::oca_sample(r.parallax);
        return true;
    };
    if (!calib::adjust_optical_centre(measure, sp, &report->search, why)) {
        return false;
    }
    // The result checked by one more sweep with the lens there; its calibration is the eye's.
    report->lens_mm = report->search.position_mm;
    RotationCalibrationReport& final = report->at_result;
    if (!session.move_lens(report->lens_mm, why) || !session.sweep(&final.session, why)) {
        *why = "lens at " + std::to_string(report->lens_mm) + " mm (the result): " + *why;
        return false;
    }
    session.finish();
    session.fill(&final);
    if ((final.session.parallax.flag || !report->search.converged) && !request.force) {
        return true; // nothing written: the caller reports the verdict
    }
    if (!session.write(final.session, why)) {
        return false;
    }
    final.written = true;
    return true;
}

} // namespace ocellus
