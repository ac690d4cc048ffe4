#include "calib/rotation_session.h"

#include <cmath>

namespace ocellus::calib {

namespace {

constexpr double kDegToRad = M_PI / 180.0;

} // namespace

bool ScheduleParams::valid(std::string* why) const
{
    if (pan_steps < 1 || tilt_steps < 1 || pan_steps * tilt_steps < 3 || !(pan_max_deg >= 0) ||
        !(tilt_max_deg >= 0) || !(std::abs(roll_deg) < 90) || pan_max_deg >= 90 || tilt_max_deg >= 90) {
        *why = "rotation schedule wants at least 3 views and angles below 90 degrees";
        return false;
    }
    return true;
}

std::vector<Eigen::Quaterniond> make_rotation_schedule(const ScheduleParams& p)
{
    std::vector<Eigen::Quaterniond> out;
    for (int r = 0; r < p.tilt_steps; ++r) {
        const double tilt = p.tilt_steps > 1 ? -p.tilt_max_deg + 2 * p.tilt_max_deg * r / (p.tilt_steps - 1) : 0.0;
        for (int c = 0; c < p.pan_steps; ++c) {
            const int cc = (r % 2 == 0) ? c : p.pan_steps - 1 - c; // serpentine
            const double pan = p.pan_steps > 1 ? -p.pan_max_deg + 2 * p.pan_max_deg * cc / (p.pan_steps - 1) : 0.0;
            // Roll follows pan (no roll change between rows, so the row change stays trackable).
            const double roll = p.pan_max_deg > 0 ? p.roll_deg * pan / p.pan_max_deg : 0.0;
            // Pan about the camera's y (down) axis, then tilt about the panned x axis, then roll about z.
            const Eigen::Quaterniond q = Eigen::AngleAxisd(pan * kDegToRad, Eigen::Vector3d::UnitY()) *
                Eigen::AngleAxisd(tilt * kDegToRad, Eigen::Vector3d::UnitX()) *
                Eigen::AngleAxisd(roll * kDegToRad, Eigen::Vector3d::UnitZ());
            out.push_back(q.normalized());
        }
    }
    return out;
}

bool calibrate_views(const std::vector<CapturedView>& views, const RotationSessionParams& params,
    RotationSessionResult* out, std::string* why)
{
    if (views.size() < 2 || views[0].grey.empty()) {
        *why = "rotation calibration needs at least 2 captured views";
        return false;
    }
    KltTracker klt;
    if (!klt.configure(params.klt, views[0].grey.cols, views[0].grey.rows, why)) {
        return false;
    }
    RotationSet set;
    set.image_width = views[0].grey.cols;
    set.image_height = views[0].grey.rows;
    set.images = static_cast<int>(views.size());
    for (const CapturedView& v : views) {
        if (!klt.add_image(v.grey, why)) {
            return false;
        }
        set.q_world_from_camera.push_back(v.q_world_from_camera);
    }
    set.tracks = klt.tracks();
    if (!params.calib.rotations_known) {
        set.q_world_from_camera.clear();
    }
    out->views = set.images;
    out->tracks = static_cast<int>(set.tracks.size());
    if (!calibrate_rotation(set, params.calib, &out->calib, why)) {
        return false;
    }
    if (!check_parallax(set, out->calib.K, out->calib.q_world_from_camera, params.parallax, &out->parallax, why)) {
        return false;
    }
    const CameraCalibration c = to_calibration(out->calib.K, set.image_width, set.image_height, out->calib.rms_px);
    if (!params.yaml_path.empty() && !write_calibration_yaml(params.yaml_path, c, why)) {
        return false;
    }
    if (!params.ros_camera_info_path.empty() &&
        !write_ros_camera_info(params.ros_camera_info_path, c, params.camera_name, why)) {
        return false;
    }
    return true;
}

bool run_rotation_session(const std::vector<Eigen::Quaterniond>& schedule, const CaptureAt& capture,
    const RotationSessionParams& params, RotationSessionResult* out, std::string* why)
{
    if (!capture || schedule.size() < 2) {
        *why = "rotation session needs a capture function and at least 2 scheduled orientations";
        return false;
    }
    std::vector<CapturedView> views(schedule.size());
    for (std::size_t i = 0; i < schedule.size(); ++i) {
        if (!capture(schedule[i], &views[i], why)) {
            *why = "view " + std::to_string(i) + ": " + *why;
            return false;
        }
    }
    return calibrate_views(views, params, out, why);
}

} // namespace ocellus::calib
