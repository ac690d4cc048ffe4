// Kalman + Hungarian-on-IoU baseline; see sort_tracker.h.

#include "mot/sort_tracker.h"

#include "mot/metrics.h"

#include <opencv2/core.hpp> // Matx::inv

#include <algorithm>

namespace ocellus::mot {

namespace {

bool fail(std::string* why, const char* msg)
{
    if (why) {
        *why = msg;
    }
    return false;
}

constexpr double kInitialVelocityVar = 100.0; // px^2 per frame^2: unknown at birth

MotBox to_box(const cv::Vec6d& x)
{
    MotBox b;
    b.left_px = x[0] - 0.5 * x[2];
    b.top_px = x[1] - 0.5 * x[3];
    b.width_px = std::max(0.0, x[2]);
    b.height_px = std::max(0.0, x[3]);
    return b;
}

} // namespace

bool SortParams::valid(std::string* why) const
{
    if (max_targets < 1 || max_detections < 1) {
        return fail(why, "max_targets and max_detections must be >= 1");
    }
    if (!(min_iou > 0 && min_iou <= 1)) {
        return fail(why, "min_iou must be in (0, 1]");
    }
    if (max_missed_frames < 0 || min_hits < 1) {
        return fail(why, "max_missed_frames >= 0 and min_hits >= 1");
    }
    if (!(position_noise_px > 0 && size_noise_px > 0 && velocity_noise_px > 0 && measurement_noise_px > 0)) {
        return fail(why, "noise levels must be > 0");
    }
    return true;
}

bool SortTracker::configure(const SortParams& params, std::string* why)
{
    if (!params.valid(why)) {
        return false;
    }
    p_ = params;
    tracks_.assign(p_.max_targets, Track {});
    cost_.assign(static_cast<std::size_t>(p_.max_targets) * p_.max_detections, 0.0);
    row_to_col_.assign(p_.max_targets, -1);
    det_used_.assign(p_.max_detections, 0);
    outputs_.assign(p_.max_targets, {});
    solver_.reserve(p_.max_targets, p_.max_detections);
    next_id_ = 1;
    output_count_ = 0;
    return true;
}

void SortTracker::process(const Detection* detections, int detection_count)
{
    const int n = std::clamp(detection_count, 0, p_.max_detections);
    const int T = p_.max_targets;
    // Predict.
    cv::Matx66d F = cv::Matx66d::eye();
    F(0, 4) = 1;
    F(1, 5) = 1;
    cv::Matx66d Q = cv::Matx66d::zeros();
    const double qp = p_.position_noise_px * p_.position_noise_px;
    const double qs = p_.size_noise_px * p_.size_noise_px;
    const double qv = p_.velocity_noise_px * p_.velocity_noise_px;
    Q(0, 0) = Q(1, 1) = qp;
    Q(2, 2) = Q(3, 3) = qs;
    Q(4, 4) = Q(5, 5) = qv;
    for (Track& t : tracks_) {
        if (t.alive) {
            t.x = F * t.x;
            t.P = F * t.P * F.t() + Q;
        }
    }
    // Match on IoU of predicted boxes.
    for (int i = 0; i < T; ++i) {
        const MotBox tb = to_box(tracks_[i].x);
        for (int j = 0; j < n; ++j) {
            double c = Assignment::kForbidden;
            if (tracks_[i].alive) {
                MotBox db;
                db.left_px = detections[j].left_px;
                db.top_px = detections[j].top_px;
                db.width_px = detections[j].width_px;
                db.height_px = detections[j].height_px;
                const double iou = box_iou(tb, db);
                if (iou >= p_.min_iou) {
                    c = 1.0 - iou;
                }
            }
            cost_[static_cast<std::size_t>(i) * n + j] = c;
        }
    }
    std::fill(det_used_.begin(), det_used_.begin() + n, 0);
    solver_.solve(cost_.data(), T, n, row_to_col_.data());
    const double r = p_.measurement_noise_px * p_.measurement_noise_px;
    for (int i = 0; i < T; ++i) {
        Track& t = tracks_[i];
        if (!t.alive) {
            continue;
        }
        ++t.age;
        const int j = n > 0 ? row_to_col_[i] : -1;
        if (j < 0) {
            ++t.missed;
            if (t.missed > p_.max_missed_frames) {
                t.alive = false;
            }
            continue;
        }
        det_used_[j] = 1;
        const Detection& d = detections[j];
        const cv::Vec4d z(d.left_px + 0.5 * d.width_px, d.top_px + 0.5 * d.height_px, d.width_px, d.height_px);
        // H picks the first four state components.
        cv::Matx<double, 4, 6> H = cv::Matx<double, 4, 6>::zeros();
        for (int k = 0; k < 4; ++k) {
            H(k, k) = 1;
        }
        const cv::Matx44d S = H * t.P * H.t() + cv::Matx44d::eye() * r;
        const cv::Matx<double, 6, 4> K = t.P * H.t() * S.inv();
        t.x = t.x + K * (z - H * t.x);
        t.P = (cv::Matx66d::eye() - K * H) * t.P;
        ++t.hits;
        t.missed = 0;
    }
    // Births.
    for (int j = 0; j < n; ++j) {
        if (det_used_[j]) {
            continue;
        }
        for (Track& t : tracks_) {
            if (t.alive) {
                continue;
            }
            const Detection& d = detections[j];
            t.alive = true;
            t.id = next_id_++;
            t.hits = 1;
            t.age = 0;
            t.missed = 0;
            t.x = cv::Vec6d(d.left_px + 0.5 * d.width_px, d.top_px + 0.5 * d.height_px, d.width_px, d.height_px, 0, 0);
            t.P = cv::Matx66d::eye() * r;
            t.P(4, 4) = t.P(5, 5) = kInitialVelocityVar;
            break;
        }
    }
    output_count_ = 0;
    for (const Track& t : tracks_) {
        if (!t.alive || t.hits < p_.min_hits || t.missed > 0) {
            continue;
        }
        const MotBox b = to_box(t.x);
        TrackOutput& o = outputs_[output_count_++];
        o = TrackOutput {};
        o.id = t.id;
        o.left_px = b.left_px;
        o.top_px = b.top_px;
        o.width_px = b.width_px;
        o.height_px = b.height_px;
        o.age_frames = t.age;
        o.missed_frames = t.missed;
    }
}

} // namespace ocellus::mot
