#pragma once
// Geometry shared by the AGV algorithms: the calibrated rectified stereo camera mounted on the vehicle,
// the planar vehicle pose, and the stereo error model of the paper's Fig. 5.
//
// Frames. Camera: x right, y down, z forward (OpenCV). Vehicle: x forward, y left, z up, origin on the
// floor under the left camera's optical centre, which sits `height_m` above the floor and is pitched
// down by `tilt_rad` (no roll, no yaw against the vehicle). Map: x, y on the floor, z up; the vehicle pose
// (x_m, y_m, yaw_rad) places the vehicle frame in the map. Disparity d and depth Z follow Z = f B / d.
//
// Error model (Cucchiara et al., Sec. 3.2, Fig. 5): a disparity error sigma_d gives a depth error
// sigma_Z = Z^2 sigma_d / (f B) and a lateral error of about Z sigma_u / f; a position correction from a
// landmark at depth Z is believable only when it is below a few of those sigmas.

#include <opencv2/core/matx.hpp>

#include <string>

namespace ocellus::agv {

struct StereoCamera {
    int width_px = 640;
    int height_px = 480;
    double f_px = 525.0; // focal length of the rectified pair
    double cx_px = 319.5;
    double cy_px = 239.5;
    double baseline_m = 0.12;
    double height_m = 0.45; // optical centre above the floor
    double tilt_rad = 0.15; // pitch down, positive towards the floor

    bool valid(std::string* why) const;

    double depth_m(double disparity_px) const { return f_px * baseline_m / disparity_px; }
    double disparity_px(double depth_m) const { return f_px * baseline_m / depth_m; }

    // Rotation whose rows are the camera axes written in the vehicle frame (R_cam_from_vehicle).
    cv::Matx33d R_cam_from_vehicle() const;
    cv::Vec3d cam_to_vehicle(const cv::Vec3d& p_cam) const;
    cv::Vec3d vehicle_to_cam(const cv::Vec3d& p_vehicle) const;
    // Back-projection of pixel (u, v) with disparity d into the camera frame.
    cv::Vec3d pixel_to_cam(double u_px, double v_px, double disparity_px) const;
    // Homography taking floor points (x_m, y_m, 1) of the vehicle frame to left-image pixels (u, v, w).
    cv::Matx33d floor_to_image() const;
};

struct Pose2D {
    double x_m = 0.0;
    double y_m = 0.0;
    double yaw_rad = 0.0; // counter-clockwise from the map x axis

    // Vehicle-frame floor point to map frame, and back.
    cv::Vec2d to_map(const cv::Vec2d& p_vehicle) const;
    cv::Vec2d to_vehicle(const cv::Vec2d& p_map) const;
};

// Wraps an angle to (-pi, pi].
double wrap_angle_rad(double a);

struct StereoErrorModel {
    double disparity_sigma_px = 0.5; // disparity noise of the matcher
    double column_sigma_px = 1.0; // localisation noise of a landmark's column

    bool valid(std::string* why) const;
    double depth_sigma_m(const StereoCamera& cam, double depth_m) const;
    double lateral_sigma_m(const StereoCamera& cam, double depth_m) const;
    // Horizontal position error of a point triangulated at `depth_m` (both components combined).
    double position_sigma_m(const StereoCamera& cam, double depth_m) const;
};

} // namespace ocellus::agv
