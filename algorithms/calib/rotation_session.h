#pragma once
// The whole rotation calibration as one call, for `ocellus calibrate rotation` and the host tools:
// a schedule of camera orientations -> capture at each (the caller moves the head and reads its
// encoders) -> KLT tracks in schedule order -> calibrate_rotation() -> check_parallax() -> the
// calibration written as OpenCV FileStorage YAML (and, if asked, ROS camera_info). The capture callback
// is where the app room plugs in the head's motion control; this file never touches a device.
// make_rotation_schedule() gives a serpentine pan/tilt sweep with a small roll that follows the pan, so
// the rotations span three axes (Hartley's method needs at least two) and neighbouring views overlap.
// Errors follow the algorithms/ convention: bool with a message in *why.

#include "calib/calib_io.h"
#include "calib/klt_tracks.h"
#include "calib/rotation_calib.h"

#include <opencv2/core/mat.hpp>

#include <functional>
#include <string>
#include <vector>

namespace ocellus::calib {

struct ScheduleParams {
    double pan_max_deg = 20;
    double tilt_max_deg = 15;
    int pan_steps = 5; // views per row, pan from -max to +max
    int tilt_steps = 4; // rows
    double roll_deg = 4; // roll from -roll_deg to +roll_deg along with pan
    bool valid(std::string* why) const;
};
// Orientations of the camera in the head's fixed frame (camera x right, y down, z forward at rest).
std::vector<Eigen::Quaterniond> make_rotation_schedule(const ScheduleParams& params);

struct CapturedView {
    cv::Mat grey; // 8-bit
    Eigen::Quaterniond q_world_from_camera = Eigen::Quaterniond::Identity(); // measured (encoders)
};
// Moves to `target`, waits for the head to settle, captures one image; false with a reason.
using CaptureAt = std::function<bool(const Eigen::Quaterniond& target, CapturedView* out, std::string* why)>;

struct RotationSessionParams {
    KltParams klt;
    RotationCalibParams calib;
    ParallaxParams parallax;
    std::string yaml_path; // empty: not written
    std::string ros_camera_info_path; // empty: not written
    std::string camera_name = "ocellus";
};

struct RotationSessionResult {
    RotationCalibResult calib;
    ParallaxResult parallax;
    int views = 0;
    int tracks = 0;
};

// Tracks and calibrates already captured views (rotations used when params.calib.rotations_known).
bool calibrate_views(const std::vector<CapturedView>& views, const RotationSessionParams& params,
    RotationSessionResult* out, std::string* why);
// Drives the schedule through `capture`, then calibrate_views().
bool run_rotation_session(const std::vector<Eigen::Quaterniond>& schedule, const CaptureAt& capture,
    const RotationSessionParams& params, RotationSessionResult* out, std::string* why);

} // namespace ocellus::calib
