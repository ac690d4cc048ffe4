#pragma once
// `ocellus calibrate rotation`: the pure-rotation self-calibration of section 3 of Batista et al. run
// on the head itself. One eye (the left unless asked) pans and tilts through the serpentine schedule of
// calib/rotation_session.h (head.calib_pan_deg/tilt_deg, calib_pan_views/tilt_views; no roll: the eye
// has no roll joint, and pan plus tilt already give Hartley's method its two rotation axes) while the
// neck holds still, so the camera turns about the eye's rotation centre and, with the optical-centre
// joint at zero, about its centre of projection. At each view the head (HeadDrives, homed first) moves,
// settles, and one frame is taken from the configured camera (for the right eye the second stream of a
// stereo camera, else its only one); the camera's orientation is read from
// the encoders through the forward kinematics, not taken from the schedule. run_rotation_session()
// then tracks, calibrates, runs the parallax check and writes the calibration (OpenCV YAML, ROS
// camera_info).
//
// With the simulated drives the head runs in its own time (1 ms steps), so a replayed camera whose
// frames were rendered at the schedule's orientations (tests/head/rotation_views.cpp) stands in for a
// camera on the head. From a live camera the first frame exposed after the head settled is taken
// (take_settled_capture()).
// Errors: false with a message naming the config key or the view at fault.

#include "calib/rotation_calib.h"
#include "calib/rotation_session.h"
#include "config/config.h"
#include "head/kinematics.h"

#include <functional>
#include <string>

namespace ocellus {

class Camera;
struct Capture;

enum class RotationEye : unsigned char { Left, Right };

struct RotationCalibrationRequest {
    RotationEye eye = RotationEye::Left; // the right eye takes a stereo camera's second stream
    std::string yaml_path; // "" = not written
    std::string ros_camera_info_path; // "" = not written
    bool force = false; // write the files even when the parallax check flags a translation
    // Called with the settled joint positions before each frame is taken (progress, or a simulated
    // camera on the head).
    std::function<void(const head::JointVector&)> before_capture;
};

struct RotationCalibrationReport {
    calib::RotationSessionResult session;
    int scheduled_views = 0;
    double settle_s = 0; // head time spent moving and settling
    double max_orientation_error_deg = 0; // reached orientation (encoders) against the schedule
    bool written = false; // the files were written (not when parallax was flagged without force)
};

calib::ScheduleParams rotation_schedule_from(const HeadConfig& head);

// The first capture of a live camera that was exposed after settled_ns (CLOCK_MONOTONIC, as V4L2 stamps
// frames; libcamera's CLOCK_BOOTTIME is the same clock on a robot that has not been suspended). The
// frames before it waited in the driver's queue while the head moved, or were exposed (partly) during
// the move: a frame counts from one frame period after settled_ns (1 / camera.info().rate_hz, else the
// interval between the frames seen), since a timestamp may mark the end of the exposure or readout.
// Gives up after about 2 s of frames, naming the timestamps (a camera stamping on another clock).
// Returns 0, or -1 with *why.
int take_settled_capture(Camera& camera, int64_t settled_ns, int timeout_ms, Capture* out, std::string* why);

bool calibrate_head_rotation(const Config& config, Camera& camera, const RotationCalibrationRequest& request,
    RotationCalibrationReport* report, std::string* why);

// `ocellus calibrate oca`: the optical-centre adjustment of section 3.3 on the head. The eye's lens
// (left_oca or right_oca) starts at head.left_oca_mm / right_oca_mm (where homing leaves it); for each
// lens position calib::adjust_optical_centre() asks for, the lens moves there and the eye sweeps the
// rotation schedule as above, and the parallax score of the check is measured; at the position of least
// parallax one more sweep checks the result and gives the eye's calibration, written as above unless
// the check still flags parallax or the search did not converge (force writes anyway). The position is
// for the config (report.key); the lens is left there.
struct OcaCalibrationReport {
    calib::OcaSearchResult search;
    const char* key = ""; // the config key of the result: head.left_oca_mm or head.right_oca_mm
    double start_mm = 0;
    double lens_mm = 0; // the result: where the lens was left
    RotationCalibrationReport at_result; // the check at the result
};

bool calibrate_head_oca(const Config& config, Camera& camera, const RotationCalibrationRequest& request,
    OcaCalibrationReport* report, std::string* why);

} // namespace ocellus
