#pragma once
// The map, absolute position fixes and their fusion with wheel odometry (Cucchiara et al., Secs. 3 and
// 3.2). Odometry integrates OdometrySample (v, omega) into a planar pose; stereo vision corrects it: the
// painted lines give the absolute yaw modulo 90 degrees (floor_lines.h), landmarks give the position. With
// three or more landmarks the position comes from their triangulated distances D1, D2, D3 by least-squares
// trilateration (and the yaw from their bearings); with one landmark the distance and bearing are
// combined with the yaw, as in the paper's path test. A correction is accepted only when its size is
// below the stereo error at the landmark's distance (`gate_sigmas` times the error model's sigma, Fig. 5),
// so that a wrong match or a bad disparity cannot pull the pose; an accepted one is blended in with a
// gain from the odometry's and the measurement's variances.
//
// Limits: a scalar variance for the position and one for the yaw (no full covariance); landmarks are
// matched by ID only.

#include "agv/geometry.h"
#include "agv/landmarks.h"
#include "core/types.h"

#include <span>
#include <string>
#include <vector>

namespace ocellus::agv {

struct MapLandmark {
    int id = 0;
    cv::Vec3d position_m; // centre of the pattern band in the map
    bool on_floor = false; // lies on the floor (else on a wall)
    double facing_yaw_rad = 0.0; // direction from the landmark towards its reader (its normal for a wall)
};

// A painted floor line of the map, parallel to the x or the y axis.
struct MapLine {
    cv::Vec2d a_m;
    cv::Vec2d b_m;
    double width_m = 0.05;
};

struct AgvMap {
    LandmarkDesign design;
    std::vector<MapLandmark> landmarks;
    std::vector<MapLine> lines;

    bool valid(std::string* why) const; // unique IDs within 0..15, axis-parallel lines
    const MapLandmark* find(int id) const;
};

struct LandmarkFix {
    int id = 0;
    double range_m = 0.0; // horizontal, vehicle origin to landmark
    double bearing_rad = 0.0; // vehicle frame
    double depth_m = 0.0; // camera depth, for the error model
};

// Position (and yaw) from three or more landmarks of the map; false when fewer are known or the geometry
// is degenerate. `rms_m` receives the range residual.
bool pose_from_landmarks(std::span<const LandmarkFix> fixes, const AgvMap& map, Pose2D* pose, double* rms_m);
// Position from one landmark and a known yaw.
bool pose_from_landmark_and_yaw(const LandmarkFix& fix, const AgvMap& map, double yaw_rad, Pose2D* pose);

struct PoseFilterParams {
    double position_var_m2_per_m = 1e-4; // odometry position variance growth per metre driven
    double yaw_var_rad2_per_rad = 4e-4; // odometry yaw variance growth per radian turned
    double yaw_var_rad2_per_m = 1e-5; // and per metre driven
    double gate_sigmas = 3.0; // a correction must be below this many stereo sigmas
    double heading_sigma_rad = 0.01; // of a line heading measurement
    double heading_gate_rad = 0.09; // a larger line heading correction is rejected (5 degrees)
    double max_step_s = 0.5; // longer gaps between odometry samples are not integrated
    double initial_position_sigma_m = 0.05; // uncertainty of the pose given to reset()
    double initial_yaw_sigma_rad = 0.02;

    bool valid(std::string* why) const;
};

class PoseFilter {
public:
    bool configure(const PoseFilterParams& params, std::string* why);
    void reset(const Pose2D& pose, int64_t t_ns);
    // Integrates one wheel odometry sample (the speeds hold from the previous sample's time).
    void predict(const OdometrySample& s);
    // Position measurement with its stereo sigma: accepted when |z - x| < gate_sigmas * sigma.
    bool correct_position(const cv::Vec2d& z_m, double sigma_m);
    bool correct_yaw(double z_rad); // accepted when within heading_gate_rad

    const Pose2D& pose() const { return pose_; }
    double position_var_m2() const { return var_pos_; }
    double yaw_var_rad2() const { return var_yaw_; }
    double speed_mps() const { return v_mps_; }
    int accepted() const { return accepted_; }
    int rejected() const { return rejected_; }

private:
    PoseFilterParams p_;
    Pose2D pose_;
    bool have_t_ = false;
    int64_t t_ns_ = 0;
    double v_mps_ = 0.0;
    double omega_radps_ = 0.0;
    double var_pos_ = 0.0;
    double var_yaw_ = 0.0;
    int accepted_ = 0;
    int rejected_ = 0;
};

} // namespace ocellus::agv
