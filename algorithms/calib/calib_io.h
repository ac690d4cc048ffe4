#pragma once
// Calibration files. A calibration is written as OpenCV FileStorage YAML with the keys OpenCV's own
// calibration sample uses (image_width, image_height, camera_matrix, distortion_coefficients as a 1x5
// k1 k2 p1 p2 k3 row, plus avg_reprojection_error), so cv::FileStorage and tools that read that sample's
// output load it directly, and can be exported as a ROS camera_info YAML (camera_calibration_parsers'
// format: plumb_bob, identity rectification, projection = [K | 0]). Rotation files have one line per
// image, `filename qw qx qy qz` (the camera's orientation in a fixed frame), `#` starts a comment.
// Errors follow the algorithms/ convention: bool with a message naming the file (and line).

#include "calib/rotation_calib.h"

#include <opencv2/core/mat.hpp>
#include <opencv2/core/persistence.hpp>

#include <string>
#include <vector>

namespace ocellus::calib {

struct CameraCalibration {
    int image_width = 0;
    int image_height = 0;
    cv::Matx33d camera_matrix = cv::Matx33d::eye();
    std::vector<double> distortion; // k1 k2 p1 p2 k3 (shorter vectors are padded with zeros)
    double rms_px = 0;
    bool valid(std::string* why) const;
};

CameraCalibration to_calibration(const Intrinsics& in, int image_width, int image_height, double rms_px);
Intrinsics to_intrinsics(const CameraCalibration& c); // k1 only

bool write_calibration_yaml(const std::string& path, const CameraCalibration& c, std::string* why);
// Reads camera_matrix and distortion_coefficients (image_width/height optional, 0 when absent).
bool read_calibration_yaml(const std::string& path, CameraCalibration* c, std::string* why);
// The same keys within an open FileStorage, for files that hold more than the camera (the projector
// calibration); `path` prefixes the reasons. OpenCV may throw cv::Exception on values it cannot convert.
void write_camera_keys(cv::FileStorage& fs, const CameraCalibration& c);
bool read_camera_keys(const cv::FileStorage& fs, const std::string& path, CameraCalibration* c, std::string* why);
bool write_ros_camera_info(
    const std::string& path, const CameraCalibration& c, const std::string& camera_name, std::string* why);

struct RotationEntry {
    std::string filename;
    Eigen::Quaterniond q_world_from_camera;
};
bool read_rotations(const std::string& path, std::vector<RotationEntry>* out, std::string* why);
bool write_rotations(const std::string& path, const std::vector<RotationEntry>& entries, std::string* why);

} // namespace ocellus::calib
