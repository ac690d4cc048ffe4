#pragma once
// A deterministic projector-camera scene for the Gray-code calibration (calib/projector_calib.h): a
// pinhole camera at the origin and a pinhole projector with known intrinsics and a known
// X = T_proj_from_cam (by default 20 cm to the camera's right, turned 8 degrees toward the camera's
// axis), no lens distortion, and a printed chessboard (9x6 inner corners of 30 mm, a 30 mm white margin)
// at several known poses 0.6-1.2 m away, tilted up to 25 degrees. render() forms the camera image of
// one projector image: each camera pixel's ray meets the board plane; the board's albedo (black squares
// 0.2, white and margin 0.9, averaged over 3x3 sub-pixel samples) is lit by an ambient term plus the
// projector's image sampled bilinearly where the pixel centre's point projects into the projector
// (nothing outside its image); pixels off the board see a dark background. Intensity = albedo *
// (ambient + gain * projected / 255) + Gaussian noise (seeded per pose and image), clamped to 8 bit.
// Limits: no defocus, no interreflection, no projector or camera distortion.


#include <opencv2/core/mat.hpp>

#include <cstdint>
#include <vector>

namespace ocellus::calib::synth {

struct BoardPose {
    cv::Matx33d R_cam_from_board;
    cv::Vec3d t_cam_from_board; // metres
};

struct ProjectorScene {
    cv::Size camera_size {640, 480};
    cv::Matx33d K_cam {800, 0, 322.5, 0, 800, 238.5, 0, 0, 1};
    cv::Size projector_size {640, 400};
    cv::Matx33d K_proj {600, 0, 318.0, 0, 600, 226.0, 0, 0, 1};
    cv::Matx33d R_proj_from_cam = cv::Matx33d::eye();
    cv::Vec3d t_proj_from_cam;
    cv::Size inner_corners {9, 6};
    double square_m = 0.03;
    double margin_m = 0.03;
    double ambient_grey = 20;
    double gain_grey = 200;
    double noise_grey = 1.5;
    std::vector<BoardPose> poses;
    std::uint64_t seed = 1;
};

// The scene described above, with 6 poses (0.62-1.15 m, tilted 14-25 degrees).
ProjectorScene default_projector_scene();

// The board's inner corners in the board frame (x along the columns, y along the rows, z = 0), metres.
cv::Point3d board_corner(const ProjectorScene& scene, int index);
cv::Point2d project_to_camera(const ProjectorScene& scene, int pose, const cv::Point3d& board_point);
cv::Point2d project_to_projector(const ProjectorScene& scene, int pose, const cv::Point3d& board_point);

// Renders the camera's view of one pose under projected images; construction does the per-pixel ray
// casting once, render() is cheap per projector image.
class PoseRenderer {
public:
    PoseRenderer(const ProjectorScene& scene, int pose);
    // projected: 8-bit grey at the projector's size; image_index salts the noise seed.
    cv::Mat render(const cv::Mat& projected, int image_index) const;

private:
    const ProjectorScene& scene_;
    int pose_;
    cv::Mat map_x_; // projector coordinates of each camera pixel (CV_32F, -1e4 where not lit)
    cv::Mat map_y_;
    cv::Mat fixed_map_xy_; // the same in cv::convertMaps' fixed-point form
    cv::Mat fixed_map_frac_;
    cv::Mat albedo_; // CV_32F
};

// Every capture of a pose, in the order of `patterns` (make_projector_patterns).
std::vector<cv::Mat> render_pose(const ProjectorScene& scene, int pose, const std::vector<cv::Mat>& patterns);

} // namespace ocellus::calib::synth
