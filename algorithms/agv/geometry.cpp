// Camera and pose geometry of the AGV algorithms; see geometry.h for the frames and the error model.

#include "agv/geometry.h"

#include <cmath>
#include <numbers>

namespace ocellus::agv {

namespace {
constexpr double kMaxTiltRad = 1.2; // beyond ~70 degrees the floor homography degenerates
}

bool StereoCamera::valid(std::string* why) const
{
    auto fail = [&](const char* msg) {
        if (why) {
            *why = msg;
        }
        return false;
    };
    if (width_px < 16 || height_px < 16) {
        return fail("camera width_px and height_px must be at least 16");
    }
    if (!(f_px > 0.0)) {
        return fail("camera f_px must be positive");
    }
    if (!(cx_px >= 0.0 && cx_px < width_px && cy_px >= 0.0 && cy_px < height_px)) {
        return fail("camera cx_px, cy_px must lie inside the image");
    }
    if (!(baseline_m > 0.0)) {
        return fail("camera baseline_m must be positive");
    }
    if (!(height_m > 0.0)) {
        return fail("camera height_m must be positive (the camera must be above the floor)");
    }
    if (!(std::abs(tilt_rad) < kMaxTiltRad)) {
        return fail("camera tilt_rad must be within +-1.2 rad");
    }
    return true;
}

cv::Matx33d StereoCamera::R_cam_from_vehicle() const
{
    const double c = std::cos(tilt_rad);
    const double s = std::sin(tilt_rad);
    // rows: camera x (right), y (down), z (forward) in vehicle coordinates (forward, left, up)
    return {0.0, -1.0, 0.0, -s, 0.0, -c, c, 0.0, -s};
}

cv::Vec3d StereoCamera::cam_to_vehicle(const cv::Vec3d& p_cam) const
{
    return R_cam_from_vehicle().t() * p_cam + cv::Vec3d(0.0, 0.0, height_m);
}

cv::Vec3d StereoCamera::vehicle_to_cam(const cv::Vec3d& p_vehicle) const
{
    return R_cam_from_vehicle() * (p_vehicle - cv::Vec3d(0.0, 0.0, height_m));
}

cv::Vec3d StereoCamera::pixel_to_cam(double u_px, double v_px, double disparity_px) const
{
    const double z = depth_m(disparity_px);
    return {(u_px - cx_px) * z / f_px, (v_px - cy_px) * z / f_px, z};
}

cv::Matx33d StereoCamera::floor_to_image() const
{
    const cv::Matx33d R = R_cam_from_vehicle();
    const cv::Vec3d t = -(R * cv::Vec3d(0.0, 0.0, height_m));
    const cv::Matx33d K(f_px, 0.0, cx_px, 0.0, f_px, cy_px, 0.0, 0.0, 1.0);
    const cv::Matx33d M(R(0, 0), R(0, 1), t[0], R(1, 0), R(1, 1), t[1], R(2, 0), R(2, 1), t[2]);
    return K * M;
}

cv::Vec2d Pose2D::to_map(const cv::Vec2d& p) const
{
    const double c = std::cos(yaw_rad);
    const double s = std::sin(yaw_rad);
    return {x_m + c * p[0] - s * p[1], y_m + s * p[0] + c * p[1]};
}

cv::Vec2d Pose2D::to_vehicle(const cv::Vec2d& p) const
{
    const double c = std::cos(yaw_rad);
    const double s = std::sin(yaw_rad);
    const double dx = p[0] - x_m;
    const double dy = p[1] - y_m;
    return {c * dx + s * dy, -s * dx + c * dy};
}

double wrap_angle_rad(double a)
{
    constexpr double kTwoPi = 2.0 * std::numbers::pi;
    a = std::fmod(a, kTwoPi);
    if (a <= -std::numbers::pi) {
        a += kTwoPi;
    } else if (a > std::numbers::pi) {
        a -= kTwoPi;
    }
    return a;
}

bool StereoErrorModel::valid(std::string* why) const
{
    if (!(disparity_sigma_px > 0.0) || !(column_sigma_px > 0.0)) {
        if (why) {
            *why = "error model disparity_sigma_px and column_sigma_px must be positive";
        }
        return false;
    }
    return true;
}

double StereoErrorModel::depth_sigma_m(const StereoCamera& cam, double depth_m) const
{
    return depth_m * depth_m * disparity_sigma_px / (cam.f_px * cam.baseline_m);
}

double StereoErrorModel::lateral_sigma_m(const StereoCamera& cam, double depth_m) const
{
    return depth_m * column_sigma_px / cam.f_px;
}

double StereoErrorModel::position_sigma_m(const StereoCamera& cam, double depth_m) const
{
    return std::hypot(depth_sigma_m(cam, depth_m), lateral_sigma_m(cam, depth_m));
}

} // namespace ocellus::agv
