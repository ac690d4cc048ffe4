// The stereo EKF SLAM filter: analytic Jacobians against central differences, the covariance kept
// symmetric and positive definite through many Joseph-form updates, the feature validation of section IV.B
// rejecting injected gross mismatches that innovation gating lets through, and the loop-closure test of
// section V (unique KLT match accepted, ambiguous or dissimilar hypotheses refused).

#include "slam/ekf_slam.h"
#include "slam/stereo_slam.h"

#include <Eigen/Eigenvalues>
#include <doctest/doctest.h>
#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>

#include <algorithm>
#include <cmath>
#include <functional>
#include <random>
#include <string>
#include <vector>

using namespace ocellus::slam;

namespace {

constexpr double kStep = 1e-6;

// Central-difference Jacobian of f: R^n -> R^3 at x.
template <int N>
Eigen::Matrix<double, 3, N> numeric(
    const std::function<Vec3(const Eigen::Matrix<double, N, 1>&)>& f, const Eigen::Matrix<double, N, 1>& x)
{
    Eigen::Matrix<double, 3, N> J;
    for (int i = 0; i < N; ++i) {
        Eigen::Matrix<double, N, 1> a = x;
        Eigen::Matrix<double, N, 1> b = x;
        a(i) += kStep;
        b(i) -= kStep;
        Vec3 d = f(a) - f(b);
        d(2) = d(2); // no angle in the outputs compared here except motion (handled by small steps)
        J.col(i) = d / (2 * kStep);
    }
    return J;
}

double max_abs(const Eigen::MatrixXd& m)
{
    return m.cwiseAbs().maxCoeff();
}

struct Pose3 {
    double x, y, phi;
};

} // namespace

TEST_CASE("analytic Jacobians match numeric ones")
{
    const Pose3 poses[] = {{0, 0, 0}, {1.5, -2.0, 0.7}, {-3.0, 4.0, -2.9}, {0.2, 0.1, 3.1}};
    const Vec3 points[] = {{3, 1, 0.5}, {-1, 2, 1.8}, {0.5, -4, 0.1}};
    for (const Pose3& ps : poses) {
        const Vec3 pose(ps.x, ps.y, ps.phi);
        for (const Vec3& l : points) {
            CAPTURE(pose.transpose());
            CAPTURE(l.transpose());
            Mat3 Hp;
            Mat3 Hl;
            observe(pose, l, &Hp, &Hl);
            CHECK(max_abs(Hp - numeric<3>([&](const Vec3& p) { return observe(p, l); }, pose)) < 1e-6);
            CHECK(max_abs(Hl - numeric<3>([&](const Vec3& q) { return observe(pose, q); }, l)) < 1e-6);
            Mat3 Gx;
            Mat3 Gz;
            const Vec3 z = observe(pose, l);
            const Vec3 back = landmark_from(pose, z, &Gx, &Gz);
            CHECK(max_abs(back - l) < 1e-12);
            CHECK(max_abs(Gx - numeric<3>([&](const Vec3& p) { return landmark_from(p, z); }, pose)) < 1e-6);
            CHECK(max_abs(Gz - numeric<3>([&](const Vec3& q) { return landmark_from(pose, q); }, z)) < 1e-6);
        }
        Mat3 F;
        Eigen::Matrix<double, 3, 2> W;
        motion(pose, 0.4, 0.3, 0.2, &F, &W);
        // Away from the +-pi wrap the angle output is smooth.
        const Vec3 safe(pose.x(), pose.y(), std::clamp(pose.z(), -2.5, 2.5));
        motion(safe, 0.4, 0.3, 0.2, &F, &W);
        CHECK(max_abs(F - numeric<3>([&](const Vec3& p) { return motion(p, 0.4, 0.3, 0.2); }, safe)) < 1e-6);
        CHECK(max_abs(W -
                  numeric<2>([&](const Eigen::Vector2d& u) { return motion(safe, u(0), u(1), 0.2); },
                      Eigen::Vector2d(0.4, 0.3))) < 1e-6);
    }
    StereoCamera cam;
    const Vec3 uvds[] = {{100, 80, 5}, {250, 200, 1.5}, {160, 120, 20}};
    for (const Vec3& uvd : uvds) {
        Mat3 J;
        const Vec3 p = point_from_uvd(cam, uvd(0), uvd(1), uvd(2), &J);
        CHECK(
            max_abs(J - numeric<3>([&](const Vec3& q) { return point_from_uvd(cam, q(0), q(1), q(2)); }, uvd)) < 1e-5);
        CHECK(max_abs(uvd_from_point(cam, p) - uvd) < 1e-9);
    }
}

TEST_CASE("eq. 5 covariance grows with depth squared")
{
    StereoCamera cam;
    StereoNoise noise;
    Vec3 z_near;
    Vec3 z_far;
    Mat3 R_near;
    Mat3 R_far;
    robot_point(cam, noise, cam.cx_px, cam.cy_px, 8.0, &z_near, &R_near);
    robot_point(cam, noise, cam.cx_px, cam.cy_px, 4.0, &z_far, &R_far);
    // Forward (robot x) is the camera's depth: sigma_Z = Z^2 sigma_d / (f B), so 4x the variance... 16x.
    CHECK(std::sqrt(R_far(0, 0) / R_near(0, 0)) == doctest::Approx(4.0).epsilon(1e-9));
    CHECK(z_far(0) - cam.t_robot_cam_m(0) == doctest::Approx(2 * (z_near(0) - cam.t_robot_cam_m(0))));
}

namespace {

struct World {
    std::vector<Vec3> landmarks;
};

World random_world(std::mt19937& rng, int n)
{
    std::uniform_real_distribution<double> ux(-5, 5);
    std::uniform_real_distribution<double> uz(0.2, 2.0);
    World w;
    for (int i = 0; i < n; ++i) {
        w.landmarks.emplace_back(ux(rng), ux(rng), uz(rng));
    }
    return w;
}

// A noisy robot-frame observation of landmark l from the true pose, with its model covariance.
LandmarkObservation observation_of(const Vec3& pose, const Vec3& l, int index, double sigma, std::mt19937& rng)
{
    std::normal_distribution<double> n(0, sigma);
    LandmarkObservation o;
    o.landmark = index;
    o.z_robot_m = observe(pose, l) + Vec3(n(rng), n(rng), n(rng));
    o.R_robot_m2 = Mat3::Identity() * sigma * sigma;
    return o;
}

// Maps the world's first n landmarks from `truth` (the filter's start pose) with noise `sigma`.
void map_all(EkfSlam& ekf, const Vec3& truth, const World& w, int n, double sigma, std::mt19937& rng)
{
    for (int i = 0; i < n; ++i) {
        const LandmarkObservation o = observation_of(truth, w.landmarks[i], i, sigma, rng);
        REQUIRE(ekf.add_landmark(o.z_robot_m, o.R_robot_m2) == i);
    }
}

// Configures `ekf` for max_landmarks, starts it at the origin (pose covariance 1e-4 I) and maps the
// world's first n landmarks from there with noise `sigma`.
void start_mapped(EkfSlam& ekf, int max_landmarks, const World& w, int n, double sigma, std::mt19937& rng)
{
    EkfSlamParams p;
    p.max_landmarks = max_landmarks;
    std::string why;
    REQUIRE_MESSAGE(ekf.configure(p, &why), why);
    ekf.reset(Vec3::Zero(), Mat3::Identity() * 1e-4);
    map_all(ekf, Vec3::Zero(), w, n, sigma, rng);
}

// One step of a drive at 0.3 m/s for 0.1 s with a yaw rate of `omega`: truth and filter move, and *obs gets
// every `stride`-th of the n landmarks (starting at step % stride) as seen from the new truth.
void drive_step(EkfSlam& ekf, Vec3* truth, double omega, const World& w, int n, int step, int stride, double sigma,
    std::mt19937& rng, std::vector<LandmarkObservation>* obs)
{
    constexpr double kV = 0.3;
    constexpr double kDt = 0.1;
    *truth = motion(*truth, kV, omega, kDt);
    ekf.predict(kV, omega, kDt);
    obs->clear();
    for (int i = step % stride; i < n; i += stride) {
        obs->push_back(observation_of(*truth, w.landmarks[i], i, sigma, rng));
    }
}

// n points 2 to 4 m ahead of a robot at the origin, up to 1 m to either side, 0.2 to 1.2 m above the floor.
std::vector<Vec3> points_ahead(std::mt19937& rng, int n)
{
    std::uniform_real_distribution<double> depth(2.0, 4.0);
    std::uniform_real_distribution<double> side(-1.0, 1.0);
    std::uniform_real_distribution<double> up(0.2, 1.2);
    std::vector<Vec3> points;
    for (int i = 0; i < n; ++i) {
        const double x = depth(rng);
        const double y = side(rng);
        points.emplace_back(x, y, up(rng));
    }
    return points;
}

// The front end's feature of robot-frame point p from the origin: `noise` on the pixel, half of it on the
// disparity, plus d_offset_px (a wrong match).
StereoFeature feature_of(const StereoCamera& cam, const Vec3& p, int64_t id, double d_offset_px,
    std::normal_distribution<double>& noise, std::mt19937& rng)
{
    const Vec3 uvd = uvd_from_point(cam, cam.R_robot_from_cam.transpose() * (p - cam.t_robot_cam_m));
    StereoFeature f;
    f.track_id = id;
    f.u_px = static_cast<float>(uvd.x() + noise(rng));
    f.v_px = static_cast<float>(uvd.y() + noise(rng));
    f.d_px = static_cast<float>(uvd.z() + 0.5 * noise(rng) + d_offset_px);
    f.depth_std_m = 0.01F;
    return f;
}

bool symmetric_pd(const Eigen::MatrixXd& P)
{
    if (!(P - P.transpose()).isZero(0.0)) {
        return false;
    }
    Eigen::SelfAdjointEigenSolver<Eigen::MatrixXd> es(P, Eigen::EigenvaluesOnly);
    return es.eigenvalues().minCoeff() > 0;
}

} // namespace

TEST_CASE("covariance stays symmetric and positive definite through many updates")
{
    for (const bool validated : {false, true}) {
        CAPTURE(validated);
        std::mt19937 rng(7);
        const World w = random_world(rng, 30);
        constexpr double kSigma = 0.05;
        EkfSlam ekf;
        start_mapped(ekf, 50, w, 30, kSigma, rng);
        Vec3 truth(0, 0, 0);
        REQUIRE(symmetric_pd(ekf.covariance()));
        std::vector<LandmarkObservation> obs;
        for (int step = 0; step < 120; ++step) {
            drive_step(ekf, &truth, 0.2 * std::sin(step * 0.05), w, 30, step, 4, kSigma, rng, &obs);
            if (validated) {
                ekf.update_validated(obs.data(), static_cast<int>(obs.size()));
            } else {
                ekf.update_gated(obs.data(), static_cast<int>(obs.size()));
            }
        }
        CHECK(symmetric_pd(ekf.covariance()));
        const Vec3 e = ekf.pose() - truth;
        CHECK(e.head<2>().norm() < 0.1);
    }
}

TEST_CASE("first-estimates Jacobians: the filter gains no heading information it cannot have")
{
    // The world heading of robot and map together is unobservable: no observation of landmarks mapped
    // from the start can make the heading more certain than the start was. The standard EKF, linearising
    // at estimates that move with each update, does gain such information (the inconsistency of Huang,
    // Mourikis, Roumeliotis 2008); with first-estimates Jacobians it does not.
    constexpr double kStartSigmaPhi = 0.02;
    double min_ratio[2] = {0, 0};
    for (const bool fej : {false, true}) {
        CAPTURE(fej);
        std::mt19937 rng(11);
        const World w = random_world(rng, 30);
        EkfSlamParams p;
        p.max_landmarks = 50;
        p.first_estimate_jacobians = fej;
        EkfSlam ekf;
        std::string why;
        REQUIRE_MESSAGE(ekf.configure(p, &why), why);
        Vec3 truth(0, 0, 0);
        ekf.reset(truth, Vec3(1e-4, 1e-4, kStartSigmaPhi * kStartSigmaPhi).asDiagonal());
        constexpr double kSigma = 0.05;
        map_all(ekf, truth, w, 30, kSigma, rng);
        double min_var = ekf.pose_covariance()(2, 2);
        std::vector<LandmarkObservation> obs;
        for (int step = 0; step < 200; ++step) {
            drive_step(ekf, &truth, 0.3 * std::sin(step * 0.05), w, 30, step, 3, kSigma, rng, &obs);
            ekf.update(obs.data(), static_cast<int>(obs.size()));
            min_var = std::min(min_var, ekf.pose_covariance()(2, 2));
        }
        min_ratio[fej ? 1 : 0] = std::sqrt(min_var) / kStartSigmaPhi;
        CHECK(symmetric_pd(ekf.covariance()));
    }
    MESSAGE("least heading sigma over the start's: standard " << min_ratio[0] << ", first estimates " << min_ratio[1]);
    CHECK(min_ratio[1] > 0.99);
    CHECK(min_ratio[0] < 0.98); // 0.91 on x86-64, 0.95 on arm64 (floating-point differences)
}

TEST_CASE("feature validation rejects gross mismatches that the innovation gate accepts")
{
    std::mt19937 rng(11);
    const World w = random_world(rng, 20);
    EkfSlamParams p;
    p.max_landmarks = 30;
    p.seed = 5;
    EkfSlam gated;
    EkfSlam validated;
    std::string why;
    p.sigma_v_mps = 0.3;
    p.sigma_omega_radps = 0.05;
    REQUIRE(gated.configure(p, &why));
    REQUIRE(validated.configure(p, &why));
    const Vec3 pose0(0, 0, 0);
    for (EkfSlam* e : {&gated, &validated}) {
        // Landmarks mapped (2 cm) from a well-known pose, then the pose made uncertain (0.3 m along x,
        // 0.05 rad) by a prediction standing still, so the ordinary gate is wide.
        e->reset(pose0, Mat3::Identity() * 1e-8);
        for (int i = 0; i < 20; ++i) {
            const Vec3 z = observe(pose0, w.landmarks[i]);
            e->add_landmark(z, Mat3::Identity() * 4e-4);
        }
        e->predict(0.0, 0.0, 1.0);
    }
    // The truth is off the prior; observations are accurate (1 cm) except three gross ones that are
    // displaced by 0.4 m along the robot's x, where the pose is uncertain: well inside the ordinary gate of
    // the prior (they pass for displacements from 0.15 to at least 0.7 m), far outside the updated prior's.
    const Vec3 truth(0.25, 0.0, 0.04);
    std::vector<LandmarkObservation> obs;
    for (int i = 0; i < 20; ++i) {
        obs.push_back(observation_of(truth, w.landmarks[i], i, 0.01, rng));
        obs.back().R_robot_m2 = Mat3::Identity() * 1e-4;
    }
    const int gross[] = {3, 9, 14};
    for (int g : gross) {
        obs[g].z_robot_m += Vec3(0.4, 0.0, 0.0);
    }
    std::vector<uint8_t> acc_g(obs.size());
    std::vector<uint8_t> acc_v(obs.size());
    const int used_g = gated.update_gated(obs.data(), static_cast<int>(obs.size()), acc_g.data());
    const int used_v = validated.update_validated(obs.data(), static_cast<int>(obs.size()), acc_v.data());
    int gross_in_gate = 0;
    for (int g : gross) {
        gross_in_gate += acc_g[g];
        CHECK(acc_v[g] == 0);
    }
    CHECK(gross_in_gate == 3); // the ordinary gate lets them through
    CHECK(used_v >= 15);
    CHECK(used_g > used_v);
    const double err_g = (gated.pose() - truth).head<2>().norm();
    const double err_v = (validated.pose() - truth).head<2>().norm();
    CHECK(err_v < 0.03);
    CHECK(err_v < err_g);
}

namespace {

// A textured test image; loop-closure patches are cut from it.
cv::Mat texture_image(uint32_t seed)
{
    cv::Mat img(240, 320, CV_8UC1);
    cv::RNG r(seed);
    r.fill(img, cv::RNG::UNIFORM, 0, 255);
    cv::GaussianBlur(img, img, cv::Size(7, 7), 1.5);
    return img;
}

StereoSlamParams loop_params()
{
    StereoSlamParams p;
    p.ekf.max_landmarks = 20;
    p.ekf.max_observations = 16;
    p.init_frames = 1;
    p.loop.enabled = true;
    p.loop.min_unseen_frames = 3;
    return p;
}

StereoFeature feature_at(const StereoCamera& cam, const Vec3& pose, const Vec3& l, int64_t id)
{
    const Vec3 z = observe(pose, l);
    const Vec3 p_cam = cam.R_robot_from_cam.transpose() * (z - cam.t_robot_cam_m);
    const Vec3 uvd = uvd_from_point(cam, p_cam);
    StereoFeature f;
    f.track_id = id;
    f.u_px = static_cast<float>(uvd(0));
    f.v_px = static_cast<float>(uvd(1));
    f.d_px = static_cast<float>(uvd(2));
    f.depth_std_m = 0.01f;
    return f;
}

} // namespace

TEST_CASE("map management: a track locked onto a wrong match is retired, the others are kept")
{
    // A standing robot sees 20 points 2 to 4 m ahead; from frame 5 on, track 0's disparity is 1 px too
    // large (the matcher locked onto a wrong match), so its landmark's observations stop conforming.
    constexpr int kPoints = 20;
    constexpr int kFrames = 30;
    for (const int retire_after : {3, 0}) {
        CAPTURE(retire_after);
        StereoSlamParams p;
        p.method = SlamMethod::Validated;
        p.init_frames = 1;
        p.ekf.max_landmarks = 50;
        p.retire_min_observations = retire_after;
        StereoSlam slam;
        std::string why;
        REQUIRE_MESSAGE(slam.configure(p, &why), why);
        slam.reset(Vec3::Zero(), Vec3(1e-4, 1e-4, 1e-6).asDiagonal());
        std::mt19937 rng(3);
        const std::vector<Vec3> points = points_ahead(rng, kPoints);
        std::normal_distribution<double> noise(0.0, 0.1);
        int last_observed = 0;
        for (int k = 0; k < kFrames; ++k) {
            std::vector<StereoFeature> features;
            for (int i = 0; i < kPoints; ++i) {
                features.push_back(feature_of(p.camera, points[i], i, i == 0 && k >= 5 ? 1.0 : 0.0, noise, rng));
            }
            slam.predict(0.0, 0.0, 0.1);
            last_observed = slam.update(features.data(), kPoints, nullptr).observed;
        }
        REQUIRE(slam.ekf().num_landmarks() == kPoints);
        if (retire_after > 0) {
            CHECK(slam.retired(0));
            CHECK(slam.retired_landmarks() == 1);
            CHECK(last_observed == kPoints - 1);
        } else {
            CHECK_FALSE(slam.retired(0));
            CHECK(slam.retired_landmarks() == 0);
            CHECK(last_observed == kPoints);
        }
        CHECK(slam.ekf().pose().head<2>().norm() < 0.05);
    }
}

TEST_CASE("a full map: replace_landmark marginalises the old landmark and initialises the new one by eq. 4")
{
    std::mt19937 rng(11);
    const World w = random_world(rng, 6);
    constexpr double kSigma = 0.05;
    EkfSlam ekf;
    start_mapped(ekf, 6, w, 6, kSigma, rng);
    Vec3 truth(0, 0, 0);
    std::vector<LandmarkObservation> obs;
    for (int step = 0; step < 10; ++step) {
        drive_step(ekf, &truth, 0.1, w, 6, step, 1, kSigma, rng, &obs);
        ekf.update(obs.data(), static_cast<int>(obs.size()));
    }
    const Vec3 z(2.0, 0.5, 1.0);
    const Mat3 R = Mat3::Identity() * 0.01;
    CHECK(ekf.add_landmark(z, R) == -1);
    CHECK(ekf.replace_landmark(6, z, R) == -1);
    CHECK(ekf.replace_landmark(-1, z, R) == -1);
    const Eigen::MatrixXd before = ekf.covariance();
    const Eigen::VectorXd x_before = ekf.state();
    constexpr int kSlot = 2;
    REQUIRE(ekf.replace_landmark(kSlot, z, R) == kSlot);
    Mat3 Gx;
    Mat3 Gz;
    const Vec3 l = landmark_from(ekf.pose(), z, &Gx, &Gz);
    CHECK((ekf.landmark(kSlot) - l).norm() < 1e-12);
    const Eigen::MatrixXd& P = ekf.covariance();
    constexpr int kIdx = 3 + 3 * kSlot;
    const int n = ekf.state_size();
    for (int j = 0; j < n; j += 3) {
        CAPTURE(j);
        if (j == kIdx) {
            const Mat3 Pll = Gx * before.topLeftCorner<3, 3>() * Gx.transpose() + Gz * R * Gz.transpose();
            CHECK(max_abs(P.block<3, 3>(kIdx, kIdx) - Pll) < 1e-12);
            continue;
        }
        // The cross-covariances are those of a landmark first seen now: the old one's are gone.
        CHECK(max_abs(P.block<3, 3>(kIdx, j) - Gx * before.block<3, 3>(0, j)) < 1e-12);
        for (int i = 0; i < n; i += 3) {
            if (i != kIdx) {
                CHECK(P.block<3, 3>(i, j) == before.block<3, 3>(i, j));
            }
        }
        if (j != kIdx) {
            CHECK(ekf.state().segment<3>(j) == x_before.segment<3>(j));
        }
    }
    CHECK(symmetric_pd(P));
}

TEST_CASE("map management: a full map recycles unseen landmarks, never one a live track holds")
{
    // A standing robot sees 10 points (tracks 0..9) for 10 frames, then 15 others (tracks 100..114), with
    // room for 12 landmarks: two of the new points find a free slot, the others wait until the first ten
    // have been unseen for recycle_unseen_frames.
    constexpr int kFirst = 10;
    constexpr int kSecond = 15;
    constexpr int kFrames = 60;
    constexpr int kRecycleAfter = 20;
    for (const int recycle : {kRecycleAfter, 0}) {
        CAPTURE(recycle);
        StereoSlamParams p;
        p.method = SlamMethod::Validated;
        p.init_frames = 1;
        p.ekf.max_landmarks = 12;
        p.recycle_unseen_frames = recycle;
        StereoSlam slam;
        std::string why;
        REQUIRE_MESSAGE(slam.configure(p, &why), why);
        slam.reset(Vec3::Zero(), Vec3(1e-4, 1e-4, 1e-6).asDiagonal());
        std::mt19937 rng(5);
        const std::vector<Vec3> points = points_ahead(rng, kFirst + kSecond);
        std::normal_distribution<double> noise(0.0, 0.1);
        int recycled = 0;
        int first_recycle_frame = -1;
        SlamStepStats last;
        for (int k = 0; k < kFrames; ++k) {
            std::vector<StereoFeature> features;
            const int begin = k < kFirst ? 0 : kFirst;
            const int end = k < kFirst ? kFirst : kFirst + kSecond;
            for (int i = begin; i < end; ++i) {
                features.push_back(feature_of(p.camera, points[i], i < kFirst ? i : 100 + i - kFirst, 0.0, noise, rng));
            }
            slam.predict(0.0, 0.0, 0.1);
            last = slam.update(features.data(), static_cast<int>(features.size()), nullptr);
            if (last.recycled > 0 && first_recycle_frame < 0) {
                first_recycle_frame = k;
            }
            recycled += last.recycled;
        }
        REQUIRE(slam.ekf().num_landmarks() == 12);
        CHECK(slam.recycled_landmarks() == recycled);
        if (recycle > 0) {
            CHECK(recycled == kFirst);
            // Last seen at frame kFirst - 1 (the filter counts frames from 1).
            CHECK(first_recycle_frame == kFirst - 1 + kRecycleAfter);
            CHECK(last.observed == 12);
            CHECK(last.used == 12);
        } else {
            CHECK(recycled == 0);
            CHECK(last.observed == 2);
        }
        CHECK(slam.ekf().pose().head<2>().norm() < 0.05);
        CHECK(symmetric_pd(slam.ekf().covariance()));
    }
}

TEST_CASE("loop closure: a unique KLT match re-associates, dissimilar or ambiguous ones do not")
{
    const cv::Mat tex = texture_image(3);
    const cv::Mat other = texture_image(4);
    const Vec3 pose(0, 0, 0);
    const Vec3 l(3.0, 0.2, 0.6);
    struct Case {
        const char* name;
        const cv::Mat* second_view;
        double shift_px; // of the content between the views
        bool twin; // a second old landmark with the same patch near the first
        int expected_closures;
    };
    const Case cases[] = {
        {"same view", &tex, 0.0, false, 1},
        {"shifted by a pixel", &tex, 1.0, false, 1},
        {"different texture", &other, 0.0, false, 0},
        {"two hypotheses match", &tex, 0.0, true, 0},
    };
    for (const Case& c : cases) {
        CAPTURE(c.name);
        StereoSlam slam;
        std::string why;
        REQUIRE_MESSAGE(slam.configure(loop_params(), &why), why);
        slam.reset(pose, Mat3::Identity() * 1e-4);
        const StereoCamera& cam = slam.params().camera;
        MatWindows first(tex);
        StereoFeature f = feature_at(cam, pose, l, 1);
        slam.update(&f, 1, &first);
        REQUIRE(slam.ekf().num_landmarks() == 1);
        if (c.twin) {
            StereoFeature g = feature_at(cam, pose, l + Vec3(0, 0.05, 0.02), 2);
            g.u_px = f.u_px; // same image content: a repeated texture
            g.v_px = f.v_px;
            slam.update(&g, 1, &first);
            REQUIRE(slam.ekf().num_landmarks() == 2);
        }
        for (int i = 0; i < 5; ++i) {
            slam.update(nullptr, 0, nullptr); // time passes, the landmark becomes old
        }
        cv::Mat second;
        const cv::Mat shift = (cv::Mat_<double>(2, 3) << 1, 0, c.shift_px, 0, 1, 0);
        cv::warpAffine(*c.second_view, second, shift, c.second_view->size());
        MatWindows windows(second);
        StereoFeature again = feature_at(cam, pose, l, 10);
        again.u_px += static_cast<float>(c.shift_px);
        const int before = slam.ekf().num_landmarks();
        slam.update(&again, 1, &windows);
        CHECK(slam.loop_closures() == c.expected_closures);
        CHECK(slam.ekf().num_landmarks() == before + (c.expected_closures ? 0 : 1));
    }
}
