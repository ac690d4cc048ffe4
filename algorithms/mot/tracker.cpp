// Boosted particle filters with embedded mean-shift, one per target; see tracker.h for the method and
// the paper sections it follows.

#include "mot/tracker.h"

#include <opencv2/imgproc.hpp>

#include <algorithm>
#include <cmath>
#include <limits>

namespace ocellus::mot {

namespace {

constexpr double kTwoPi = 6.283185307179586;
constexpr int kScaleCandidates = 3;
constexpr double kMinScale = 0.5;
constexpr double kMaxScale = 2.0;
constexpr int kMaxStepHalvings = 2;
constexpr double kMeanShiftStopPx = 0.5;
constexpr double kMinHomographyScale = 1e-12;

bool fail(std::string* why, const char* msg)
{
    if (why) {
        *why = msg;
    }
    return false;
}

// log N(d; 0, var I) in two dimensions for the offset (dx, dy).
double log_normal2(double dx, double dy, double var)
{
    return -(dx * dx + dy * dy) / (2.0 * var) - std::log(kTwoPi * var);
}

// Bhattacharyya coefficient of two axis-aligned Gaussians, summed over the two axes.
double gaussian_overlap(double m1x, double m1y, double v1x, double v1y, double m2x, double m2y, double v2x, double v2y)
{
    double db = 0;
    const double m1[2] = {m1x, m1y};
    const double m2[2] = {m2x, m2y};
    const double v1[2] = {v1x, v1y};
    const double v2[2] = {v2x, v2y};
    for (int k = 0; k < 2; ++k) {
        const double v = 0.5 * (v1[k] + v2[k]);
        const double d = m1[k] - m2[k];
        db += d * d / (8.0 * v) + 0.5 * std::log(v / std::sqrt(v1[k] * v2[k]));
    }
    return std::exp(-db);
}

// A detection's box, and its foot point (bottom centre) in the image.
Box2 detection_box(const Detection& d)
{
    Box2 b;
    b.half_w_px = 0.5 * d.width_px;
    b.half_h_px = 0.5 * d.height_px;
    b.cx_px = d.left_px + b.half_w_px;
    b.cy_px = d.top_px + b.half_h_px;
    return b;
}

cv::Point2d detection_foot(const Detection& d)
{
    return {d.left_px + 0.5 * d.width_px, d.top_px + d.height_px};
}

// The area two boxes share (0 when apart).
double intersection_area(const Box2& a, const Box2& b)
{
    const double w =
        std::min(a.cx_px + a.half_w_px, b.cx_px + b.half_w_px) - std::max(a.cx_px - a.half_w_px, b.cx_px - b.half_w_px);
    const double h =
        std::min(a.cy_px + a.half_h_px, b.cy_px + b.half_h_px) - std::max(a.cy_px - a.half_h_px, b.cy_px - b.half_h_px);
    return w > 0 && h > 0 ? w * h : 0.0;
}

} // namespace

bool TrackerParams::valid(std::string* why) const
{
    if (image_width < 8 || image_height < 8) {
        return fail(why, "image_width and image_height must be >= 8");
    }
    if (max_targets < 1 || max_detections < 1 || particles < 2) {
        return fail(why, "max_targets and max_detections must be >= 1, particles >= 2");
    }
    if (!colour.valid(why)) {
        return false;
    }
    if (!(lambda > 0) || !(dynamics_sigma > 0) || !(detection_sigma > 0) || !(meanshift_var > 0) || !(gate > 0) ||
        !(max_spread > 0)) {
        return fail(why, "lambda, dynamics_sigma, detection_sigma, meanshift_var, gate and max_spread must be > 0");
    }
    if (!(detection_likelihood_px >= 0) || !std::isfinite(detection_likelihood_px)) {
        return fail(why, "detection_likelihood_px must be >= 0 (0: off)");
    }
    if (!(damping >= 0 && damping <= 1)) {
        return fail(why, "damping must be in [0, 1]");
    }
    if (!(alpha_max >= 0 && alpha_max <= 1)) {
        return fail(why, "alpha_max must be in [0, 1]");
    }
    if (meanshift_iterations < 0 || !(scale_step >= 0 && scale_step < 0.5) ||
        !(scale_smoothing >= 0 && scale_smoothing <= 1)) {
        return fail(why, "meanshift_iterations >= 0, scale_step in [0, 0.5), scale_smoothing in [0, 1]");
    }
    if (!(meanshift_min_similarity >= 0 && meanshift_min_similarity <= 1) ||
        !(meanshift_max_occlusion >= 0 && meanshift_max_occlusion <= 1)) {
        return fail(why, "meanshift_min_similarity and meanshift_max_occlusion must be in [0, 1]");
    }
    if (max_missed_frames < 0 || max_occluded_frames < 0) {
        return fail(why, "max_missed_frames and max_occluded_frames must be >= 0");
    }
    if (!(occluded_min_fraction > 0 && occluded_min_fraction <= 1)) {
        return fail(why, "occluded_min_fraction must be in (0, 1]");
    }
    if (confirm_frames < 1) {
        return fail(why, "confirm_frames must be >= 1");
    }
    if (!(birth_max_iou >= 0 && birth_max_iou <= 1)) {
        return fail(why, "birth_max_iou must be in [0, 1]");
    }
    if (!(size_gain >= 0 && size_gain <= 1)) {
        return fail(why, "size_gain must be in [0, 1]");
    }
    if (!(std::abs(cv::determinant(H_ground_from_image)) > 1e-12)) {
        return fail(why, "H_ground_from_image is singular");
    }
    return true;
}

bool MultiTargetTracker::configure(const TrackerParams& params, std::string* why)
{
    configured_ = false;
    if (!params.valid(why)) {
        return false;
    }
    if (params.motion_compensation && !params.camera_motion.valid(why)) {
        return false;
    }
    p_ = params;
    H_ground_from_image_ = p_.H_ground_from_image;
    H_image_from_ground_ = p_.H_ground_from_image.inv();
    if (p_.motion_compensation) {
        if (!motion_.configure(p_.image_width, p_.image_height, p_.camera_motion, why)) {
            return false;
        }
        grey_.create(p_.image_height, p_.image_width, CV_8UC1);
    }
    exclude_.assign(p_.max_targets, {});
    hsv_.create(p_.image_height, p_.image_width, CV_8UC3);
    bins_.create(p_.image_height, p_.image_width, CV_16UC1);
    const int nb = p_.colour.bins();
    targets_.assign(p_.max_targets, Target {});
    for (Target& t : targets_) {
        t.particles.assign(p_.particles, Particle {});
        t.scratch.assign(p_.particles, Particle {});
        t.reference.assign(nb, 0.0f);
    }
    hist_.assign(nb, 0.0f);
    hist2_.assign(nb, 0.0f);
    cost_.assign(static_cast<std::size_t>(p_.max_targets) * p_.max_detections, 0.0);
    row_to_col_.assign(p_.max_targets, -1);
    det_track_.assign(p_.max_detections, -1);
    track_det_.assign(p_.max_targets, -1);
    meanshift_.assign(p_.max_targets, 0);
    est_box_.assign(p_.max_targets, {});
    det_ground_.assign(p_.max_detections, {});
    dets_.assign(p_.max_detections, {});
    cdf_.assign(p_.particles, 0.0);
    outputs_.assign(p_.max_targets, {});
    solver_.reserve(p_.max_targets, p_.max_detections);
    output_count_ = 0;
    frame_ = 0;
    next_id_ = 1;
    rng_ = p_.seed;
    has_spare_ = false;
    configured_ = true;
    return true;
}

double MultiTargetTracker::uniform()
{
    // splitmix64: a fixed, platform-independent sequence for a given seed.
    rng_ += 0x9e3779b97f4a7c15ULL;
    uint64_t z = rng_;
    z = (z ^ (z >> 30)) * 0xbf58476d1ce4e5b9ULL;
    z = (z ^ (z >> 27)) * 0x94d049bb133111ebULL;
    z ^= z >> 31;
    return (static_cast<double>(z >> 11) + 0.5) * (1.0 / 9007199254740992.0); // in (0, 1)
}

double MultiTargetTracker::gauss()
{
    if (has_spare_) {
        has_spare_ = false;
        return spare_;
    }
    const double r = std::sqrt(-2.0 * std::log(uniform()));
    const double a = kTwoPi * uniform();
    spare_ = r * std::sin(a);
    has_spare_ = true;
    return r * std::cos(a);
}

cv::Point2d MultiTargetTracker::to_ground(double u, double v) const
{
    const cv::Vec3d g = H_ground_from_image_ * cv::Vec3d(u, v, 1.0);
    return {g[0] / g[2], g[1] / g[2]};
}

cv::Point2d MultiTargetTracker::to_image(double x, double y) const
{
    const cv::Vec3d q = H_image_from_ground_ * cv::Vec3d(x, y, 1.0);
    return {q[0] / q[2], q[1] / q[2]};
}

Box2 MultiTargetTracker::box_at(const Target& t, double gx, double gy, double scale) const
{
    const cv::Point2d foot = to_image(gx, gy);
    Box2 b;
    b.half_w_px = 0.5 * scale * t.width_px;
    b.half_h_px = 0.5 * scale * t.height_px;
    b.cx_px = foot.x;
    b.cy_px = foot.y - b.half_h_px;
    return b;
}

void MultiTargetTracker::birth(const Detection& d)
{
    Target* slot = nullptr;
    for (Target& t : targets_) {
        if (!t.alive) {
            slot = &t;
            break;
        }
    }
    if (!slot) {
        return;
    }
    if (!region_histogram(bins_, p_.colour, detection_box(d), slot->reference.data())) {
        return;
    }
    const cv::Point2d foot = detection_foot(d);
    const cv::Point2d z = to_ground(foot.x, foot.y);
    Target& t = *slot;
    t.alive = true;
    t.confirmed = p_.confirm_frames <= 1;
    t.id = t.confirmed ? next_id_++ : 0;
    t.hits = 1;
    t.age = 0;
    t.missed = 0;
    t.missed_visible = 0;
    t.occluded = false;
    t.width_px = d.width_px;
    t.height_px = d.height_px;
    t.ex = t.pex = z.x;
    t.ey = t.pey = z.y;
    t.spread = 0;
    t.mean_scale = 1;
    for (Particle& q : t.particles) {
        q.x = q.px = q.ppx = z.x + p_.detection_sigma * gauss();
        q.y = q.py = q.ppy = z.y + p_.detection_sigma * gauss();
        q.scale = 1;
        q.log_w = 0;
    }
}

void MultiTargetTracker::associate(int n)
{
    const int T = p_.max_targets;
    for (int i = 0; i < T; ++i) {
        track_det_[i] = -1;
    }
    // Gated distances from each track's prediction; forbidden outside the gate.
    for (int i = 0; i < T; ++i) {
        const Target& t = targets_[i];
        const double px = t.ex + p_.damping * (t.ex - t.pex);
        const double py = t.ey + p_.damping * (t.ey - t.pey);
        for (int j = 0; j < n; ++j) {
            double c = Assignment::kForbidden;
            if (t.alive) {
                const double d = std::hypot(det_ground_[j].x - px, det_ground_[j].y - py);
                if (d < p_.gate) {
                    c = d;
                }
            }
            cost_[static_cast<std::size_t>(i) * n + j] = c;
        }
    }
    for (int j = 0; j < n; ++j) {
        det_track_[j] = -1;
        for (int i = 0; i < T; ++i) {
            if (cost_[static_cast<std::size_t>(i) * n + j] < Assignment::kForbidden) {
                det_track_[j] = -2; // inside some gate: a birth only if no track takes it (birth_max_iou)
                break;
            }
        }
    }
    if (p_.association == Association::Hungarian) {
        solver_.solve(cost_.data(), T, n, row_to_col_.data());
        for (int i = 0; i < T; ++i) {
            if (row_to_col_[i] >= 0) {
                track_det_[i] = row_to_col_[i];
                det_track_[row_to_col_[i]] = i;
            }
        }
        return;
    }
    // Eq. 6: each detection to its nearest gated track; a track keeps its nearest detection.
    for (int j = 0; j < n; ++j) {
        int best = -1;
        double best_c = Assignment::kForbidden;
        for (int i = 0; i < T; ++i) {
            const double c = cost_[static_cast<std::size_t>(i) * n + j];
            if (c < best_c) {
                best_c = c;
                best = i;
            }
        }
        if (best < 0) {
            continue;
        }
        det_track_[j] = best;
        const int cur = track_det_[best];
        if (cur < 0 || best_c < cost_[static_cast<std::size_t>(best) * n + cur]) {
            track_det_[best] = j;
        }
    }
}

void MultiTargetTracker::step_target(Target& t, const Detection* det, bool meanshift, bool detector_ran)
{
    const int N = p_.particles;
    const double var = p_.dynamics_sigma * p_.dynamics_sigma;
    const double dvar = p_.detection_sigma * p_.detection_sigma;
    const double a = 1.0 + p_.damping;
    const double b = -p_.damping;
    // Predicted means A x_{t-1} + B x_{t-2}, and a Gaussian fitted to them for alpha.
    double mx = 0;
    double my = 0;
    for (Particle& q : t.particles) {
        q.ppx = q.px;
        q.ppy = q.py;
        q.px = q.x;
        q.py = q.y;
        mx += a * q.px + b * q.ppx;
        my += a * q.py + b * q.ppy;
    }
    mx /= N;
    my /= N;
    double vx = var;
    double vy = var;
    for (const Particle& q : t.particles) {
        const double dx = a * q.px + b * q.ppx - mx;
        const double dy = a * q.py + b * q.ppy - my;
        vx += dx * dx / N;
        vy += dy * dy / N;
    }
    double alpha = 0;
    cv::Point2d foot; // the detection's, in the image
    cv::Point2d z; // and on the ground
    if (det) {
        foot = detection_foot(*det);
        z = to_ground(foot.x, foot.y);
        alpha = p_.alpha_max * gaussian_overlap(z.x, z.y, dvar, dvar, mx, my, vx, vy);
    }
    const int nb = p_.colour.bins();
    const double scales[kScaleCandidates] = {1.0 - p_.scale_step, 1.0, 1.0 + p_.scale_step};
    double max_log_w = -std::numeric_limits<double>::infinity();
    for (Particle& q : t.particles) {
        const double m_x = a * q.px + b * q.ppx;
        const double m_y = a * q.py + b * q.ppy;
        double x;
        double y;
        if (uniform() < alpha) {
            x = z.x + p_.detection_sigma * gauss();
            y = z.y + p_.detection_sigma * gauss();
        } else {
            x = m_x + p_.dynamics_sigma * gauss();
            y = m_y + p_.dynamics_sigma * gauss();
        }
        double log_q;
        if (meanshift) {
            // Mean-shift bias x~ = phi(x^) in the image, adaptive scale, then x ~ N(x~, meanshift_var I).
            Box2 box = box_at(t, x, y, q.scale);
            float* cur = hist_.data();
            float* next = hist2_.data();
            double rho = -1;
            if (region_histogram(bins_, p_.colour, box, cur)) {
                rho = bhattacharyya_coefficient(cur, t.reference.data(), nb, p_.colour.simd);
            }
            double rho_box = rho; // the coefficient of `box`, whose histogram `cur` holds (-1: none)
            if (rho < p_.meanshift_min_similarity) {
                rho = -1; // an occluded or lost box: mean-shift would pull it into whatever is nearby
            }
            for (int it = 0; it < p_.meanshift_iterations && rho >= 0; ++it) {
                Box2 moved = box;
                if (!mean_shift_step(bins_, p_.colour, t.reference.data(), cur, &moved)) {
                    break;
                }
                // Comaniciu et al.'s safeguard: halve a step that lowers the similarity; stop if it
                // still does (this keeps an occluded target's particles from sliding into background).
                double rho_moved = -1;
                for (int h = 0; h <= kMaxStepHalvings; ++h) {
                    if (region_histogram(bins_, p_.colour, moved, next)) {
                        rho_moved = bhattacharyya_coefficient(next, t.reference.data(), nb, p_.colour.simd);
                    }
                    if (rho_moved >= rho) {
                        break;
                    }
                    moved.cx_px = 0.5 * (moved.cx_px + box.cx_px);
                    moved.cy_px = 0.5 * (moved.cy_px + box.cy_px);
                    rho_moved = -1;
                }
                if (rho_moved < rho) {
                    break;
                }
                const double shift = std::hypot(moved.cx_px - box.cx_px, moved.cy_px - box.cy_px);
                box = moved;
                rho = rho_box = rho_moved;
                std::swap(cur, next);
                if (shift < kMeanShiftStopPx) {
                    break;
                }
            }
            if (p_.scale_step > 0) {
                double best_rho = -1;
                double best_s = q.scale;
                for (double f : scales) {
                    double rho_s = -1;
                    if (f == 1.0) {
                        rho_s = rho_box; // the box itself: its histogram is already taken
                    } else {
                        Box2 sb = box;
                        sb.half_w_px *= f;
                        sb.half_h_px *= f;
                        if (region_histogram(bins_, p_.colour, sb, next)) {
                            rho_s = bhattacharyya_coefficient(next, t.reference.data(), nb, p_.colour.simd);
                        }
                    }
                    if (rho_s > best_rho) {
                        best_rho = rho_s;
                        best_s = q.scale * f;
                    }
                }
                q.scale = std::clamp(
                    (1.0 - p_.scale_smoothing) * q.scale + p_.scale_smoothing * best_s, kMinScale, kMaxScale);
            }
            const cv::Point2d g = to_ground(box.cx_px, box.cy_px + box.half_h_px);
            const double sd = std::sqrt(p_.meanshift_var);
            x = g.x + sd * gauss();
            y = g.y + sd * gauss();
            log_q = log_normal2(x - g.x, y - g.y, p_.meanshift_var);
        } else {
            const double qd = alpha > 0 ? alpha * std::exp(log_normal2(x - z.x, y - z.y, dvar)) : 0.0;
            const double qp = (1.0 - alpha) * std::exp(log_normal2(x - m_x, y - m_y, var));
            log_q = std::log(std::max(qd + qp, std::numeric_limits<double>::min()));
        }
        q.x = x;
        q.y = y;
        double d2 = 1.0;
        if (region_histogram(bins_, p_.colour, box_at(t, x, y, q.scale), hist_.data())) {
            d2 = std::max(0.0, 1.0 - bhattacharyya_coefficient(hist_.data(), t.reference.data(), nb, p_.colour.simd));
        }
        q.log_w = -p_.lambda * d2 + log_normal2(x - m_x, y - m_y, var) - log_q; // eq. 14 (eq. 2 without mean-shift)
        if (det && p_.detection_likelihood_px > 0) {
            const cv::Point2d f = to_image(x, y);
            const double du = f.x - foot.x;
            const double dv = f.y - foot.y;
            q.log_w -= 0.5 * (du * du + dv * dv) / (p_.detection_likelihood_px * p_.detection_likelihood_px);
        }
        max_log_w = std::max(max_log_w, q.log_w);
    }
    // Normalise, estimate, spread.
    double sw = 0;
    for (Particle& q : t.particles) {
        q.log_w = std::exp(q.log_w - max_log_w); // now a linear weight
        sw += q.log_w;
    }
    double ex = 0;
    double ey = 0;
    double es = 0;
    for (Particle& q : t.particles) {
        q.log_w /= sw;
        ex += q.log_w * q.x;
        ey += q.log_w * q.y;
        es += q.log_w * q.scale;
    }
    double spread2 = 0;
    for (const Particle& q : t.particles) {
        spread2 += q.log_w * ((q.x - ex) * (q.x - ex) + (q.y - ey) * (q.y - ey));
    }
    t.pex = t.ex;
    t.pey = t.ey;
    t.ex = ex;
    t.ey = ey;
    t.mean_scale = es;
    t.spread = std::sqrt(spread2);
    // Deterministic (systematic, fixed offset) resampling.
    double c = 0;
    for (int i = 0; i < N; ++i) {
        c += t.particles[i].log_w;
        cdf_[i] = c;
    }
    int k = 0;
    for (int i = 0; i < N; ++i) {
        const double u = (i + 0.5) / N * c;
        while (k < N - 1 && cdf_[k] < u) {
            ++k;
        }
        t.scratch[i] = t.particles[k];
        t.scratch[i].log_w = 0;
    }
    t.particles.swap(t.scratch);
    ++t.age;
    t.missed = det ? 0 : t.missed + 1;
    t.missed_visible = det ? 0 : (t.occluded ? t.missed_visible : t.missed_visible + 1);
    if (det) {
        ++t.hits;
        // The box size follows the detections (the birth detection's size has its jitter, and a person
        // walking in depth changes size); the particles' scale stays relative to it.
        const double s = std::max(t.mean_scale, kMinScale);
        t.width_px += p_.size_gain * (det->width_px / s - t.width_px);
        t.height_px += p_.size_gain * (det->height_px / s - t.height_px);
    }
    if (!t.confirmed) {
        if (!det && detector_ran) {
            t.alive = false; // a tentative track must be supported on every frame the detector looked at
        } else if (t.hits >= p_.confirm_frames) {
            t.confirmed = true;
            t.id = next_id_++;
        }
    }
}

Box2 MultiTargetTracker::estimate_box(const Target& t) const
{
    return box_at(t, t.ex, t.ey, t.mean_scale);
}

double MultiTargetTracker::occluded_fraction(int i) const
{
    const Box2& a = est_box_[i];
    const double foot = a.cy_px + a.half_h_px;
    const double area = 4.0 * a.half_w_px * a.half_h_px;
    if (!(area > 0)) {
        return 0;
    }
    double worst = 0;
    for (int k = 0; k < p_.max_targets; ++k) {
        const Box2& b = est_box_[k];
        if (k == i || !targets_[k].alive || b.cy_px + b.half_h_px <= foot) {
            continue; // itself, gone, or farther away (behind it)
        }
        worst = std::max(worst, intersection_area(a, b) / area);
    }
    return worst;
}

double MultiTargetTracker::max_track_iou(const Detection& d) const
{
    const Box2 a = detection_box(d);
    double worst = 0;
    for (const Target& t : targets_) {
        if (!t.alive) {
            continue;
        }
        const Box2 b = estimate_box(t);
        const double inter = intersection_area(a, b);
        if (inter > 0) {
            worst = std::max(worst, inter / (4.0 * (a.half_w_px * a.half_h_px + b.half_w_px * b.half_h_px) - inter));
        }
    }
    return worst;
}

void MultiTargetTracker::compensate_camera_motion(const cv::Mat& bgr)
{
    cv::cvtColor(bgr, grey_, cv::COLOR_BGR2GRAY);
    // The previous frame's boxes, under the previous mapping: the targets are not background.
    int n = 0;
    for (const Target& t : targets_) {
        if (t.alive) {
            exclude_[n++] = estimate_box(t);
        }
    }
    if (!motion_.estimate(grey_, exclude_.data(), n)) {
        return;
    }
    // Ground points stay put while the image moves under them: H_g<-i(t) = H_g<-i(t-1) H_prev<-cur.
    cv::Matx33d H = H_ground_from_image_ * motion_.H_cur_from_prev().inv();
    if (!(std::abs(H(2, 2)) > kMinHomographyScale) || !(std::abs(cv::determinant(H)) > kMinHomographyScale)) {
        return;
    }
    H *= 1.0 / H(2, 2);
    H_ground_from_image_ = H;
    H_image_from_ground_ = H.inv();
}

bool MultiTargetTracker::process(
    const ImageView& bgr, const Detection* detections, int detection_count, std::string* why, bool detector_ran)
{
    if (!configured_) {
        return fail(why, "tracker not configured");
    }
    if (bgr.format != PixelFormat::Bgr8 || bgr.width != p_.image_width || bgr.height != p_.image_height ||
        bgr.data == nullptr) {
        return fail(why, "tracker wants a Bgr8 image of the configured size");
    }
    const cv::Mat view(bgr.height, bgr.width, CV_8UC3, const_cast<uint8_t*>(bgr.data), bgr.stride_bytes);
    if (p_.motion_compensation) {
        compensate_camera_motion(view);
    }
    cv::cvtColor(view, hsv_, cv::COLOR_BGR2HSV);
    compute_bin_image(hsv_, p_.colour, bins_);

    const int n = std::clamp(detection_count, 0, p_.max_detections);
    for (int j = 0; j < n; ++j) {
        dets_[j] = detections[j];
        const cv::Point2d foot = detection_foot(dets_[j]);
        det_ground_[j] = to_ground(foot.x, foot.y);
    }
    // The estimates' boxes before this frame's updates: for the removal and the occlusion test.
    for (int i = 0; i < p_.max_targets; ++i) {
        est_box_[i] = estimate_box(targets_[i]);
    }
    // Removal first (the paper's step 1): large spread, no support, or out of the image.
    for (int i = 0; i < p_.max_targets; ++i) {
        Target& t = targets_[i];
        if (!t.alive) {
            continue;
        }
        const Box2& b = est_box_[i];
        const bool outside = b.cx_px < 0 || b.cx_px >= p_.image_width || b.cy_px < 0 || b.cy_px >= p_.image_height;
        const bool unsupported = t.missed_visible > p_.max_missed_frames ||
            t.missed > std::max(p_.max_missed_frames, p_.max_occluded_frames);
        if (t.spread > p_.max_spread || unsupported || outside) {
            t.alive = false;
        }
    }
    associate(n);
    // Occlusion from the estimates before this frame's updates, the same for every target.
    for (int i = 0; i < p_.max_targets; ++i) {
        const double occ = targets_[i].alive ? occluded_fraction(i) : 0.0;
        targets_[i].occluded = occ >= p_.occluded_min_fraction;
        meanshift_[i] = targets_[i].alive && p_.use_meanshift && occ <= p_.meanshift_max_occlusion;
    }
    for (int i = 0; i < p_.max_targets; ++i) {
        Target& t = targets_[i];
        if (t.alive) {
            step_target(t, track_det_[i] >= 0 ? &dets_[track_det_[i]] : nullptr, meanshift_[i] != 0, detector_ran);
        }
    }
    // Births: a detection outside every gate, or one no track took that overlaps no track's box (a person
    // walking into the gate of another's track, or back into view after their own track was lost).
    for (int j = 0; j < n; ++j) {
        const int i = det_track_[j];
        const bool taken = i >= 0 && track_det_[i] == j;
        if (i == -1 || (!taken && max_track_iou(dets_[j]) < p_.birth_max_iou)) {
            birth(dets_[j]);
        }
    }
    output_count_ = 0;
    for (const Target& t : targets_) {
        if (!t.alive || !t.confirmed) {
            continue;
        }
        const Box2 b = estimate_box(t);
        TrackOutput& o = outputs_[output_count_++];
        o.id = t.id;
        o.x_ground = t.ex;
        o.y_ground = t.ey;
        o.left_px = b.cx_px - b.half_w_px;
        o.top_px = b.cy_px - b.half_h_px;
        o.width_px = 2 * b.half_w_px;
        o.height_px = 2 * b.half_h_px;
        o.age_frames = t.age;
        o.missed_frames = t.missed;
        o.spread = t.spread;
    }
    ++frame_;
    return true;
}

} // namespace ocellus::mot
