#pragma once
// Forward and inverse kinematics of the head of head_model.h (section 2.1 of Batista et al.: the neck
// pan and swing axes intersect, the tilt axis lies 8 cm ahead of and 14 cm above them, so the eyes
// translate when the neck pans or swings).
//
// Frames. Base: origin where the pan and swing axes cross, x forward, y left, z up. The chain is
// base -Rz(pan)-> -Rx(swing)-> translate (tilt_forward_m, 0, tilt_up_m) -> Ry(-tilt) (positive tilt
// looks up) -> translate (eye_forward_m, +-baseline/2, eye_up_m) to the left (+y) and right eye's
// rotation centre -> Rz(eye pan) (positive turns left) -> Ry(-eye tilt) -> translate (oca - oca_centred,
// 0, 0) along the optical axis to the centre of projection -> the camera's optical frame (x right, y
// down, z along the optical axis). The OCA joint value less the geometry's *_oca_centred_m (measured by
// the optical-centre adjustment) is the distance of the centre of projection ahead of the eye's rotation
// centre (0: pure rotation about it).
//
// Inverse (fixate): the neck pan, neck tilt and both eye pans that put a 3D point on both optical axes
// with the swing and eye tilts held. With swing 0 and zero eye tilt this has a closed form (pan from the
// point's bearing, tilt from a cosine equation that accounts for the offset axes, each eye pan from the
// point in the tilted neck frame); otherwise the closed form seeds a few Gauss-Newton steps on the two
// cameras' normalised image coordinates of the point (minimum-norm steps: with the eye tilts held the
// two vertical residuals are one constraint, so the Jacobian has rank 3). Limits: no kinematic calibration (the
// geometry is nominal), joint limits are not applied here (axis_control clamps).

#include "head/head_model.h"

#include <Eigen/Core>
#include <Eigen/Geometry>

#include <array>
#include <string>

namespace ocellus::head {

using JointVector = std::array<double, kAxisCount>; // joint positions in units, indexed by Axis

struct CameraPose {
    Eigen::Matrix3d R_base_from_cam = Eigen::Matrix3d::Identity();
    Eigen::Vector3d t_base_cam_m = Eigen::Vector3d::Zero(); // the centre of projection in the base frame
};

struct HeadPoses {
    CameraPose left;
    CameraPose right;
};

HeadPoses forward_kinematics(const HeadGeometry& geometry, const JointVector& q);

// Point in the camera's optical frame.
Eigen::Vector3d to_camera(const CameraPose& pose, const Eigen::Vector3d& p_base_m);

struct FixateOptions {
    int max_iterations = 10;
    double tolerance = 1e-10; // on the normalised image coordinates
};

// Writes neck_pan, neck_tilt, left_pan and right_pan of *q_out (other joints copied from q_now) so
// that p_base_m lies on both optical axes. False with a reason when the point is behind or too close to
// the eyes or the iteration does not converge.
bool fixate(const HeadGeometry& geometry, const JointVector& q_now, const Eigen::Vector3d& p_base_m, JointVector* q_out,
    std::string* why, const FixateOptions& options = {});

// The baseline in metres for q (the baseline joint when present, else the geometry's default). The
// forward kinematics uses q[Baseline] when it is positive.
double baseline_m(const HeadGeometry& geometry, const JointVector& q);

} // namespace ocellus::head
