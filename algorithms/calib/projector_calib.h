#pragma once
// Projector-camera calibration by Gray-code structured light (Moreno and Taubin, "Simple, Accurate, and
// Robust Projector-Camera Calibration", 3DIMPVT 2012). A projector is calibrated as an inverse camera:
// it projects the Gray-code sequence of cv::structured_light::GrayCodePattern onto a printed chessboard
// and the camera captures each pattern. Per pose:
//   1. the chessboard's inner corners are found in the capture of the white image
//      (cv::findChessboardCorners + cv::cornerSubPix, as calib/chessboard.h);
//   2. every camera pixel lit by the projector (shadow mask: white - black > black_threshold) is decoded
//      into a projector column and row (GrayCodePattern::getProjPixel; a pixel where some pattern and its
//      inverse differ by less than white_threshold is not decoded);
//   3. each corner gets projector coordinates from a local homography (section 3.2 of the paper): fitted
//      (RANSAC, then least squares on the inliers) from the decoded camera pixels in a window around the
//      corner to their projector pixels, and applied to the sub-pixel corner. A corner with too few decoded
//      pixels in its window is dropped; a pose that keeps too few corners is refused, naming the pose.
// Then the camera is calibrated by Zhang's method (cv::calibrateCamera) unless its calibration is given,
// the projector by cv::calibrateCamera on the corners' projector coordinates, and cv::stereoCalibrate with
// both intrinsics fixed gives R, T: X = T_proj_from_cam (x_proj = R x_cam + T, metres, as the board's
// square size).
//
// Pattern order (file names NN.png of `ocellus calibrate projector` follow it): 0 = white, 1 = black,
// then GrayCodePattern::generate()'s order: for each column bit its pattern and the inverse, then the
// same for each row bit (2 * (ceil(log2 width) + ceil(log2 height)) images).
//
// Limits: the local homography assumes the board is flat and the projector's distortion small over a
// window; projector pixels finer than the camera's decode with noisy low bits (the homography averages
// them); a single board, no per-pose outlier rejection; intrinsics are estimated with k1 k2 p1 p2 (k3
// fixed at zero) by default.
// Errors follow the algorithms/ convention: bool with a message naming the pose, image or file at fault.

#include "calib/calib_io.h"
#include "calib/chessboard.h"

#include <opencv2/calib3d.hpp>
#include <opencv2/core/mat.hpp>

#include <string>
#include <vector>

namespace ocellus::calib {

constexpr int kWhitePattern = 0;
constexpr int kBlackPattern = 1;
constexpr int kFirstGrayPattern = 2;

// The number of images to project (white, black and the Gray code) for a projector of this size.
int projector_pattern_count(cv::Size projector);
// The images to project, 8-bit grey at the projector's size, in the order above.
bool make_projector_patterns(cv::Size projector, std::vector<cv::Mat>* patterns, std::string* why);

struct ProjectorCalibParams {
    ProjectorCalibParams() { board.fast_check = true; }
    cv::Size projector_size;
    ChessboardParams board; // board.fast_check is set: a pose without the board is refused quickly
    int white_threshold = 5; // grey levels: |pattern - inverse| below this leaves a pixel undecoded
    int black_threshold = 40; // grey levels: white - black below this is a shadow (not decoded)
    int homography_half_window_px = 15; // camera pixels either side of a corner
    int min_window_pixels = 60; // decoded pixels a corner's window needs, else the corner is dropped
    double homography_ransac_px = 2.0; // projector pixels; 0: least squares on all of them
    double min_corner_fraction = 0.6; // of the board's corners a pose must keep
    int min_poses = 3;
    int camera_flags = cv::CALIB_FIX_K3; // cv::calibrateCamera flags
    int projector_flags = cv::CALIB_FIX_K3;
    bool valid(std::string* why) const;
};

// Decoded projector pixels of one pose: proj_px (CV_32SC2, x = column, y = row, (-1, -1) where not
// decoded) and the count of decoded pixels.
struct DecodedPose {
    cv::Mat proj_px;
    int decoded = 0;
};

// images: 8-bit grey captures in the pattern order, all of the camera's size.
bool decode_gray_code(
    const std::vector<cv::Mat>& images, const ProjectorCalibParams& params, DecodedPose* out, std::string* why);

// The projector coordinates of a camera point by the local homography; false (the corner is dropped)
// when fewer than min_window_pixels pixels of the window decoded or no homography was found.
bool local_homography_point(const DecodedPose& decoded, cv::Point2f camera_px, const ProjectorCalibParams& params,
    cv::Point2f* projector_px, int* window_pixels);

struct PoseCorners {
    std::string name;
    cv::Size image_size;
    std::vector<cv::Point2f> camera_all; // every board corner, board order (the camera's calibration)
    std::vector<int> kept; // board indices of the corners that have projector coordinates
    std::vector<cv::Point2f> camera_px; // of the kept corners
    std::vector<cv::Point2f> projector_px;
    int decoded_pixels = 0;
};

// One pose: name is used in messages ("pose_03"); images as for decode_gray_code.
bool find_pose_corners(const std::string& name, const std::vector<cv::Mat>& images,
    const ProjectorCalibParams& params, PoseCorners* out, std::string* why);

struct ProjectorCalibration {
    CameraCalibration camera; // rms_px: the camera's RMS reprojection error (given or Zhang's)
    bool camera_present = true; // false: a file without the camera's keys was read
    int projector_width = 0;
    int projector_height = 0;
    cv::Matx33d projector_matrix = cv::Matx33d::eye();
    std::vector<double> projector_distortion; // k1 k2 p1 p2 k3
    cv::Matx44d T_proj_from_cam = cv::Matx44d::eye();
    double projector_rms_px = 0; // cv::calibrateCamera on the projector coordinates
    double stereo_rms_px = 0; // cv::stereoCalibrate, both devices, intrinsics fixed
    bool camera_given = false;
    std::vector<std::string> poses;
    std::vector<int> corners_per_pose; // kept corners
    bool valid(std::string* why) const;
};

// known_camera: nullptr to calibrate the camera from the same poses.
bool calibrate_projector(const std::vector<PoseCorners>& poses, const ProjectorCalibParams& params,
    const CameraCalibration* known_camera, ProjectorCalibration* out, std::string* why);

// The result file: the camera's keys of calib_io.h (image_width, image_height, camera_matrix,
// distortion_coefficients, avg_reprojection_error), projector_width, projector_height, projector_matrix,
// projector_distortion, T_proj_from_cam (4x4), projector_rms_px, stereo_rms_px, poses, corners_per_pose.
// The reader needs only projector_width, projector_height, projector_matrix and T_proj_from_cam (rigid
// to 1e-3); the camera's keys are read when camera_matrix is present. It is what app/modes/sar.cpp's
// read_projector_calibration() uses for sar.projector_calibration.
bool write_projector_calibration_yaml(const std::string& path, const ProjectorCalibration& c, std::string* why);
bool read_projector_calibration_yaml(const std::string& path, ProjectorCalibration* c, std::string* why);

} // namespace ocellus::calib
