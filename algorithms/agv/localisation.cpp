// Map, landmark position fixes and odometry fusion; see localisation.h.

#include "agv/localisation.h"

#include <array>
#include <cmath>

namespace ocellus::agv {

namespace {

constexpr double kNsPerS = 1e9;
constexpr double kMinOmega = 1e-9;
constexpr int kGaussNewtonIterations = 5;
constexpr double kMinDeterminant = 1e-9;
constexpr double kAxisTolerance = 1e-6;

bool fail(std::string* why, const std::string& msg)
{
    if (why) {
        *why = msg;
    }
    return false;
}

} // namespace

bool AgvMap::valid(std::string* why) const
{
    if (!design.valid(why)) {
        return false;
    }
    for (std::size_t i = 0; i < landmarks.size(); ++i) {
        if (landmarks[i].id < 0 || landmarks[i].id >= kLandmarkIds) {
            return fail(why, "map landmark " + std::to_string(i) + ": id must be within 0..15");
        }
        for (std::size_t j = 0; j < i; ++j) {
            if (landmarks[j].id == landmarks[i].id) {
                return fail(why, "map landmark id " + std::to_string(landmarks[i].id) + " appears twice");
            }
        }
    }
    for (std::size_t i = 0; i < lines.size(); ++i) {
        const cv::Vec2d d = lines[i].b_m - lines[i].a_m;
        if (std::abs(d[0]) > kAxisTolerance && std::abs(d[1]) > kAxisTolerance) {
            return fail(why, "map line " + std::to_string(i) + " is not parallel to the x or y axis");
        }
        if (!(lines[i].width_m > 0.0)) {
            return fail(why, "map line " + std::to_string(i) + ": width_m must be positive");
        }
    }
    return true;
}

const MapLandmark* AgvMap::find(int id) const
{
    for (const MapLandmark& l : landmarks) {
        if (l.id == id) {
            return &l;
        }
    }
    return nullptr;
}

bool pose_from_landmarks(std::span<const LandmarkFix> fixes, const AgvMap& map, Pose2D* pose, double* rms_m)
{
    // At most one fix per ID, so fixed arrays (no allocation per frame).
    std::array<cv::Vec2d, kLandmarkIds> L;
    std::array<double, kLandmarkIds> D{};
    std::array<double, kLandmarkIds> bearing{};
    std::size_t n = 0;
    for (const LandmarkFix& f : fixes) {
        const MapLandmark* m = map.find(f.id);
        if (m && f.range_m > 0.0 && n < L.size()) {
            L[n] = cv::Vec2d(m->position_m[0], m->position_m[1]);
            D[n] = f.range_m;
            bearing[n] = f.bearing_rad;
            ++n;
        }
    }
    if (n < 3) {
        return false;
    }
    // Linear least squares: 2 (L_i - L_0) . p = D_0^2 - D_i^2 + |L_i|^2 - |L_0|^2.
    double a11 = 0.0;
    double a12 = 0.0;
    double a22 = 0.0;
    double b1 = 0.0;
    double b2 = 0.0;
    for (std::size_t i = 1; i < n; ++i) {
        const cv::Vec2d r = 2.0 * (L[i] - L[0]);
        const double rhs = D[0] * D[0] - D[i] * D[i] + L[i].dot(L[i]) - L[0].dot(L[0]);
        a11 += r[0] * r[0];
        a12 += r[0] * r[1];
        a22 += r[1] * r[1];
        b1 += r[0] * rhs;
        b2 += r[1] * rhs;
    }
    double det = a11 * a22 - a12 * a12;
    if (std::abs(det) < kMinDeterminant) {
        return false; // collinear landmarks
    }
    cv::Vec2d p((a22 * b1 - a12 * b2) / det, (a11 * b2 - a12 * b1) / det);
    // Gauss-Newton on the ranges themselves.
    for (int it = 0; it < kGaussNewtonIterations; ++it) {
        double h11 = 0.0;
        double h12 = 0.0;
        double h22 = 0.0;
        double g1 = 0.0;
        double g2 = 0.0;
        for (std::size_t i = 0; i < n; ++i) {
            const cv::Vec2d d = p - L[i];
            const double r = std::max(1e-6, std::sqrt(d.dot(d)));
            const cv::Vec2d J = d / r;
            const double e = r - D[i];
            h11 += J[0] * J[0];
            h12 += J[0] * J[1];
            h22 += J[1] * J[1];
            g1 += J[0] * e;
            g2 += J[1] * e;
        }
        det = h11 * h22 - h12 * h12;
        if (std::abs(det) < kMinDeterminant) {
            break;
        }
        p -= cv::Vec2d((h22 * g1 - h12 * g2) / det, (h11 * g2 - h12 * g1) / det);
    }
    double ss = 0.0;
    double sc = 0.0;
    double ssum = 0.0;
    for (std::size_t i = 0; i < n; ++i) {
        const cv::Vec2d d = L[i] - p;
        const double e = std::sqrt(d.dot(d)) - D[i];
        ss += e * e;
        const double yaw = std::atan2(d[1], d[0]) - bearing[i];
        sc += std::cos(yaw);
        ssum += std::sin(yaw);
    }
    pose->x_m = p[0];
    pose->y_m = p[1];
    pose->yaw_rad = std::atan2(ssum, sc);
    if (rms_m) {
        *rms_m = std::sqrt(ss / static_cast<double>(n));
    }
    return true;
}

bool pose_from_landmark_and_yaw(const LandmarkFix& fix, const AgvMap& map, double yaw_rad, Pose2D* pose)
{
    const MapLandmark* m = map.find(fix.id);
    if (!m || !(fix.range_m > 0.0)) {
        return false;
    }
    const double a = yaw_rad + fix.bearing_rad;
    pose->x_m = m->position_m[0] - fix.range_m * std::cos(a);
    pose->y_m = m->position_m[1] - fix.range_m * std::sin(a);
    pose->yaw_rad = wrap_angle_rad(yaw_rad);
    return true;
}

bool PoseFilterParams::valid(std::string* why) const
{
    if (position_var_m2_per_m < 0.0 || yaw_var_rad2_per_rad < 0.0 || yaw_var_rad2_per_m < 0.0) {
        return fail(why, "pose filter variance growths must not be negative");
    }
    if (initial_position_sigma_m < 0.0 || initial_yaw_sigma_rad < 0.0) {
        return fail(why, "pose filter initial sigmas must not be negative");
    }
    if (!(gate_sigmas > 0.0) || !(heading_sigma_rad > 0.0) || !(heading_gate_rad > 0.0) || !(max_step_s > 0.0)) {
        return fail(why, "pose filter gate_sigmas, heading_sigma_rad, heading_gate_rad and max_step_s must be positive");
    }
    return true;
}

bool PoseFilter::configure(const PoseFilterParams& params, std::string* why)
{
    if (!params.valid(why)) {
        return false;
    }
    p_ = params;
    reset(Pose2D{}, 0);
    have_t_ = false;
    return true;
}

void PoseFilter::reset(const Pose2D& pose, int64_t t_ns)
{
    pose_ = pose;
    t_ns_ = t_ns;
    have_t_ = true;
    v_mps_ = 0.0;
    omega_radps_ = 0.0;
    var_pos_ = p_.initial_position_sigma_m * p_.initial_position_sigma_m;
    var_yaw_ = p_.initial_yaw_sigma_rad * p_.initial_yaw_sigma_rad;
    accepted_ = 0;
    rejected_ = 0;
}

void PoseFilter::predict(const OdometrySample& s)
{
    if (have_t_ && s.t_ns > t_ns_) {
        const double dt = static_cast<double>(s.t_ns - t_ns_) / kNsPerS;
        if (dt <= p_.max_step_s) {
            const double th = pose_.yaw_rad;
            const double dth = omega_radps_ * dt;
            const double ds = v_mps_ * dt;
            if (std::abs(omega_radps_) > kMinOmega) {
                const double r = v_mps_ / omega_radps_;
                pose_.x_m += r * (std::sin(th + dth) - std::sin(th));
                pose_.y_m -= r * (std::cos(th + dth) - std::cos(th));
            } else {
                pose_.x_m += ds * std::cos(th);
                pose_.y_m += ds * std::sin(th);
            }
            pose_.yaw_rad = wrap_angle_rad(th + dth);
            var_pos_ += p_.position_var_m2_per_m * std::abs(ds);
            var_yaw_ += p_.yaw_var_rad2_per_rad * std::abs(dth) + p_.yaw_var_rad2_per_m * std::abs(ds);
        }
    }
    if (!have_t_ || s.t_ns >= t_ns_) {
        t_ns_ = s.t_ns;
        have_t_ = true;
        v_mps_ = s.v_mps;
        omega_radps_ = s.omega_radps;
    }
}

bool PoseFilter::correct_position(const cv::Vec2d& z_m, double sigma_m)
{
    const cv::Vec2d innovation = z_m - cv::Vec2d(pose_.x_m, pose_.y_m);
    if (!(sigma_m > 0.0) || std::sqrt(innovation.dot(innovation)) >= p_.gate_sigmas * sigma_m) {
        ++rejected_;
        return false;
    }
    const double r = sigma_m * sigma_m;
    const double k = var_pos_ / (var_pos_ + r);
    pose_.x_m += k * innovation[0];
    pose_.y_m += k * innovation[1];
    var_pos_ *= (1.0 - k);
    ++accepted_;
    return true;
}

bool PoseFilter::correct_yaw(double z_rad)
{
    const double innovation = wrap_angle_rad(z_rad - pose_.yaw_rad);
    if (std::abs(innovation) >= p_.heading_gate_rad) {
        ++rejected_;
        return false;
    }
    const double r = p_.heading_sigma_rad * p_.heading_sigma_rad;
    const double k = var_yaw_ / (var_yaw_ + r);
    pose_.yaw_rad = wrap_angle_rad(pose_.yaw_rad + k * innovation);
    var_yaw_ *= (1.0 - k);
    ++accepted_;
    return true;
}

} // namespace ocellus::agv
