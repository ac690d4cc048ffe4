#pragma once
// Extended Kalman filter SLAM with 3D point landmarks observed by a stereo camera on a planar robot, after
// Herath, Kodagoda, Dissanayake, "Simultaneous Localisation and Mapping: A Stereo Vision Based Approach"
// (IROS 2006), section II. The state is the robot pose [x, y, phi] (rear-axle centre, world frame, phi from
// the world x axis) followed by N landmarks [x, y, z]. The process model is eq. (1)-(2): the pose is
// driven by wheel odometry (V, omega) over a step dT, landmarks are static; the odometry noise (sigma of V
// and of omega) enters through the input Jacobian. The observation is eq. (3): the landmark in the robot
// frame, z = [a, b, z_i] with a, b the landmark's offset rotated by -phi. A stereo measurement (u, v, d)
// becomes a point in the camera frame (X = (u - cx) B / d, Y = (v - cy) B / d, Z = f B / d), its covariance
// the diag(sigma_u^2, sigma_v^2, sigma_d^2) propagated through the Jacobian of that map (eq. 5), then both
// are moved into the robot frame through the camera mounting. A new landmark is initialised with its
// full cross-covariances (eq. 4: P_ll = G_x P_rr G_x^T + G_z R G_z^T, P_lx = G_x P_rx).
// Updates use the Joseph form (I - K H) P (I - K H)^T + K R K^T, evaluated without forming I - K H:
// with G = P H^T and S = H P H^T + R it equals P - K G^T - (G - K S) K^T, of which only the lower triangle
// is computed (one triangular product of inner size 2m for m measurement rows) and mirrored, so P stays
// exactly symmetric; the cost is O(n^2 m) for a state of size n.
// Two update policies: innovation gating with a chi-square bound and one batch update (the paper's
// SLAM3D_batch), and the feature validation of section IV.B (update_validated, see there).
// Limits: one camera, pinhole, equal fx and fy after rectification; Eigen's products may use heap blocks
// for large sizes (the state and covariance themselves are sized once in configure()).

#include <Eigen/Core>

#include <cstdint>
#include <random>
#include <string>
#include <vector>

namespace ocellus::slam {

using Vec3 = Eigen::Vector3d;
using Mat3 = Eigen::Matrix3d;

// A rectified stereo pair mounted on the robot.
struct StereoCamera {
    double f_px = 160.0; // focal length of the rectified pair (fx = fy)
    double cx_px = 159.5;
    double cy_px = 119.5;
    double baseline_m = 0.088;
    // Camera (x right, y down, z forward) in the robot frame (x forward, y left, z up): p_robot =
    // R_robot_from_cam p_cam + t_robot_cam_m. The default looks forward, level, 0.3 m ahead of the axle and
    // 0.5 m above the floor.
    Mat3 R_robot_from_cam = (Mat3() << 0, 0, 1, -1, 0, 0, 0, -1, 0).finished();
    Vec3 t_robot_cam_m = Vec3(0.3, 0.0, 0.5);

    bool valid(std::string* why) const;
};

// The measurement noise of the stereo front end (eq. 5).
struct StereoNoise {
    double sigma_u_px = 1.0;
    double sigma_v_px = 1.0;
    double sigma_d_px = 0.5;

    bool valid(std::string* why) const;
};

// Camera-frame point of a stereo measurement and its Jacobian d(X, Y, Z)/d(u, v, d).
Vec3 point_from_uvd(const StereoCamera& cam, double u_px, double v_px, double d_px, Mat3* J_point_uvd = nullptr);
// Projects a camera-frame point (Z > 0) to (u, v, d).
Vec3 uvd_from_point(const StereoCamera& cam, const Vec3& p_cam);
// The robot-frame point and its covariance (eq. 5 moved through the mounting) of one measurement.
void robot_point(const StereoCamera& cam, const StereoNoise& noise, double u_px, double v_px, double d_px,
    Vec3* p_robot_m, Mat3* R_robot_m2);

// Eq. (3) and its Jacobians: the landmark `l` seen from pose `pose` = [x, y, phi], in the robot frame.
Vec3 observe(const Vec3& pose, const Vec3& l, Mat3* H_pose = nullptr, Mat3* H_landmark = nullptr);
// The inverse: the world landmark of robot-frame point z seen from `pose`, with G_x = dl/dpose, G_z = dl/dz.
Vec3 landmark_from(const Vec3& pose, const Vec3& z, Mat3* G_pose = nullptr, Mat3* G_z = nullptr);
// Eq. (1): the pose after driving at v_mps, omega_radps for dt_s, with F = df/dpose, W = df/d(v, omega).
Vec3 motion(const Vec3& pose, double v_mps, double omega_radps, double dt_s, Mat3* F = nullptr,
    Eigen::Matrix<double, 3, 2>* W = nullptr);

double wrap_angle(double a_rad);

struct EkfSlamParams {
    int max_landmarks = 400;
    int max_observations = 64; // per update; more are ignored (the front end keeps fewer features)
    double sigma_v_mps = 0.02; // odometry noise: standard deviation of V in each step
    double sigma_omega_radps = 0.02; // and of omega
    double gate_chi2 = 7.815; // innovation gate of the batch update (chi-square, 3 dof, 95 %)
    double validation_gate_sigma = 0.8; // section IV.B: per-axis gate against the updated prior
    double validation_conform_fraction = 0.8; // t: the share of features that must conform
    // The chosen set must also pass the innovation gate of the prior (so validation is never looser than
    // the batch gate: a feature that only fits after a primary update that it pulled along is dropped).
    bool validation_also_gate = true;
    // First-estimates Jacobians (Huang, Mourikis, Roumeliotis, ICRA 2008): the observation Jacobian is
    // taken at each landmark's first estimate and the motion Jacobian from the two propagated poses, so
    // that the linearised filter keeps the unobservable directions (world position and heading) of the
    // true system and does not gain heading information it does not have. Off: the standard EKF.
    bool first_estimate_jacobians = true;
    uint32_t seed = 1; // of the random choice of primary features

    bool valid(std::string* why) const;
};

// One observation of a mapped landmark: the robot-frame point and its covariance.
struct LandmarkObservation {
    int landmark = 0;
    Vec3 z_robot_m = Vec3::Zero();
    Mat3 R_robot_m2 = Mat3::Identity();
};

class EkfSlam {
public:
    // Sizes the state and covariance for params.max_landmarks. False (with the reason) on bad parameters.
    bool configure(const EkfSlamParams& params, std::string* why);
    // Starts over at `pose` with covariance `P_pose` and no landmarks.
    void reset(const Vec3& pose, const Mat3& P_pose);

    // Eq. (1)-(2) with the odometry noise of the parameters.
    void predict(double v_mps, double omega_radps, double dt_s);
    // Eq. (4): adds a landmark from a robot-frame point. Returns its index, -1 when the map is full.
    int add_landmark(const Vec3& z_robot_m, const Mat3& R_robot_m2);
    // Eq. (4) into the slot of landmark `slot`: the landmark there is marginalised out (its rows and columns
    // of the covariance dropped) and the new one takes its index. Returns `slot`, -1 when there is none.
    int replace_landmark(int slot, const Vec3& z_robot_m, const Mat3& R_robot_m2);

    // Innovation nu = z - h(x) and its covariance S = H P H^T + R of one observation.
    void innovation(const LandmarkObservation& o, Vec3* nu, Mat3* S) const;
    // Gates every observation with the chi-square bound, then one batch update with those inside.
    // accepted[i] (optional, size n) tells which were used. Returns how many were used.
    int update_gated(const LandmarkObservation* obs, int n, uint8_t* accepted = nullptr);
    // Batch update with all observations, no gate.
    void update(const LandmarkObservation* obs, int n);
    // Section IV.B: in random order, each observation makes a primary update (on a copy of the mean, the
    // covariance only where the test needs it); the other observations' innovations against that updated
    // prior must lie within validation_gate_sigma on every axis. The first set in which at least
    // validation_conform_fraction conform is taken; when no set does, the largest. The chosen set then
    // makes one batch update from the original prior (its members also gated against the prior when
    // validation_also_gate). accepted[i] (optional, size n) tells which were used.
    int update_validated(const LandmarkObservation* obs, int n, uint8_t* accepted = nullptr);

    int num_landmarks() const { return n_landmarks_; }
    int state_size() const { return 3 + 3 * n_landmarks_; }
    Vec3 pose() const { return x_.head<3>(); }
    Mat3 pose_covariance() const { return P_.topLeftCorner<3, 3>(); }
    Vec3 landmark(int i) const { return x_.segment<3>(3 + 3 * i); }
    Mat3 landmark_covariance(int i) const { return P_.block<3, 3>(3 + 3 * i, 3 + 3 * i); }
    // The active part of the state and covariance (for tests and the map output).
    Eigen::Ref<const Eigen::VectorXd> state() const { return x_.head(state_size()); }
    Eigen::Ref<const Eigen::MatrixXd> covariance() const { return P_.topLeftCorner(state_size(), state_size()); }
    const EkfSlamParams& params() const { return params_; }

private:
    // The observation's innovation and covariance with the (6-column) Jacobian blocks.
    void linearise(const Eigen::VectorXd& x, const LandmarkObservation& o, Vec3* nu, Mat3* Hp, Mat3* Hl) const;
    // G = P H^T (n x 3) of one observation from its Jacobian blocks.
    void gain_columns(int landmark, const Mat3& Hp, const Mat3& Hl, Eigen::Ref<Eigen::MatrixXd> G) const;
    void joseph_update(const LandmarkObservation* const* obs, int n);
    // Eq. (4) at state index idx (inside the active state), replacing what was there.
    void place_landmark(int idx, const Vec3& z_robot_m, const Mat3& R_robot_m2);

    EkfSlamParams params_;
    int n_landmarks_ = 0;
    Eigen::VectorXd x_;
    Eigen::MatrixXd P_;
    Eigen::VectorXd first_; // each landmark's estimate when it was added (first-estimates Jacobians)
    Vec3 propagated_ = Vec3::Zero(); // the pose after the last predict(), before any update
    // Work space, sized in configure().
    Eigen::VectorXd x_primary_;
    Eigen::MatrixXd G_; // P H^T of the primary (validation)
    Eigen::MatrixXd Gb_; // P H^T of a batch
    Eigen::MatrixXd Kb_;
    Eigen::MatrixXd Ab_; // [K, G - K S]
    Eigen::MatrixXd Bb_; // [G, K]
    Eigen::MatrixXd Sb_;
    Eigen::VectorXd nub_;
    std::vector<const LandmarkObservation*> chosen_;
    std::vector<const LandmarkObservation*> best_;
    std::vector<int> order_;
    std::vector<uint8_t> conform_;
    std::vector<uint8_t> best_flags_;
    std::vector<Mat3> Hp_all_;
    std::vector<Mat3> Hl_all_;
    std::mt19937 rng_;
};

} // namespace ocellus::slam
