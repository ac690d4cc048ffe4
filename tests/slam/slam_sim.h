#pragma once
// A simulated office for the stereo SLAM: a rectangular room with a block of offices in the middle, so the
// robot drives a loop round a corridor; every wall (floor to ceiling) is textured with an image from
// opencv-doc, the floor and ceiling are plain. A level stereo camera like the paper's (small baseline,
// wide angle, 320x240) looks forward from the robot. Two ways to observe it:
//  - feature level (features(k)): what an ideal front end would report, for speed: world points on the
//    walls are tracked while visible (not occluded, in range, inside the image), the count held constant,
//    with pixel and disparity noise, tracks lost at random, a share of tracks whose disparity locks onto a
//    wrong match for the rest of the track (persistent gross mismatch), one-off gross disparity errors,
//    and "phantom" corners on depth discontinuities (large 3x3 depth spread, wandering disparity).
//  - image level (render(k)): the rectified stereo pair itself, ray cast column by column (the walls are
//    vertical and the camera level), for the real front end; windows(k) renders just the small windows the
//    loop closure asks for, so the feature-level runs get real pixels there too.
// The robot follows the corridor's centre line with rounded corners; odometry is the true (V, omega) plus
// white noise. Everything is deterministic for a seed.

#include "core/types.h"
#include "slam/ekf_slam.h"
#include "slam/front_end.h"
#include "slam/stereo_slam.h"

#include <opencv2/core/mat.hpp>

#include <cstdint>
#include <string>
#include <vector>

namespace ocellus::slam::sim {

struct SimParams {
    uint32_t seed = 1;
    int width = 320;
    int height = 240;
    double hfov_deg = 90.0;
    double baseline_m = 0.088;
    double camera_forward_m = 0.3; // ahead of the rear axle
    double camera_height_m = 0.5;
    double room_x_m = 12.0; // outer walls
    double room_y_m = 7.0;
    double corridor_m = 2.0; // between the outer walls and the office block
    double wall_height_m = 2.5;
    double texture_px_per_m = 120.0;
    double speed_mps = 0.3;
    double rate_hz = 5.0;
    double loops = 1.2; // laps of the corridor
    double corner_radius_m = 0.6;
    double odo_sigma_v_mps = 0.03; // odometry noise per step
    double odo_sigma_omega_radps = 0.03;
    int features = 30;
    double points_per_m2 = 5.0;
    double max_range_m = 12.0;
    double track_loss = 0.02; // per frame
    double sigma_u_px = 0.3; // true measurement noise
    double sigma_v_px = 0.3;
    double sigma_d_px = 0.15;
    double patch_sigma_d_px = 0.05; // disparity spread inside a 3x3 patch of a good feature
    double mismatch_fraction = 0.12; // tracks whose disparity locks onto a wrong match
    double mismatch_min_px = 0.6;
    double mismatch_max_px = 2.0;
    double gross_fraction = 0.04; // one-off gross disparity errors per observation
    double gross_min_px = 1.0;
    double gross_max_px = 3.0;
    double phantom_fraction = 0.1; // corners on depth discontinuities
    double image_noise_grey = 1.5; // rendered images: standard deviation of the pixel noise
    std::string texture_dir = "/usr/share/doc/opencv-doc/examples/data";

    bool valid(std::string* why) const;
};

// Reads a TOML world description (keys as in SimParams, all optional); false with the key or line at fault.
bool load_sim_params(const std::string& path, SimParams* out, std::string* why);

struct Wall {
    Eigen::Vector2d a;
    Eigen::Vector2d b;
    int texture = 0;
};

class SlamSim {
public:
    bool build(const SimParams& params, std::string* why);

    int frames() const { return static_cast<int>(truth_.size()); }
    double dt_s() const { return 1.0 / params_.rate_hz; }
    int64_t t_ns(int k) const;
    const Vec3& true_pose(int k) const { return truth_[static_cast<std::size_t>(k)]; }
    // Measured (V, omega) driving frame k-1 to frame k (k >= 1).
    const OdometrySample& odometry(int k) const { return odometry_[static_cast<std::size_t>(k)]; }
    const std::vector<StereoFeature>& features(int k) const { return features_[static_cast<std::size_t>(k)]; }
    // The camera the filter should assume (the simulated one; level, pinhole).
    StereoCamera camera() const;
    const SimParams& params() const { return params_; }
    const std::vector<Wall>& walls() const { return walls_; }

    // True depth (camera z, m) of the wall seen at left pixel (u, v) of frame k; -1 for floor or ceiling.
    double true_depth_m(int k, double u_px, double v_px) const;
    // Renders the rectified grey pair seen at frame k.
    void render(int k, cv::Mat* left, cv::Mat* right) const;
    // Renders the rectangle `rect` of the left image at frame k into *out.
    void render_left(int k, const cv::Rect& rect, cv::Mat* out) const;
    // The pixels of frame k as loop-closure windows.
    class Windows final : public ImageWindows {
    public:
        Windows(const SlamSim& sim, int k) : sim_(sim), k_(k) { }
        bool window(float u_px, float v_px, int size, cv::Mat* out) override;

    private:
        const SlamSim& sim_;
        int k_;
    };

private:
    void render_view(const Vec3& pose, double lateral_m, const cv::Rect& rect, cv::Mat* out) const;
    // Nearest wall hit of the horizontal ray from p along dir (unit): distance and wall coordinate.
    bool cast(
        const Eigen::Vector2d& p, const Eigen::Vector2d& dir, int skip_wall, double* t, int* wall, double* s) const;

    SimParams params_;
    double f_px_ = 0;
    std::vector<Wall> walls_;
    std::vector<std::vector<cv::Mat>> textures_; // each with its pyramid
    std::vector<Vec3> truth_;
    std::vector<OdometrySample> odometry_;
    std::vector<std::vector<StereoFeature>> features_;
};

} // namespace ocellus::slam::sim
