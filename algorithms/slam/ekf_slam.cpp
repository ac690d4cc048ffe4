// EKF SLAM with stereo point landmarks; see ekf_slam.h for the model and the paper sections.

#include "slam/ekf_slam.h"

#include <Eigen/Cholesky>
#include <Eigen/LU>

#include <algorithm>
#include <cmath>
#include <numbers>

namespace ocellus::slam {

namespace {

constexpr int kPose = 3;
constexpr double kMinDisparityPx = 1e-6;

bool fail(std::string* why, const char* message)
{
    if (why) {
        *why = message;
    }
    return false;
}

} // namespace

bool StereoCamera::valid(std::string* why) const
{
    if (!(f_px > 0) || !(baseline_m > 0)) {
        return fail(why, "stereo camera: f_px and baseline_m must be > 0");
    }
    if (!std::isfinite(cx_px) || !std::isfinite(cy_px)) {
        return fail(why, "stereo camera: principal point not finite");
    }
    if (!R_robot_from_cam.allFinite() || std::abs(R_robot_from_cam.determinant() - 1.0) > 1e-6 ||
        !(R_robot_from_cam * R_robot_from_cam.transpose()).isApprox(Mat3::Identity(), 1e-6)) {
        return fail(why, "stereo camera: R_robot_from_cam is not a rotation");
    }
    if (!t_robot_cam_m.allFinite()) {
        return fail(why, "stereo camera: t_robot_cam_m not finite");
    }
    return true;
}

bool StereoNoise::valid(std::string* why) const
{
    if (!(sigma_u_px > 0) || !(sigma_v_px > 0) || !(sigma_d_px > 0)) {
        return fail(why, "stereo noise: sigma_u_px, sigma_v_px and sigma_d_px must be > 0");
    }
    return true;
}

bool EkfSlamParams::valid(std::string* why) const
{
    if (max_landmarks < 1 || max_landmarks > 4000) {
        return fail(why, "ekf: max_landmarks must be 1..4000");
    }
    if (max_observations < 1 || max_observations > 512) {
        return fail(why, "ekf: max_observations must be 1..512");
    }
    if (!(sigma_v_mps > 0) || !(sigma_omega_radps > 0)) {
        return fail(why, "ekf: sigma_v_mps and sigma_omega_radps must be > 0");
    }
    if (!(gate_chi2 > 0) || !(validation_gate_sigma > 0)) {
        return fail(why, "ekf: gate_chi2 and validation_gate_sigma must be > 0");
    }
    if (!(validation_conform_fraction > 0) || validation_conform_fraction > 1) {
        return fail(why, "ekf: validation_conform_fraction must be in (0, 1]");
    }
    return true;
}

double wrap_angle(double a_rad)
{
    return std::remainder(a_rad, 2.0 * std::numbers::pi);
}

Vec3 point_from_uvd(const StereoCamera& cam, double u_px, double v_px, double d_px, Mat3* J_point_uvd)
{
    const double d = std::max(d_px, kMinDisparityPx);
    const double k = cam.baseline_m / d;
    const double du = u_px - cam.cx_px;
    const double dv = v_px - cam.cy_px;
    if (J_point_uvd) {
        *J_point_uvd << k, 0, -du * k / d, 0, k, -dv * k / d, 0, 0, -cam.f_px * k / d;
    }
    return Vec3(du * k, dv * k, cam.f_px * k);
}

Vec3 uvd_from_point(const StereoCamera& cam, const Vec3& p_cam)
{
    const double inv_z = 1.0 / p_cam.z();
    return Vec3(cam.cx_px + cam.f_px * p_cam.x() * inv_z, cam.cy_px + cam.f_px * p_cam.y() * inv_z,
        cam.f_px * cam.baseline_m * inv_z);
}

void robot_point(const StereoCamera& cam, const StereoNoise& noise, double u_px, double v_px, double d_px,
    Vec3* p_robot_m, Mat3* R_robot_m2)
{
    Mat3 J;
    const Vec3 p_cam = point_from_uvd(cam, u_px, v_px, d_px, &J);
    const Vec3 sigma2(
        noise.sigma_u_px * noise.sigma_u_px, noise.sigma_v_px * noise.sigma_v_px, noise.sigma_d_px * noise.sigma_d_px);
    const Mat3 R_cam = J * sigma2.asDiagonal() * J.transpose(); // eq. (5)
    *p_robot_m = cam.R_robot_from_cam * p_cam + cam.t_robot_cam_m;
    *R_robot_m2 = cam.R_robot_from_cam * R_cam * cam.R_robot_from_cam.transpose();
}

Vec3 observe(const Vec3& pose, const Vec3& l, Mat3* H_pose, Mat3* H_landmark)
{
    const double c = std::cos(pose.z());
    const double s = std::sin(pose.z());
    const double dx = l.x() - pose.x();
    const double dy = l.y() - pose.y();
    const double a = c * dx + s * dy;
    const double b = -s * dx + c * dy;
    if (H_pose) {
        *H_pose << -c, -s, b, s, -c, -a, 0, 0, 0;
    }
    if (H_landmark) {
        *H_landmark << c, s, 0, -s, c, 0, 0, 0, 1;
    }
    return Vec3(a, b, l.z());
}

Vec3 landmark_from(const Vec3& pose, const Vec3& z, Mat3* G_pose, Mat3* G_z)
{
    const double c = std::cos(pose.z());
    const double s = std::sin(pose.z());
    if (G_pose) {
        *G_pose << 1, 0, -s * z.x() - c * z.y(), 0, 1, c * z.x() - s * z.y(), 0, 0, 0;
    }
    if (G_z) {
        *G_z << c, -s, 0, s, c, 0, 0, 0, 1;
    }
    return Vec3(pose.x() + c * z.x() - s * z.y(), pose.y() + s * z.x() + c * z.y(), z.z());
}

Vec3 motion(const Vec3& pose, double v_mps, double omega_radps, double dt_s, Mat3* F, Eigen::Matrix<double, 3, 2>* W)
{
    const double c = std::cos(pose.z());
    const double s = std::sin(pose.z());
    if (F) {
        *F << 1, 0, -dt_s * v_mps * s, 0, 1, dt_s * v_mps * c, 0, 0, 1;
    }
    if (W) {
        *W << dt_s * c, 0, dt_s * s, 0, 0, dt_s;
    }
    return Vec3(pose.x() + dt_s * v_mps * c, pose.y() + dt_s * v_mps * s, wrap_angle(pose.z() + dt_s * omega_radps));
}

bool EkfSlam::configure(const EkfSlamParams& params, std::string* why)
{
    if (!params.valid(why)) {
        return false;
    }
    params_ = params;
    const int n = kPose + 3 * params.max_landmarks;
    const int m = 3 * params.max_observations;
    x_.setZero(n);
    P_.setZero(n, n);
    first_.setZero(n);
    x_primary_.setZero(n);
    G_.setZero(n, 3);
    Gb_.setZero(n, m);
    Kb_.setZero(n, m);
    Ab_.setZero(n, 2 * Eigen::Index {m});
    Bb_.setZero(n, 2 * Eigen::Index {m});
    Sb_.setZero(m, m);
    nub_.setZero(m);
    chosen_.reserve(static_cast<std::size_t>(params.max_observations));
    best_.reserve(static_cast<std::size_t>(params.max_observations));
    order_.reserve(static_cast<std::size_t>(params.max_observations));
    conform_.resize(static_cast<std::size_t>(params.max_observations));
    best_flags_.resize(static_cast<std::size_t>(params.max_observations));
    Hp_all_.resize(static_cast<std::size_t>(params.max_observations));
    Hl_all_.resize(static_cast<std::size_t>(params.max_observations));
    rng_.seed(params.seed);
    n_landmarks_ = 0;
    return true;
}

void EkfSlam::reset(const Vec3& pose, const Mat3& P_pose)
{
    n_landmarks_ = 0;
    x_.setZero();
    P_.setZero();
    x_.head<3>() = pose;
    propagated_ = pose;
    P_.topLeftCorner<3, 3>() = 0.5 * (P_pose + P_pose.transpose());
    rng_.seed(params_.seed);
}

void EkfSlam::predict(double v_mps, double omega_radps, double dt_s)
{
    Mat3 F;
    Eigen::Matrix<double, 3, 2> W;
    x_.head<3>() = motion(x_.head<3>(), v_mps, omega_radps, dt_s, &F, &W);
    if (params_.first_estimate_jacobians) {
        // From the previous propagated pose to this one (the update between them included); without an
        // update in between it is the Jacobian above.
        F(0, 2) = -(x_(1) - propagated_.y());
        F(1, 2) = x_(0) - propagated_.x();
    }
    propagated_ = x_.head<3>();
    const Eigen::Vector2d q(
        params_.sigma_v_mps * params_.sigma_v_mps, params_.sigma_omega_radps * params_.sigma_omega_radps);
    const int n = state_size();
    const Mat3 Prr = P_.topLeftCorner<3, 3>();
    P_.topLeftCorner<3, 3>() = F * Prr * F.transpose() + W * q.asDiagonal() * W.transpose();
    if (n > kPose) {
        const int nl = n - kPose;
        P_.block(0, kPose, 3, nl) = F * P_.block(0, kPose, 3, nl);
        P_.block(kPose, 0, nl, 3) = P_.block(0, kPose, 3, nl).transpose();
    }
}

int EkfSlam::add_landmark(const Vec3& z_robot_m, const Mat3& R_robot_m2)
{
    if (n_landmarks_ >= params_.max_landmarks) {
        return -1;
    }
    const int idx = state_size();
    ++n_landmarks_;
    place_landmark(idx, z_robot_m, R_robot_m2);
    return n_landmarks_ - 1;
}

int EkfSlam::replace_landmark(int slot, const Vec3& z_robot_m, const Mat3& R_robot_m2)
{
    if (slot < 0 || slot >= n_landmarks_) {
        return -1;
    }
    place_landmark(kPose + 3 * slot, z_robot_m, R_robot_m2);
    return slot;
}

void EkfSlam::place_landmark(int idx, const Vec3& z_robot_m, const Mat3& R_robot_m2)
{
    const int n = state_size();
    // Marginalises whatever the slot held: a Gaussian's marginal drops the rows and columns.
    P_.block(idx, 0, 3, n).setZero();
    P_.block(0, idx, n, 3).setZero();
    Mat3 Gx;
    Mat3 Gz;
    x_.segment<3>(idx) = landmark_from(x_.head<3>(), z_robot_m, &Gx, &Gz);
    first_.segment<3>(idx) = x_.segment<3>(idx);
    // eq. (4) and the cross-covariances with the whole state.
    P_.block(idx, 0, 3, n) = Gx * P_.block(0, 0, 3, n);
    P_.block(0, idx, n, 3) = P_.block(idx, 0, 3, n).transpose();
    const Mat3 Pll = Gx * P_.topLeftCorner<3, 3>() * Gx.transpose() + Gz * R_robot_m2 * Gz.transpose();
    P_.block<3, 3>(idx, idx) = 0.5 * (Pll + Pll.transpose());
}

void EkfSlam::linearise(const Eigen::VectorXd& x, const LandmarkObservation& o, Vec3* nu, Mat3* Hp, Mat3* Hl) const
{
    const int li = kPose + 3 * o.landmark;
    const bool fej = params_.first_estimate_jacobians;
    const Vec3 h = observe(x.head<3>(), x.segment<3>(li), fej ? nullptr : Hp, fej ? nullptr : Hl);
    if (fej) {
        (void)observe(x.head<3>(), first_.segment<3>(li), Hp, Hl);
    }
    *nu = o.z_robot_m - h;
}

void EkfSlam::gain_columns(int landmark, const Mat3& Hp, const Mat3& Hl, Eigen::Ref<Eigen::MatrixXd> G) const
{
    const int n = state_size();
    const int li = kPose + 3 * landmark;
    G.noalias() = P_.block(0, 0, n, 3) * Hp.transpose();
    G.noalias() += P_.block(0, li, n, 3) * Hl.transpose();
}

void EkfSlam::innovation(const LandmarkObservation& o, Vec3* nu, Mat3* S) const
{
    Mat3 Hp;
    Mat3 Hl;
    linearise(x_, o, nu, &Hp, &Hl);
    const int li = kPose + 3 * o.landmark;
    const Mat3 Prl = P_.block<3, 3>(0, li);
    const Mat3 HPH = Hp * P_.topLeftCorner<3, 3>() * Hp.transpose() + Hp * Prl * Hl.transpose() +
        Hl * Prl.transpose() * Hp.transpose() + Hl * P_.block<3, 3>(li, li) * Hl.transpose();
    *S = HPH + o.R_robot_m2;
}

void EkfSlam::joseph_update(const LandmarkObservation* const* obs, int count)
{
    const int m_obs = std::min(count, params_.max_observations);
    if (m_obs <= 0) {
        return;
    }
    const int n = state_size();
    const int m = 3 * m_obs;
    auto G = Gb_.topLeftCorner(n, m);
    auto S = Sb_.topLeftCorner(m, m);
    auto nu = nub_.head(m);
    std::vector<Mat3>& Hp_all = Hp_all_;
    std::vector<Mat3>& Hl_all = Hl_all_;
    for (int j = 0; j < m_obs; ++j) {
        Vec3 nu_j;
        linearise(x_, *obs[j], &nu_j, &Hp_all[j], &Hl_all[j]);
        nu.segment<3>(3 * Eigen::Index {j}) = nu_j;
        gain_columns(obs[j]->landmark, Hp_all[j], Hl_all[j], G.middleCols(3 * Eigen::Index {j}, 3));
    }
    for (int i = 0; i < m_obs; ++i) {
        const int li = kPose + 3 * obs[i]->landmark;
        for (int j = 0; j < m_obs; ++j) {
            S.block<3, 3>(3 * Eigen::Index {i}, 3 * Eigen::Index {j}).noalias() =
                Hp_all[i] * G.block<3, 3>(0, 3 * Eigen::Index {j}) +
                Hl_all[i] * G.block<3, 3>(li, 3 * Eigen::Index {j});
        }
        S.block<3, 3>(3 * Eigen::Index {i}, 3 * Eigen::Index {i}) += obs[i]->R_robot_m2;
    }
    S = 0.5 * (S + S.transpose()).eval();
    const Eigen::LLT<Eigen::MatrixXd> llt(S);
    if (llt.info() != Eigen::Success) {
        return; // not positive definite: skip this update rather than corrupt the state
    }
    auto K = Kb_.topLeftCorner(n, m);
    K = llt.solve(G.transpose()).transpose();
    x_.head(n).noalias() += K * nu;
    x_(2) = wrap_angle(x_(2));
    // Joseph form: P - K G^T - (G - K S) K^T, lower triangle, mirrored.
    auto A = Ab_.topLeftCorner(n, 2 * m);
    auto B = Bb_.topLeftCorner(n, 2 * m);
    A.leftCols(m) = K;
    A.rightCols(m) = G;
    A.rightCols(m).noalias() -= K * S;
    B.leftCols(m) = G;
    B.rightCols(m) = K;
    auto P = P_.topLeftCorner(n, n);
    P.triangularView<Eigen::Lower>() -= A * B.transpose();
    P.triangularView<Eigen::StrictlyUpper>() = P.transpose();
}

void EkfSlam::update(const LandmarkObservation* obs, int n)
{
    chosen_.clear();
    for (int i = 0; i < n && i < params_.max_observations; ++i) {
        chosen_.push_back(&obs[i]);
    }
    joseph_update(chosen_.data(), static_cast<int>(chosen_.size()));
}

int EkfSlam::update_gated(const LandmarkObservation* obs, int n, uint8_t* accepted)
{
    chosen_.clear();
    for (int i = 0; i < n; ++i) {
        Vec3 nu;
        Mat3 S;
        innovation(obs[i], &nu, &S);
        const Eigen::LLT<Mat3> llt(S);
        const bool in = llt.info() == Eigen::Success && nu.dot(llt.solve(nu)) <= params_.gate_chi2 &&
            static_cast<int>(chosen_.size()) < params_.max_observations;
        if (in) {
            chosen_.push_back(&obs[i]);
        }
        if (accepted) {
            accepted[i] = in ? 1 : 0;
        }
    }
    joseph_update(chosen_.data(), static_cast<int>(chosen_.size()));
    return static_cast<int>(chosen_.size());
}

int EkfSlam::update_validated(const LandmarkObservation* obs, int count, uint8_t* accepted)
{
    const int n_obs = std::min(count, params_.max_observations);
    if (accepted) {
        std::fill(accepted, accepted + count, uint8_t {0});
    }
    if (n_obs <= 0) {
        return 0;
    }
    const int n = state_size();
    order_.clear();
    for (int i = 0; i < n_obs; ++i) {
        order_.push_back(i);
    }
    std::shuffle(order_.begin(), order_.end(), rng_);
    const int needed = static_cast<int>(std::ceil(params_.validation_conform_fraction * n_obs));
    const double gate2 = params_.validation_gate_sigma * params_.validation_gate_sigma;
    int best_count = 0;
    std::vector<uint8_t>& best_flags = best_flags_;
    std::fill(best_flags.begin(), best_flags.end(), uint8_t {0});
    auto G = G_.topLeftCorner(n, 3);
    for (const int p : order_) {
        const LandmarkObservation& op = obs[p];
        Vec3 nu_p;
        Mat3 Hp;
        Mat3 Hl;
        linearise(x_, op, &nu_p, &Hp, &Hl);
        gain_columns(op.landmark, Hp, Hl, G);
        const int lp = kPose + 3 * op.landmark;
        Mat3 S_p = Hp * G.topRows<3>() + Hl * G.block<3, 3>(lp, 0) + op.R_robot_m2;
        S_p = 0.5 * (S_p + S_p.transpose()).eval();
        const Eigen::LLT<Mat3> llt_p(S_p);
        if (llt_p.info() != Eigen::Success || nu_p.dot(llt_p.solve(nu_p)) > params_.gate_chi2) {
            continue; // a primary that fails the ordinary gate cannot vouch for the others
        }
        const Mat3 S_inv = llt_p.solve(Mat3::Identity());
        // Updated mean of the primary update; its covariance only enters through H_j K below.
        x_primary_.head(n) = x_.head(n);
        x_primary_.head(n).noalias() += G * (S_inv * nu_p);
        int conforming = 0;
        for (int j = 0; j < n_obs; ++j) {
            uint8_t ok = 1;
            if (j != p) {
                const LandmarkObservation& oj = obs[j];
                Vec3 nu_j;
                Mat3 Hpj;
                Mat3 Hlj;
                linearise(x_primary_, oj, &nu_j, &Hpj, &Hlj);
                const int lj = kPose + 3 * oj.landmark;
                const Mat3 Prl = P_.block<3, 3>(0, lj);
                const Mat3 HPH = Hpj * P_.topLeftCorner<3, 3>() * Hpj.transpose() + Hpj * Prl * Hlj.transpose() +
                    Hlj * Prl.transpose() * Hpj.transpose() + Hlj * P_.block<3, 3>(lj, lj) * Hlj.transpose();
                // H_j K_p with K_p = G S_p^-1; the updated prior's H_j P+ H_j^T = H_j P H_j^T - H_j K S K^T H_j^T.
                const Mat3 HG = Hpj * G.topRows<3>() + Hlj * G.block<3, 3>(lj, 0);
                const Mat3 S_j = HPH - HG * S_inv * HG.transpose() + oj.R_robot_m2;
                for (int k = 0; k < 3 && ok; ++k) {
                    ok = S_j(k, k) > 0 && nu_j(k) * nu_j(k) <= gate2 * S_j(k, k);
                }
            }
            conform_[static_cast<std::size_t>(j)] = ok;
            conforming += ok;
        }
        if (conforming > best_count) {
            best_count = conforming;
            std::copy(conform_.begin(), conform_.begin() + n_obs, best_flags.begin());
        }
        if (conforming >= needed) {
            break;
        }
    }
    chosen_.clear();
    for (int j = 0; j < n_obs; ++j) {
        if (best_flags[static_cast<std::size_t>(j)] && params_.validation_also_gate) {
            Vec3 nu;
            Mat3 S;
            innovation(obs[j], &nu, &S);
            const Eigen::LLT<Mat3> llt(S);
            best_flags[static_cast<std::size_t>(j)] =
                llt.info() == Eigen::Success && nu.dot(llt.solve(nu)) <= params_.gate_chi2;
        }
        if (best_flags[static_cast<std::size_t>(j)]) {
            chosen_.push_back(&obs[j]);
            if (accepted) {
                accepted[j] = 1;
            }
        }
    }
    joseph_update(chosen_.data(), static_cast<int>(chosen_.size()));
    return static_cast<int>(chosen_.size());
}

} // namespace ocellus::slam
