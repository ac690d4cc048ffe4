#include "head/kinematics.h"

#include <Eigen/Dense>

#include <algorithm>
#include <cmath>

namespace ocellus::head {

namespace {

constexpr double kMinRange_m = 0.05; // a fixation point closer than this to the eyes is refused

Eigen::Matrix3d rz(double a)
{
    return Eigen::AngleAxisd(a, Eigen::Vector3d::UnitZ()).toRotationMatrix();
}
Eigen::Matrix3d rx(double a)
{
    return Eigen::AngleAxisd(a, Eigen::Vector3d::UnitX()).toRotationMatrix();
}
// Elevation: positive looks up, i.e. a rotation about -y.
Eigen::Matrix3d elevation(double a)
{
    return Eigen::AngleAxisd(-a, Eigen::Vector3d::UnitY()).toRotationMatrix();
}

// Optical frame (x right, y down, z forward) in the eye's (x forward, y left, z up) frame.
Eigen::Matrix3d R_eye_from_optical()
{
    Eigen::Matrix3d R;
    R.col(0) = -Eigen::Vector3d::UnitY();
    R.col(1) = -Eigen::Vector3d::UnitZ();
    R.col(2) = Eigen::Vector3d::UnitX();
    return R;
}

struct NeckFrame {
    Eigen::Matrix3d R; // base from tilted neck
    Eigen::Vector3d t; // tilt axis point in base
};

NeckFrame neck(const HeadGeometry& g, const JointVector& q)
{
    const Eigen::Matrix3d R_swing = rz(q[index(Axis::NeckPan)]) * rx(q[index(Axis::NeckSwing)]);
    NeckFrame n;
    n.t = R_swing * Eigen::Vector3d(g.tilt_forward_m, 0.0, g.tilt_up_m);
    n.R = R_swing * elevation(q[index(Axis::NeckTilt)]);
    return n;
}

CameraPose eye(const HeadGeometry& g, const NeckFrame& n, double side_y_m, double pan, double tilt, double oca_m)
{
    const Eigen::Vector3d centre = n.t + n.R * Eigen::Vector3d(g.eye_forward_m, side_y_m, g.eye_up_m);
    const Eigen::Matrix3d R_base_from_eye = n.R * rz(pan) * elevation(tilt);
    CameraPose p;
    p.R_base_from_cam = R_base_from_eye * R_eye_from_optical();
    p.t_base_cam_m = centre + R_base_from_eye * Eigen::Vector3d(oca_m, 0.0, 0.0);
    return p;
}

// Normalised image coordinates of p in both cameras (4 residuals).
Eigen::Vector4d residual(const HeadGeometry& g, const JointVector& q, const Eigen::Vector3d& p)
{
    const HeadPoses h = forward_kinematics(g, q);
    const Eigen::Vector3d l = to_camera(h.left, p);
    const Eigen::Vector3d r = to_camera(h.right, p);
    return {l.x() / l.z(), l.y() / l.z(), r.x() / r.z(), r.y() / r.z()};
}

constexpr std::array<Axis, 4> kGazeAxes = {Axis::NeckPan, Axis::NeckTilt, Axis::LeftPan, Axis::RightPan};

} // namespace

double baseline_m(const HeadGeometry& geometry, const JointVector& q)
{
    const double b = q[index(Axis::Baseline)];
    return b > 0.0 ? b : geometry.default_baseline_m;
}

HeadPoses forward_kinematics(const HeadGeometry& geometry, const JointVector& q)
{
    const NeckFrame n = neck(geometry, q);
    const double half = 0.5 * baseline_m(geometry, q);
    HeadPoses h;
    h.left = eye(geometry, n, half, q[index(Axis::LeftPan)], q[index(Axis::LeftTilt)],
        q[index(Axis::LeftOca)] - geometry.left_oca_centred_m);
    h.right = eye(geometry, n, -half, q[index(Axis::RightPan)], q[index(Axis::RightTilt)],
        q[index(Axis::RightOca)] - geometry.right_oca_centred_m);
    return h;
}

Eigen::Vector3d to_camera(const CameraPose& pose, const Eigen::Vector3d& p_base_m)
{
    return pose.R_base_from_cam.transpose() * (p_base_m - pose.t_base_cam_m);
}

bool fixate(const HeadGeometry& g, const JointVector& q_now, const Eigen::Vector3d& p, JointVector* q_out,
    std::string* why, const FixateOptions& options)
{
    if (!p.allFinite()) {
        *why = "the fixation point is not finite";
        return false;
    }
    JointVector q = q_now;
    // Closed form for swing 0: the eyes' midpoint moves in the pan-rotated x-z plane.
    const double pan = std::atan2(p.y(), p.x());
    const Eigen::Vector3d in_pan = rz(-pan) * p;
    const double dx = in_pan.x() - g.tilt_forward_m;
    const double dz = in_pan.z() - g.tilt_up_m;
    const double range = std::hypot(dx, dz);
    if (range < std::abs(g.eye_up_m) + kMinRange_m) {
        *why = "the fixation point is too close to the neck tilt axis";
        return false;
    }
    // In the tilted frame the point's height is dz cos(t) - dx sin(t) = R cos(t + alpha); it must equal
    // eye_up_m (the eyes look horizontally in that frame).
    const double alpha = std::atan2(dx, dz);
    const double tilt = std::acos(std::clamp(g.eye_up_m / range, -1.0, 1.0)) - alpha;
    const double fwd = dx * std::cos(tilt) + dz * std::sin(tilt) - g.eye_forward_m;
    const double half = 0.5 * baseline_m(g, q);
    if (fwd < kMinRange_m) {
        *why = "the fixation point is behind or too close to the eyes";
        return false;
    }
    q[index(Axis::NeckPan)] = pan;
    q[index(Axis::NeckTilt)] = tilt;
    q[index(Axis::LeftPan)] = std::atan2(-half, fwd);
    q[index(Axis::RightPan)] = std::atan2(half, fwd);
    // Gauss-Newton on the residual (exact already for swing 0, zero eye tilt and zero OCA offset).
    for (int it = 0; it < options.max_iterations; ++it) {
        const Eigen::Vector4d r = residual(g, q, p);
        if (!r.allFinite()) {
            *why = "the fixation point is behind a camera";
            return false;
        }
        if (r.cwiseAbs().maxCoeff() < options.tolerance) {
            break;
        }
        Eigen::Matrix4d J;
        constexpr double kStep = 1e-7;
        for (int k = 0; k < 4; ++k) {
            JointVector qk = q;
            qk[index(kGazeAxes[static_cast<std::size_t>(k)])] += kStep;
            J.col(k) = (residual(g, qk, p) - r) / kStep;
        }
        const Eigen::Vector4d dq = J.completeOrthogonalDecomposition().solve(-r);
        if (!dq.allFinite()) {
            *why = "the fixation has no solution at this swing and eye tilt";
            return false;
        }
        for (int k = 0; k < 4; ++k) {
            q[index(kGazeAxes[static_cast<std::size_t>(k)])] += dq[k];
        }
    }
    const Eigen::Vector4d r = residual(g, q, p);
    if (!r.allFinite() || r.cwiseAbs().maxCoeff() > 1e-6) {
        *why = "the fixation did not converge";
        return false;
    }
    const HeadPoses h = forward_kinematics(g, q);
    if (to_camera(h.left, p).z() <= 0 || to_camera(h.right, p).z() <= 0) {
        *why = "the fixation point is behind a camera";
        return false;
    }
    *q_out = q;
    return true;
}

} // namespace ocellus::head
