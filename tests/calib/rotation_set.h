#pragma once
// Deterministic synthetic pure-rotation sets for the rotation calibration (tests and ocellus-eval).
// The scene is a textured cube (half-size far_depth_m, six real opencv-doc images as faces, the
// "distant scene") with three textured panels between 0.7 and 1.4 m in front of the camera so that a
// translating centre of projection shows parallax. The camera (known K with radial distortion k1,
// 640x480 by default) follows the serpentine schedule of calib/rotation_session.h (pan +-20, tilt
// +-15 degrees, alternating roll); its centre of projection sits axis_offset_m ahead of the rotation
// centre along the optical axis, so an offset of 0 is a pure rotation. render_rotation_set() renders
// every view by ray casting (bilinear texture lookup, 1 grey level of image noise), tracks features with
// calib::KltTracker on the rendered images and adds feature_noise_px Gaussian noise to each tracked
// position. project_rotation_set() gives noise-controlled tracks of random scene points without
// rendering, for fast unit tests. Both are deterministic for a seed.

#include "calib/calib_io.h"
#include "calib/rotation_calib.h"
#include "calib/rotation_session.h"

#include <opencv2/core/mat.hpp>

#include <cstdint>
#include <memory>
#include <string>
#include <vector>

namespace ocellus::calib::synth {

struct SynthParams {
    int width = 640;
    int height = 480;
    Intrinsics K_true {520.0, 516.0, 324.5, 236.5, -0.12};
    ScheduleParams schedule;
    double axis_offset_m = 0; // centre of projection ahead of the rotation centre
    double feature_noise_px = 0.5;
    double image_noise_grey = 1.0;
    double far_depth_m = 4.0;
    bool near_panels = true;
    std::uint64_t seed = 1;
};

struct SynthSet {
    std::vector<cv::Mat> images; // rendered views (empty from project_rotation_set)
    std::vector<std::string> names; // view_00.png, ...
    RotationSet set; // tracks and the true rotations
};

struct Scene;

// Single views of the scene of render_rotation_set() (world frame: the camera at rest, the rotation
// centre at the origin) for any orientation and centre of projection: a simulated camera on a head.
class ViewRenderer {
public:
    ViewRenderer();
    ~ViewRenderer();
    ViewRenderer(const ViewRenderer&) = delete;
    ViewRenderer& operator=(const ViewRenderer&) = delete;
    bool configure(const SynthParams& p, std::string* why); // loads the textures
    // An 8-bit view with R_world_from_camera R and the centre of projection at C_world_m; the image
    // noise is drawn from noise_seed.
    void render(const Eigen::Matrix3d& R, const Eigen::Vector3d& C_world_m, std::uint64_t noise_seed, cv::Mat* grey);

private:
    SynthParams p_;
    std::unique_ptr<Scene> scene_;
    std::vector<Eigen::Vector3d> rays_; // per pixel, undistorted, z = 1
    cv::Mat img_;
    cv::Mat noise_;
};

// The directory of the opencv-doc textures; empty when they are not installed.
std::string texture_dir();

bool render_rotation_set(const SynthParams& p, SynthSet* out, std::string* why);
RotationSet project_rotation_set(const SynthParams& p, int points);

// Writes view_NN.png, rotations.txt and K_true.yml into dir (which must exist).
bool write_rotation_set(const std::string& dir, const SynthParams& p, const SynthSet& s, std::string* why);

} // namespace ocellus::calib::synth
