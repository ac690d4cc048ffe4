#pragma once
// Pure-rotation self-calibration of a camera on an active head, after Batista, Dias, Araujo and
// Almeida, "The ISR Multi-Degrees-of-Freedom Active Vision Robot Head", section 3.
//
// A camera that only rotates about its centre of projection maps image i to image j through
// x_j ~ K R_ji K^-1 x_i (eqs. 4-5): the 3D points are not needed. Given feature tracks across images
// and the rotations (from the head's encoders, or unknown), calibrate_rotation() minimises the eq. (8)
// cost: the sum of squared pixel distances between each tracked point and the point predicted by
// transferring the track's first observation through the rotation model, over fx, fy, cx, cy and one
// radial distortion coefficient k1 (OpenCV's model, x_d = x_u (1 + k1 r_u^2) on normalised
// coordinates), by Levenberg-Marquardt with central-difference Jacobians. The initial K comes from the
// linear method of Hartley ("Self-calibration from multiple views with a rotating camera", ECCV 1994):
// inter-image homographies H_ij = K R_ij K^-1 (det 1) leave the dual image of the absolute conic
// C = K K^T unchanged, H C H^T = C, which is linear in C; K follows by a Cholesky-like factorisation
// (skew dropped). With rotations_known false the rotations are estimated jointly with K (image 0 fixed
// at the identity; initial rotations R_ij = K^-1 H_ij K chained over a spanning tree of image pairs),
// so a hand-held rotation set can be calibrated. A second LM pass drops observations whose residual is
// beyond outlier_sigma robust standard deviations (KLT mismatches).
//
// check_parallax() is the section 3.3 pure-rotation test done numerically instead of with the
// paper's acrylic sheet: if the centre of projection translates by t during the rotation, a point at
// depth Z moves off its rotation-predicted position by ~ f |t| / Z along the line towards the epipole
// (eqs. 6-7), while with pure rotation the residual is isotropic noise. The translation is modelled as
// the OCA degree of freedom sees it: the centre of projection sits d ahead of the rotation centre on
// the optical axis, C_i = R_i (0, 0, d), so each image's translation from a track's first image (and
// the direction a point moves in) follows from the rotations alone. Each track is one small least
// squares problem over all its observations: its ray (2 unknowns) and its parallax s = d / Z (1
// unknown, the image motion per unit s being known per observation). The statistic of s after the ray
// is fitted is N(0, sigma^2) under pure rotation, and so is the same statistic with every motion
// direction turned by 90 degrees, in which parallax moves no point; their mean squares over the tracks
// (ms_along, ms_across) agree under pure rotation, and with parallax the first is larger by the
// depth-dependent parallax (a depth-independent part is absorbed by K, hence the need for depth
// variation). Using every observation, not only a track's two ends, is what separates a 5 mm offset
// from noise. The flag is a one-sided test on log(F), F = ms_along / ms_across (F(n, n) under pure
// rotation, n tracks). A lateral offset is seen only through its component along these
// directions. adjust_optical_centre() is the OCA loop on the parallax score.
//
// Limits: one distortion coefficient (k1) as in the paper; no skew; the encoder-to-camera rotation
// (hand-eye) is assumed identity in the known-rotation mode; tracks must be short enough that KLT drift
// stays below the noise; the parallax test needs depth variation in the scene (a single plane at any
// depth is a homography and shows no parallax in the unknown-rotation mode).
// Errors follow the algorithms/ convention: bool with a message in *why.

#include <Eigen/Geometry>
#include <opencv2/core/matx.hpp>
#include <opencv2/core/types.hpp>

#include <functional>
#include <string>
#include <vector>

namespace ocellus::calib {

struct Intrinsics {
    double fx_px = 0;
    double fy_px = 0;
    double cx_px = 0;
    double cy_px = 0;
    double k1 = 0; // radial, on normalised coordinates (OpenCV's first distortion coefficient)
    bool valid(std::string* why) const;
    cv::Matx33d K() const;
};

// Pixel <-> normalised undistorted coordinates under `in`.
cv::Point2d normalise_undistort(const Intrinsics& in, cv::Point2d px);
cv::Point2d distort_project(const Intrinsics& in, cv::Point2d xy_normalised);

struct TrackObservation {
    int image = 0;
    cv::Point2d px; // distorted pixel position as tracked
};

struct PointTrack {
    std::vector<TrackObservation> obs; // ascending image index, at most one per image
};

// Tracks across `images` images taken by one rotating camera. q_world_from_camera has one entry per
// image when the rotations are known (the camera's orientation in a fixed frame) and is empty
// otherwise.
struct RotationSet {
    int image_width = 0;
    int image_height = 0;
    int images = 0;
    std::vector<PointTrack> tracks;
    std::vector<Eigen::Quaterniond> q_world_from_camera;
    bool valid(std::string* why) const;
};

// Homography of image j from image i (x_j ~ H_j_from_i x_i), estimated from the tracks they share.
struct PairHomography {
    int i = 0;
    int j = 0;
    cv::Matx33d H_j_from_i = cv::Matx33d::eye();
    int points = 0;
};

// Homographies of every image pair with at least min_points common tracks (RANSAC, then a least-squares
// refit on the inliers), from the tracks that lie within central_fraction of the half-diagonal of the
// image centre in both images (where the unknown radial distortion bends the homography least; a pair
// with fewer central tracks than min_points uses all its tracks).
std::vector<PairHomography> pair_homographies(
    const RotationSet& set, int min_points, double ransac_px, double central_fraction = 1.0);

// Hartley's linear method. Needs at least two homographies of rotations about different axes.
bool hartley_linear(
    const std::vector<PairHomography>& hs, int image_width, int image_height, Intrinsics* out, std::string* why);

// Rotations of all images relative to image 0 from the homographies, R_ji = K^-1 H_ji K projected onto
// SO(3), chained over a maximum spanning tree of the image pairs (by shared points).
bool chain_rotations(int images, const std::vector<PairHomography>& hs, const Intrinsics& in,
    std::vector<Eigen::Quaterniond>* q_world_from_camera, std::string* why);

struct RotationCalibParams {
    bool rotations_known = true; // false: estimate them jointly with K
    bool estimate_k1 = true;
    int min_pair_points = 12; // common tracks for a homography in the initialisation
    double ransac_px = 3.0;
    double init_central_fraction = 0.7; // tracks used for the initial homographies, see pair_homographies()
    int max_iterations = 100;
    double outlier_sigma = 4.0; // second pass drops residuals beyond this many robust sigmas; 0: no pass
    double tolerance = 1e-10; // relative cost decrease that ends the LM
    bool valid(std::string* why) const;
};

struct RotationCalibResult {
    Intrinsics initial; // Hartley's linear estimate
    Intrinsics K;
    std::vector<Eigen::Quaterniond> q_world_from_camera; // the rotations used (estimated or given)
    double rms_px = 0; // eq. (8) over the kept observations, sqrt(E / n), per point as OpenCV reports it
    int observations = 0; // pair observations (track, image) in the cost
    int outliers = 0; // dropped by the second pass
    int iterations = 0;
};

bool calibrate_rotation(
    const RotationSet& set, const RotationCalibParams& params, RotationCalibResult* out, std::string* why);

// The eq. (8) residuals (predicted minus tracked, pixels) of every non-first observation of every track.
std::vector<cv::Point2d> rotation_residuals(
    const RotationSet& set, const Intrinsics& in, const std::vector<Eigen::Quaterniond>& q_world_from_camera);

struct ParallaxParams {
    int min_tracks = 12; // tracks that span enough rotation to see parallax
    double z_threshold = 5.0; // flag when log(F) exceeds this many standard deviations
    double min_parallax_px = 0.1; // and the estimated parallax rms is at least this
    bool valid(std::string* why) const;
};

struct ParallaxResult {
    double ms_along_px2 = 0; // mean square, over the tracks, of the parallax statistic
    double ms_across_px2 = 0; // and of the same across the parallax directions
    double log_f = 0; // log(ms_along / ms_across)
    double z = 0; // log_f in standard deviations under pure rotation
    double parallax_rms_px = 0; // sqrt(max(0, ms_along - ms_across))
    int pairs = 0; // observations used, each against its track's first
    int points = 0; // tracks used
    int outliers = 0; // tracks left out as tracking failures (a residual beyond 6 robust sigmas)
    bool flag = false; // the centre of projection translates: not a pure rotation
};

bool check_parallax(const RotationSet& set, const Intrinsics& in,
    const std::vector<Eigen::Quaterniond>& q_world_from_camera, const ParallaxParams& params, ParallaxResult* out,
    std::string* why);

// Optical-centre adjustment (section 3.3): the lens position x0 at which the centre of projection is
// on the rotation axis. The score ms_along - ms_across of the parallax check estimates the variance of
// the parallax over the tracks, d^2 Var(1/Z) with d = x - x0: a parabola in the lens position with its
// vertex at x0 (a signed estimate of d is not available: its depth-independent part is what the
// calibration absorbs into the focal length). The search measures the score at the start and one probe
// step either side of it, fits a parabola through every sample by least squares weighted by their
// standard errors, moves to its vertex (at most two probe steps beyond what was measured, within the
// range) and measures again, until the vertex moves less than tolerance_mm or max_sweeps are spent.
// While the curvature is not significant it goes downhill (the slope at 2 standard errors), or, with
// parallax but no clear trend, on past the least-parallax sample; a score that shows no parallax
// anywhere (no depth variation in the scene, or a probe step too small) is refused.
struct OcaSample {
    double position_mm = 0; // set by the search
    double score_px2 = 0; // ms_along - ms_across
    double score_se_px2 = 0; // its standard error
    double z = 0; // the parallax check's statistic and flag, for the report
    bool flag = false;
};
OcaSample oca_sample(const ParallaxResult& parallax);
// Moves the lens to position_mm, sweeps and checks: false with a reason.
using OcaMeasure = std::function<bool(double position_mm, OcaSample* out, std::string* why)>;

struct OcaSearchParams {
    double lo_mm = 0; // the lens joint's range
    double hi_mm = 0;
    double start_mm = 0; // where the lens is
    double probe_mm = 8; // the first samples lie this far either side of the start
    double tolerance_mm = 0.5;
    int max_sweeps = 7; // measurements in all
    double min_curvature_z = 4; // the parabola's curvature must exceed its standard error this many times
    bool valid(std::string* why) const;
};

struct OcaSearchResult {
    double position_mm = 0; // the last vertex (clamped to the range)
    double curvature_px2_per_mm2 = 0;
    double curvature_z = 0; // curvature over its standard error
    bool converged = false; // the vertex moved less than the tolerance and lies in the range
    bool beyond_range = false; // the vertex lies outside the range; position_mm is the nearer end
    std::vector<OcaSample> samples; // in the order measured
};
bool adjust_optical_centre(
    const OcaMeasure& measure, const OcaSearchParams& params, OcaSearchResult* out, std::string* why);

} // namespace ocellus::calib
