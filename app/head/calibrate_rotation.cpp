#include "head/calibrate_rotation.h"

#include "actuators/head_drives.h"
#include "camera/camera.h"
#include "core/image.h"
#include "head/kinematics.h"
#include "modes/head.h"

#include <opencv2/core.hpp>

#include <cmath>
#include <numbers>

namespace ocellus {

namespace {
using head::Axis;

constexpr double kDegToRad = std::numbers::pi / 180.0;
constexpr int64_t kStepNs = 1'000'000; // the drives' simulation step
constexpr int64_t kHomingLimitNs = 20'000'000'000; // give up homing after this long
constexpr int64_t kMoveLimitNs = 10'000'000'000; // give up one move after this long
constexpr int64_t kDwellNs = 50'000'000; // stay settled this long before the capture
constexpr double kSettleCounts = 2.0; // settled within this many encoder counts of the set-point
constexpr double kScheduleCheckRad = 1e-9; // the eye's kinematics must reproduce the schedule to this
constexpr int kCaptureTimeoutMs = 2000;
constexpr int kLiveDrainFrames = 3; // frames a live camera may have buffered while the head moved

struct EyeTarget {
    double pan_rad = 0;
    double tilt_rad = 0;
};

// The joints, the kinematic pose and the names of the calibrated eye.
struct EyeAxes {
    Axis pan;
    Axis tilt;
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
        return {Axis::RightPan, Axis::RightTilt, "right", "right_eye"};
    }
    return {Axis::LeftPan, Axis::LeftTilt, "left", "left_eye"};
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
    for (int k = 0; k <= (live ? kLiveDrainFrames : 0); ++k) {
        capture.reset();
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

} // namespace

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
    if (config.general.mode != "head") {
        *why = config.path + ": general.mode is \"" + config.general.mode +
            "\": no head is configured (the rotation calibration needs general.mode = \"head\")";
        return false;
    }
    HeadDrivesOptions options;
    if (!head_drives_options(config, &options, why)) {
        *why = config.path + ": " + *why;
        return false;
    }
    const head::HeadModel& model = options.motion.model;
    const EyeAxes eye = eye_axes(request.eye);
    if (!model.joint(eye.pan).present || !model.joint(eye.tilt).present) {
        *why = config.path + ": head.joints: the rotation calibration turns the " + eye.name +
            " eye, and this head has no " + head::to_string(model.joint(eye.pan).present ? eye.tilt : eye.pan) +
            " joint";
        return false;
    }
    // A stereo camera gives the right eye its second stream; a single camera is the calibrated eye's.
    const std::size_t stream = request.eye == RotationEye::Right && camera.info().cameras > 1 ? 1 : 0;
    const calib::ScheduleParams schedule_params = rotation_schedule_from(config.head);
    if (!schedule_params.valid(why)) {
        *why = config.path + ": head.calib_*: " + *why;
        return false;
    }
    const std::vector<Eigen::Quaterniond> schedule = calib::make_rotation_schedule(schedule_params);
    report->scheduled_views = static_cast<int>(schedule.size());

    options.home_at_start = true; // incremental encoders: the orientations mean nothing unhomed
    HeadHardware hw;
    if (!hw.configure(config, options, why)) {
        *why = "head drives: " + *why;
        return false;
    }
    HeadRunner& runner = hw.runner();
    if (!hw.home(kHomingLimitNs, why)) {
        return false;
    }
    const head::JointVector q_home = runner.with([](const HeadDrives& d, int64_t) { return d.positions(); });
    std::vector<EyeTarget> targets;
    if (!eye_targets(model, eye, q_home, schedule, &targets, why)) {
        *why = config.path + ": " + *why;
        return false;
    }
    const Eigen::Matrix3d R_rest = eye.orientation(model, q_home, 0, 0);

    const bool live = config.camera.backend != "replay";
    if (camera.start() < 0) {
        *why = "camera " + camera.info().name + ": " + camera.last_error();
        return false;
    }
    std::size_t view = 0;
    const int64_t t_start_ns = runner.now_ns();
    const calib::CaptureAt capture = [&](const Eigen::Quaterniond& target, calib::CapturedView* out,
                                         std::string* reason) {
        const EyeTarget& t = targets[view];
        const head::JointTarget move[] = {{eye.pan, t.pan_rad}, {eye.tilt, t.tilt_rad}};
        const bool moving = runner.with(
            [&](HeadDrives& d, int64_t now) { return d.motion().move(move, now) == head::CommandResult::Ok; });
        if (!moving) {
            *reason = "the head refused the move (" + runner.status_text() + ")";
            return false;
        }
        const int64_t give_up_ns = runner.now_ns() + kMoveLimitNs;
        int64_t settled_since_ns = -1;
        int64_t now_ns = runner.now_ns();
        head::JointVector q {};
        while (now_ns < give_up_ns) {
            runner.advance_to(now_ns + kStepNs);
            bool stopped = false;
            const bool settled = runner.with([&](const HeadDrives& d, int64_t now) {
                now_ns = now;
                q = d.positions();
                stopped = d.tripped() || d.motion().any_fault();
                bool all = true;
                for (const Axis a : {eye.pan, eye.tilt}) {
                    all = all && d.motion().axis(a).settled(kSettleCounts / model.joint(a).counts_per_unit);
                }
                return all;
            });
            if (stopped) {
                *reason = "the head stopped: " + runner.status_text();
                return false;
            }
            if (!settled) {
                settled_since_ns = -1;
            } else if (settled_since_ns < 0) {
                settled_since_ns = now_ns;
            } else if (now_ns - settled_since_ns >= kDwellNs) {
                break;
            }
        }
        if (settled_since_ns < 0 || now_ns - settled_since_ns < kDwellNs) {
            *reason = "the head did not settle (" + runner.status_text() + ")";
            return false;
        }
        const Eigen::Matrix3d R = eye.pose(head::forward_kinematics(model.geometry, q)).R_base_from_cam;
        out->q_world_from_camera = Eigen::Quaterniond(R).normalized();
        const double err = Eigen::AngleAxisd((R_rest.transpose() * R).transpose() * target.toRotationMatrix()).angle();
        report->max_orientation_error_deg = std::max(report->max_orientation_error_deg, err / kDegToRad);
        ++view;
        return take_frame(camera, live, stream, &out->grey, reason);
    };
    calib::RotationSessionParams params;
    params.calib.rotations_known = true;
    const bool ok = calib::run_rotation_session(schedule, capture, params, &report->session, why);
    camera.stop();
    runner.stop(); // real drives: quick stop
    report->settle_s = static_cast<double>(runner.now_ns() - t_start_ns) * 1e-9;
    if (!ok) {
        return false;
    }
    if (report->session.parallax.flag && !request.force) {
        return true; // nothing written: the caller reports the verdict
    }
    const int width = camera.info().width;
    const int height = camera.info().height;
    const calib::CameraCalibration c =
        calib::to_calibration(report->session.calib.K, width, height, report->session.calib.rms_px);
    if (!request.yaml_path.empty() && !calib::write_calibration_yaml(request.yaml_path, c, why)) {
        return false;
    }
    if (!request.ros_camera_info_path.empty() &&
        !calib::write_ros_camera_info(request.ros_camera_info_path, c, eye.ros_camera_name, why)) {
        return false;
    }
    report->written = true;
    return true;
}

} // namespace ocellus
