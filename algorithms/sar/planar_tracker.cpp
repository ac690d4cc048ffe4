// Tracking step of Lee and Jang's planar-object tracker (ETRI Journal 40(2), 2018, Table 1); see
// planar_tracker.h.

#include "sar/planar_tracker.h"

#include "core/latency.h"
#include "sar/outlier_filter.h"

#include <opencv2/video/tracking.hpp>

#include <algorithm>
#include <chrono>
#include <cmath>

namespace ocellus::sar {

namespace {

constexpr int kMinPoints = 4;
constexpr int kMaxSide = 8192;
constexpr int kMaxFeatures = 1 << 16;
constexpr double kMeanLevel = 110.0; // grey level normalize_brightness scales to
constexpr int kMinCommon = 8;
constexpr int kMinInliers = 8; // fewer filter inliers: not tracking
constexpr double kMaxAreaRatio = 1.5;
constexpr double kMaxOutlineImages = 64.0;
constexpr double kMinAreaFraction = 0.002;
constexpr int kRefineLevels = 1; // pyramid levels above the finest for the refinement from eq. 10
constexpr int kMaxFailedFrames = 3;
constexpr int kJumpCheckFrames = 10; // the corner-jump test looks this far back for a reference outline // consecutive failed fits before the features are dropped // features common to l and k for eq. 9's homography

// The object's outline must stay a convex quadrilateral whose area changes by less than a factor
// kMaxAreaRatio from one frame to the next; anything else is a wrong homography (too few or biased
// features), reported as not tracking.
} // namespace

bool plausible_outline(const std::array<cv::Point2f, 4>& c, double previous_area, cv::Size image)
{
    return plausible_outline(c, previous_area, image, OutlineLimits{});
}

bool plausible_outline(
    const std::array<cv::Point2f, 4>& c, double previous_area, cv::Size image, const OutlineLimits& limits)
{
    // Corners within limits.reach_images image sizes around the image; area between kMinAreaFraction
    // of the image and limits.max_area_images images.
    const double rw = limits.reach_images * image.width;
    const double rh = limits.reach_images * image.height;
    for (const cv::Point2f& p : c) {
        if (!(p.x > -rw && p.x < image.width + rw && p.y > -rh && p.y < image.height + rh)) {
            return false;
        }
    }
    if (!convex_quad(c)) {
        return false;
    }
    const double area = std::abs(cv::contourArea(std::vector<cv::Point2f>(c.begin(), c.end())));
    const double image_area = static_cast<double>(image.area());
    if (area < kMinAreaFraction * image_area || area > limits.max_area_images * image_area) {
        return false;
    }
    return previous_area <= 0 || (area < kMaxAreaRatio * previous_area && area * kMaxAreaRatio > previous_area);
}

namespace {

double diagonal_px(const std::array<cv::Point2f, 4>& c)
{
    const double d0 = std::hypot(c[2].x - c[0].x, c[2].y - c[0].y);
    const double d1 = std::hypot(c[3].x - c[1].x, c[3].y - c[1].y);
    return 0.5 * (d0 + d1);
}

} // namespace

bool PlanarTrackerParams::valid(std::string* why) const
{
    if (image_width < 16 || image_height < 16 || image_width > kMaxSide || image_height > kMaxSide) {
        *why = "tracker image size must be 16..8192 px on each side";
        return false;
    }
    if (max_features < kMinPoints || max_features > kMaxFeatures || max_new_features < 1) {
        *why = "tracker max_features must be 4..65536 and max_new_features at least 1";
        return false;
    }
    if (min_tracked < kMinPoints || min_tracked > max_features) {
        *why = "tracker min_tracked must be between 4 and max_features";
        return false;
    }
    if (detect_interval_frames < 0) {
        *why = "detection interval must not be negative";
        return false;
    }
    if (lk_window_px < 3 || lk_window_px % 2 == 0 || lk_levels < 0 || lk_levels > 8 || lk_iterations < 1 ||
        !(lk_epsilon > 0)) {
        *why = "LK needs an odd window >= 3, levels 0..8, iterations >= 1 and epsilon > 0";
        return false;
    }
    if (search_frames < 0 || !(search_grow >= 1.0) || !(max_corner_jump >= 0)) {
        *why = "tracker search_frames and max_corner_jump must be >= 0, search_grow >= 1";
        return false;
    }
    if (!(outline.reach_images >= 0 && outline.reach_images <= kMaxOutlineImages) ||
        !(outline.max_area_images > 0 && outline.max_area_images <= kMaxOutlineImages * kMaxOutlineImages)) {
        *why = "tracker outline reach must be in 0.." + std::to_string(static_cast<int>(kMaxOutlineImages)) +
            " images, its area limit in (0, " + std::to_string(static_cast<int>(kMaxOutlineImages * kMaxOutlineImages)) + "]";
        return false;
    }
    if (!(duplicate_px >= 0) || !(no_filter_ransac_px > 0) || !(lk_forward_backward_px >= 0)) {
        *why = "duplicate distance and forward-backward limit must be >= 0, the no-filter RANSAC threshold > 0";
        return false;
    }
    if (threshold.max_features < max_features) {
        *why = "threshold max_features must be at least the tracker's max_features";
        return false;
    }
    if (!threshold.valid(why)) {
        return false;
    }
    return !estimate_pose || pose.valid(why);
}

bool PlanarTracker::configure(const PlanarTrackerParams& params, const ObjectModel* model, std::string* why)
{
    if (!params.valid(why)) {
        return false;
    }
    if (model == nullptr || model->p_w.empty()) {
        *why = "tracker needs a built object model";
        return false;
    }
    if (!threshold_.configure(params.threshold, why)) {
        return false;
    }
    if (params.estimate_pose && !pose_.configure(params.pose, params.max_features, why)) {
        return false;
    }
    params_ = params;
    model_ = model;
    const std::vector<cv::Point2f> corners = model->corners();
    std::copy(corners.begin(), corners.end(), obj_corners_.begin());
    const auto n = static_cast<std::size_t>(params.max_features);
    for (auto* v : {&pts_, &next_, &objp_, &snap_pts_, &scratch_l_, &scratch_k_, &outlier_pts_}) {
        v->reserve(n);
    }
    id_.reserve(n);
    snap_id_.reserve(n);
    slot_.reserve(n);
    status_.reserve(n);
    back_.reserve(n);
    back_status_.reserve(n);
    err_.reserve(n);
    dist_.assign(n, 0.0f);
    keep_.assign(n, 0);
    free_slots_.reserve(n);
    new_k_.assign(static_cast<std::size_t>(params.max_new_features), {});
    new_keep_.assign(static_cast<std::size_t>(params.max_new_features), 0);
    for (auto* v : {&lk_from_, &lk_to_}) {
        v->reserve(static_cast<std::size_t>(params.max_new_features));
    }
    lk_status_.reserve(static_cast<std::size_t>(params.max_new_features));
    refine_idx_.reserve(static_cast<std::size_t>(params.max_new_features));
    refine_keep_.reserve(static_cast<std::size_t>(params.max_new_features));
    lk_err_.reserve(static_cast<std::size_t>(params.max_new_features));
    grey_.create(params.image_height, params.image_width, CV_8UC1);
    snap_grey_.create(params.image_height, params.image_width, CV_8UC1);
    ransac_mask_.create(params.max_features, 1, CV_8UC1);
    reset();
    return true;
}

void PlanarTracker::reset()
{
    pts_.clear();
    outlier_pts_.clear();
    next_.clear();
    objp_.clear();
    id_.clear();
    slot_.clear();
    free_slots_.clear();
    for (int s = params_.max_features - 1; s >= 0; --s) {
        free_slots_.push_back(s);
    }
    threshold_.reset();
    pending_ = false;
    snap_frame_ = -1;
    have_prev_ = false;
    next_id_ = 1;
    frame_index_ = -1;
    last_detection_frame_ = -1;
    s_px_ = 0;
    area_px2_ = 0;
    have_quad_ = false;
    last_tracked_frame_ = -1;
    failed_frames_ = 0;
    rejected_results_ = 0;
    result_ = {};
}

int PlanarTracker::take_slot()
{
    const int s = free_slots_.back();
    free_slots_.pop_back();
    threshold_.forget(s);
    return s;
}

void PlanarTracker::compact(std::span<const uint8_t> keep)
{
    std::size_t w = 0;
    for (std::size_t i = 0; i < pts_.size(); ++i) {
        if (keep[i] != 0) {
            pts_[w] = pts_[i];
            objp_[w] = objp_[i];
            id_[w] = id_[i];
            slot_[w] = slot_[i];
            dist_[w] = dist_[i];
            ++w;
        } else {
            free_slots_.push_back(slot_[i]);
        }
    }
    pts_.resize(w);
    objp_.resize(w);
    id_.resize(w);
    slot_.resize(w);
}

bool PlanarTracker::detection_due() const
{
    if (pending_) {
        return false;
    }
    if (static_cast<int>(pts_.size()) < params_.min_tracked || !result_.tracking) {
        return true;
    }
    return params_.detect_interval_frames > 0 &&
        frame_index_ - last_detection_frame_ >= params_.detect_interval_frames;
}

void PlanarTracker::detection_started()
{
    // Frame l itself, for the transfer when too few features survive from l to k, and its pyramid
    // (with the borders LK reads), copied into buffers kept from one detection to the next.
    grey_.copyTo(snap_grey_);
    snap_pyr_.resize(pyr_prev_.size());
    snap_full_.resize(pyr_prev_.size());
    for (std::size_t i = 0; i < pyr_prev_.size(); ++i) {
        const cv::Mat& m = pyr_prev_[i];
        cv::Size whole;
        cv::Point ofs;
        m.locateROI(whole, ofs);
        cv::Mat full = m;
        full.adjustROI(ofs.y, whole.height - m.rows - ofs.y, ofs.x, whole.width - m.cols - ofs.x);
        full.copyTo(snap_full_[i]);
        snap_pyr_[i] = snap_full_[i](cv::Rect(ofs.x, ofs.y, m.cols, m.rows));
    }
    pending_ = true;
    snap_frame_ = frame_index_;
    last_detection_frame_ = frame_index_;
    snap_id_.assign(id_.begin(), id_.end());
    snap_pts_.assign(pts_.begin(), pts_.end());
}

std::span<const cv::Point2f> PlanarTracker::detection_quad() const
{
    if (result_.tracking) {
        return quad_;
    }
    if (!have_quad_ || frame_index_ - last_tracked_frame_ > params_.search_frames) {
        return {};
    }
    return search_;
}

std::span<const cv::Point2f> PlanarTracker::predicted_quad() const
{
    if (!result_.tracking) {
        return {};
    }
    return quad_;
}

void PlanarTracker::add_detection(const DetectionResult& det)
{
    const std::size_t n = std::min(det.points_px.size(), new_k_.size());
    const std::span<cv::Point2f> new_k(new_k_.data(), n);
    const std::span<const cv::Point2f> new_l(det.points_px.data(), n);
    const int common = transfer_to_frame(snap_id_, snap_pts_, id_, pts_, new_l, new_k, scratch_l_, scratch_k_, nullptr);
    const cv::Rect2f bounds(0.0f, 0.0f, static_cast<float>(params_.image_width - 1),
        static_cast<float>(params_.image_height - 1));
    const std::span<uint8_t> keep(new_keep_.data(), n);
    const bool refine = snap_frame_ != frame_index_ && !snap_pyr_.empty() && n > 0;
    const bool from_eq10 = common >= kMinCommon;
    // Duplicates first, at eq. 10's positions, so that only the new points are refined (most of a
    // detection's points are features already tracked).
    reject_duplicates(new_k, pts_, params_.duplicate_px, bounds, keep);
    if (refine) {
        // Refine: track the new points themselves from frame l's image to this frame, starting from
        // eq. 10's positions (from where they were at l when too few features were common to l and k
        // for eq. 9: start-up, after a loss). This keeps a homography biased by features dragged along
        // by an occluder from placing the new features wrongly. From eq. 10's positions the residual
        // is small and the finest pyramid levels are enough; from frame l's all levels are used.
        const int levels = from_eq10 ? std::min(params_.lk_levels, kRefineLevels) : params_.lk_levels;
        const cv::Size win(params_.lk_window_px, params_.lk_window_px);
        const cv::TermCriteria criteria(cv::TermCriteria::COUNT | cv::TermCriteria::EPS, params_.lk_iterations,
            params_.lk_epsilon);
        lk_from_.clear();
        lk_to_.clear();
        refine_idx_.clear();
        // No more than can be added: the free slots (all of them from frame l, where duplicates are
        // only known after the refinement).
        const std::size_t cap = from_eq10 ? free_slots_.size() : static_cast<std::size_t>(params_.max_features);
        for (std::size_t i = 0; i < n && refine_idx_.size() < cap; ++i) {
            if (keep[i] != 0 || !from_eq10) {
                lk_from_.push_back(new_l[i]);
                lk_to_.push_back(from_eq10 ? new_k[i] : new_l[i]);
                refine_idx_.push_back(static_cast<int>(i));
            }
        }
        if (!lk_from_.empty()) {
            cv::calcOpticalFlowPyrLK(snap_pyr_, pyr_prev_, lk_from_, lk_to_, lk_status_, lk_err_, win, levels,
                criteria, cv::OPTFLOW_USE_INITIAL_FLOW);
        }
        for (std::size_t r = 0; r < refine_idx_.size(); ++r) {
            new_k[static_cast<std::size_t>(refine_idx_[r])] = lk_to_[r];
        }
        // The refined points against the tracked ones and each other again.
        const std::span<uint8_t> rkeep(lk_status_.data(), lk_status_.size());
        refine_keep_.resize(refine_idx_.size());
        reject_duplicates(std::span<const cv::Point2f>(lk_to_.data(), refine_idx_.size()), pts_, params_.duplicate_px,
            bounds, std::span<uint8_t>(refine_keep_.data(), refine_keep_.size()));
        std::fill(keep.begin(), keep.end(), 0);
        for (std::size_t r = 0; r < refine_idx_.size(); ++r) {
            keep[static_cast<std::size_t>(refine_idx_[r])] = refine_keep_[r] != 0 && rkeep[r] != 0;
        }
    }
    for (std::size_t i = 0; i < n; ++i) {
        if (keep[i] == 0) {
            ++result_.duplicates;
            continue;
        }
        if (free_slots_.empty()) {
            break;
        }
        const int j = det.object_index[i];
        if (j < 0 || j >= static_cast<int>(model_->p_w.size())) {
            continue;
        }
        pts_.push_back(new_k[i]);
        objp_.push_back(model_->p_w[static_cast<std::size_t>(j)]);
        id_.push_back(next_id_++);
        slot_.push_back(take_slot());
        ++result_.added;
    }
}

bool PlanarTracker::rebase(const ObjectModel* model, cv::Point2f shift_px, std::string* why)
{
    if (model == nullptr || model->p_w.empty()) {
        *why = "rebase needs a built object model";
        return false;
    }
    // Old p_w + d = new p_w: both have their origin at their image's centre.
    const cv::Point2f d = shift_px + 0.5f * cv::Point2f(static_cast<float>(model_->size_px.width - model->size_px.width),
                                             static_cast<float>(model_->size_px.height - model->size_px.height));
    for (cv::Point2f& p : objp_) {
        p += d;
    }
    model_ = model;
    const std::vector<cv::Point2f> corners = model->corners();
    std::copy(corners.begin(), corners.end(), obj_corners_.begin());
    pending_ = false; // a detection against the old model is void
    if (!result_.tracking) {
        have_quad_ = false;
        s_px_ = 0;
        return true;
    }
    // The object homography and outline in the new object's frame; the pixel threshold is kept (the
    // object's diagonal grew, t_nor shrinks with it), and the new outline is the reference of the area
    // and corner-jump tests.
    result_.H_cam_from_obj = result_.H_cam_from_obj * cv::Matx33d(1, 0, -d.x, 0, 1, -d.y, 0, 0, 1);
    for (std::size_t i = 0; i < 4; ++i) {
        result_.corners_px[i] = apply_homography(result_.H_cam_from_obj, obj_corners_[i]);
    }
    const double s_new = diagonal_px(result_.corners_px);
    if (s_px_ > 0 && s_new > 0) {
        threshold_.rescale(s_px_ / s_new);
    }
    s_px_ = s_new;
    result_.object_diagonal_px = s_new;
    quad_ = result_.corners_px;
    area_px2_ = std::abs(cv::contourArea(std::vector<cv::Point2f>(quad_.begin(), quad_.end())));
    cv::Point2f c(0, 0);
    for (const cv::Point2f& q : quad_) {
        c += 0.25f * q;
    }
    for (std::size_t i = 0; i < 4; ++i) {
        search_[i] = c + static_cast<float>(params_.search_grow) * (quad_[i] - c);
    }
    return true;
}

const TrackResult& PlanarTracker::track(const ImageView& frame, const DetectionResult* arrived)
{
    using clock = std::chrono::steady_clock;
    const bool was_tracking = result_.tracking;
    result_.frame_index = ++frame_index_;
    result_.lk_lost = 0;
    result_.outliers = 0;
    outlier_pts_.clear();
    result_.added = 0;
    result_.duplicates = 0;
    result_.pose_ok = false;
    result_.times = {};
    if (frame.empty() || frame.width != params_.image_width || frame.height != params_.image_height) {
        result_.tracking = false;
        return result_;
    }

    // 1. Pyramidal LK from the previous frame.
    auto t0 = clock::now();
    to_grey(frame, grey_);
    if (params_.normalize_brightness) {
        const double mean = cv::mean(grey_)[0];
        if (mean > 1.0) {
            grey_.convertTo(grey_, CV_8UC1, kMeanLevel / mean);
        }
    }
    const cv::Size win(params_.lk_window_px, params_.lk_window_px);
    cv::buildOpticalFlowPyramid(grey_, pyr_cur_, win, params_.lk_levels, true, cv::BORDER_REFLECT_101,
        cv::BORDER_CONSTANT, true);
    if (have_prev_ && !pts_.empty()) {
        const cv::TermCriteria criteria(cv::TermCriteria::COUNT | cv::TermCriteria::EPS, params_.lk_iterations,
            params_.lk_epsilon);
        cv::calcOpticalFlowPyrLK(pyr_prev_, pyr_cur_, pts_, next_, status_, err_, win, params_.lk_levels, criteria);
        const bool fb = params_.lk_forward_backward_px > 0;
        if (fb) {
            // Forward-backward check: a feature that does not track back to where it came from was
            // covered, uncovered or dragged by an occluder's edge.
            back_.assign(pts_.begin(), pts_.end());
            cv::calcOpticalFlowPyrLK(pyr_cur_, pyr_prev_, next_, back_, back_status_, err_, win, params_.lk_levels,
                criteria, cv::OPTFLOW_USE_INITIAL_FLOW);
        }
        const float w = static_cast<float>(params_.image_width - 1);
        const float h = static_cast<float>(params_.image_height - 1);
        const double fb2 = params_.lk_forward_backward_px * params_.lk_forward_backward_px;
        for (std::size_t i = 0; i < pts_.size(); ++i) {
            const cv::Point2f& p = next_[i];
            bool ok = status_[i] != 0 && p.x >= 0 && p.y >= 0 && p.x <= w && p.y <= h;
            if (ok && fb) {
                const cv::Point2f d = back_[i] - pts_[i];
                ok = back_status_[i] != 0 && static_cast<double>(d.x) * d.x + static_cast<double>(d.y) * d.y <= fb2;
            }
            keep_[i] = ok;
            pts_[i] = p;
            result_.lk_lost += keep_[i] == 0;
        }
        compact(keep_);
    }
    std::swap(pyr_prev_, pyr_cur_);
    have_prev_ = true;
    result_.times.lk_ms = ms_since(t0);

    // 2. New features from a finished detection step (eq. 9-10).
    t0 = clock::now();
    if (arrived != nullptr && arrived->ok()) {
        if (pending_ && arrived->frame_index == snap_frame_ && arrived->object_index.size() == arrived->points_px.size()) {
            if (!was_tracking && frame_index_ - last_tracked_frame_ > kJumpCheckFrames) {
                // Lost: the detection's own fit at frame l is the reference outline for the
                // corner-jump test of the first fits (a fit to a handful of new features can be wild).
                std::array<cv::Point2f, 4> c{};
                for (std::size_t i = 0; i < 4; ++i) {
                    c[i] = apply_homography(arrived->H_cam_from_obj, obj_corners_[i]);
                }
                if (plausible_outline(c, 0.0, cv::Size(params_.image_width, params_.image_height), params_.outline)) {
                    quad_ = c;
                    have_quad_ = true;
                    last_tracked_frame_ = snap_frame_;
                    s_px_ = diagonal_px(c);
                }
            }
            add_detection(*arrived);
        } else {
            ++rejected_results_;
        }
    }
    if (arrived != nullptr && arrived->frame_index == snap_frame_) {
        pending_ = false;
    }
    result_.times.transfer_ms = ms_since(t0);

    // 3. Outlier filter (Table 2) with the current threshold.
    t0 = clock::now();
    if (!(s_px_ > 0) && !pts_.empty()) {
        // First fit: the tracked points' bounding box stands in for the object's diagonal.
        const cv::Rect2f box = cv::boundingRect(pts_);
        s_px_ = std::hypot(box.width, box.height);
    }
    double thr = 0;
    switch (params_.filter) {
    case FilterMode::Adaptive:
        thr = threshold_.threshold_px(s_px_);
        break;
    case FilterMode::Fixed:
        thr = params_.threshold.initial_fraction * s_px_;
        break;
    case FilterMode::None:
        thr = params_.no_filter_ransac_px;
        break;
    }
    thr = std::max(thr, params_.threshold.min_threshold_px);
    result_.threshold_px = thr;
    result_.t_nor = params_.filter == FilterMode::Adaptive ? threshold_.t_nor() : (s_px_ > 0 ? thr / s_px_ : 0);
    const std::size_t n = pts_.size();
    double threshold_ms = 0;
    const OutlierFilterResult fr = filter_outliers(objp_, pts_, thr, std::span<float>(dist_.data(), n),
        std::span<uint8_t>(keep_.data(), n), ransac_mask_);
    std::array<cv::Point2f, 4> corners{};
    bool fit_ok = fr.ok && fr.inliers >= kMinInliers;
    if (fit_ok) {
        for (std::size_t i = 0; i < 4; ++i) {
            corners[i] = apply_homography(fr.H_cam_from_obj, obj_corners_[i]);
        }
        fit_ok = plausible_outline(
            corners, was_tracking ? area_px2_ : 0.0, cv::Size(params_.image_width, params_.image_height), params_.outline);
    }
    const int64_t gap = frame_index_ - last_tracked_frame_;
    if (fit_ok && have_quad_ && gap <= kJumpCheckFrames && params_.max_corner_jump > 0) {
        // The object moves smoothly: a corner that jumped by more than max_corner_jump object
        // diagonals per frame since the last tracked frame is a fit to features dragged by an occluder.
        const double jump = params_.max_corner_jump * s_px_ * static_cast<double>(gap);
        for (std::size_t i = 0; i < 4 && fit_ok; ++i) {
            const cv::Point2f d = corners[i] - quad_[i];
            fit_ok = std::hypot(d.x, d.y) <= jump;
        }
    }
    result_.tracking = fit_ok;
    if (fit_ok) {
        result_.H_cam_from_obj = fr.H_cam_from_obj;
        result_.corners_px = corners;
        quad_ = corners;
        have_quad_ = true;
        last_tracked_frame_ = frame_index_;
        cv::Point2f c(0, 0);
        for (const cv::Point2f& q : corners) {
            c += 0.25f * q;
        }
        for (std::size_t i = 0; i < 4; ++i) {
            search_[i] = c + static_cast<float>(params_.search_grow) * (corners[i] - c);
        }
        area_px2_ = std::abs(cv::contourArea(std::vector<cv::Point2f>(corners.begin(), corners.end())));
        s_px_ = diagonal_px(result_.corners_px);
        result_.object_diagonal_px = s_px_;
        failed_frames_ = 0;
        // Table 3 step 2: every feature's distance of this frame, outliers included.
        const auto t_add = clock::now();
        if (params_.filter == FilterMode::Adaptive) {
            for (std::size_t i = 0; i < n; ++i) {
                threshold_.add(slot_[i], dist_[i]);
            }
        }
        threshold_ms = ms_since(t_add);
        if (params_.filter != FilterMode::None) {
            result_.outliers = static_cast<int>(n) - fr.inliers;
            for (std::size_t i = 0; i < n; ++i) {
                if (keep_[i] == 0) {
                    outlier_pts_.push_back(pts_[i]);
                }
            }
            compact(keep_);
        }
    } else if (n < static_cast<std::size_t>(kMinInliers) || ++failed_frames_ >= kMaxFailedFrames) {
        // Lost: start over from the next detection.
        failed_frames_ = 0;
        std::fill(keep_.begin(), keep_.begin() + static_cast<std::ptrdiff_t>(n), 0);
        result_.outliers = static_cast<int>(n);
        compact(keep_);
        s_px_ = 0;
    }
    result_.times.filter_ms = ms_since(t0) - threshold_ms;

    // 4. Adaptive threshold decision (Table 3): a new t_nor every n frames.
    t0 = clock::now();
    if (params_.filter == FilterMode::Adaptive && fit_ok) {
        threshold_.end_frame(s_px_);
    }
    result_.times.threshold_ms = threshold_ms + ms_since(t0);

    // 5. PnP on the planar object.
    t0 = clock::now();
    if (params_.estimate_pose && fit_ok) {
        result_.pose_ok = pose_.estimate(objp_, pts_, &result_.T_cam_from_world);
    }
    result_.times.pnp_ms = ms_since(t0);
    result_.features = static_cast<int>(pts_.size());
    return result_;
}

} // namespace ocellus::sar
