// Frame-to-frame camera motion from background features; see camera_motion.h.

#include "mot/camera_motion.h"

#include <opencv2/calib3d.hpp>
#include <opencv2/imgproc.hpp>
#include <opencv2/video/tracking.hpp>

#include <algorithm>
#include <cmath>

namespace ocellus::mot {

namespace {

constexpr int kLkIterations = 20;
constexpr double kLkEpsilon = 0.03;
constexpr int kRansacIterations = 500;
constexpr double kRansacConfidence = 0.995;
constexpr int kMinSidePx = 16;

bool fail(std::string* why, const char* msg)
{
    if (why) {
        *why = msg;
    }
    return false;
}

} // namespace

bool CameraMotionParams::valid(std::string* why) const
{
    if (max_features < 8 || !(feature_quality > 0 && feature_quality < 1) || !(min_feature_distance_px >= 1)) {
        return fail(why, "camera motion: max_features >= 8, feature_quality in (0, 1), min_feature_distance_px >= 1");
    }
    if (lk_window_px < 5 || lk_levels < 0 || !(max_forward_backward_px > 0) || !(ransac_threshold_px > 0)) {
        return fail(why,
            "camera motion: lk_window_px >= 5, lk_levels >= 0, max_forward_backward_px and ransac_threshold_px > 0");
    }
    if (min_inliers < 4 || !(box_margin_px >= 0)) {
        return fail(why, "camera motion: min_inliers >= 4 (a homography), box_margin_px >= 0");
    }
    if (corner_level < 0 || corner_level > lk_levels) {
        return fail(why, "camera motion: corner_level must be in 0..lk_levels");
    }
    return true;
}

bool CameraMotionEstimator::configure(int width_px, int height_px, const CameraMotionParams& params, std::string* why)
{
    configured_ = false;
    if (!params.valid(why)) {
        return false;
    }
    // cv::pyrDown's sizes: (n + 1) / 2 per level.
    int corner_w = width_px;
    int corner_h = height_px;
    for (int l = 0; l < params.corner_level; ++l) {
        corner_w = (corner_w + 1) / 2;
        corner_h = (corner_h + 1) / 2;
    }
    if (corner_w < kMinSidePx || corner_h < kMinSidePx) {
        return fail(why, "camera motion: the image must be at least 16x16 on the corner level");
    }
    p_ = params;
    width_ = width_px;
    height_ = height_px;
    mask_.create(corner_h, corner_w, CV_8UC1);
    pyr_prev_.clear();
    pyr_cur_.clear();
    const auto n = static_cast<std::size_t>(p_.max_features);
    for (auto* v : {&pts_prev_, &pts_cur_, &pts_back_, &good_prev_, &good_cur_}) {
        v->clear();
        v->reserve(n);
    }
    status_.reserve(n);
    status_back_.reserve(n);
    err_.reserve(n);
    H_cur_from_prev_ = cv::Matx33d::eye();
    has_prev_ = false;
    tracked_ = inliers_ = failures_ = 0;
    configured_ = true;
    return true;
}

bool CameraMotionEstimator::estimate(const cv::Mat& grey, const Box2* exclude, int exclude_count)
{
    H_cur_from_prev_ = cv::Matx33d::eye();
    tracked_ = inliers_ = 0;
    if (!configured_ || grey.type() != CV_8UC1 || grey.cols != width_ || grey.rows != height_) {
        return false;
    }
    const cv::Size win(p_.lk_window_px, p_.lk_window_px);
    const int levels = cv::buildOpticalFlowPyramid(grey, pyr_cur_, win, p_.lk_levels, true);
    if (!has_prev_) {
        std::swap(pyr_prev_, pyr_cur_);
        has_prev_ = true;
        return false;
    }
    // The corner level (cv::pyrDown: its pixel (x, y) is the full image's (2^l x, 2^l y)); a small image
    // may have fewer levels than asked for.
    const int level = std::min(p_.corner_level, levels);
    const cv::Mat& corner_image = pyr_prev_[2 * static_cast<std::size_t>(level)];
    const double inv = std::ldexp(1.0, -level);
    mask_.create(corner_image.size(), CV_8UC1); // sized by configure(); smaller on a short pyramid
    // Background only: the previous frame's tracked boxes, widened by a margin, are masked out.
    mask_.setTo(255);
    for (int i = 0; i < exclude_count; ++i) {
        const Box2& b = exclude[i];
        const double m = p_.box_margin_px;
        const cv::Rect r(cv::Point(static_cast<int>(std::floor((b.cx_px - b.half_w_px - m) * inv)),
                             static_cast<int>(std::floor((b.cy_px - b.half_h_px - m) * inv))),
            cv::Point(static_cast<int>(std::ceil((b.cx_px + b.half_w_px + m) * inv)),
                static_cast<int>(std::ceil((b.cy_px + b.half_h_px + m) * inv))));
        const cv::Rect clipped = r & cv::Rect(0, 0, mask_.cols, mask_.rows);
        if (clipped.area() > 0) {
            mask_(clipped).setTo(0);
        }
    }
    cv::goodFeaturesToTrack(corner_image, pts_prev_, p_.max_features, p_.feature_quality,
        std::max(1.0, p_.min_feature_distance_px * inv), mask_);
    const auto up = static_cast<float>(std::ldexp(1.0, level));
    for (cv::Point2f& q : pts_prev_) {
        q *= up;
    }
    bool ok = false;
    if (static_cast<int>(pts_prev_.size()) >= p_.min_inliers) {
        const cv::TermCriteria term(cv::TermCriteria::COUNT | cv::TermCriteria::EPS, kLkIterations, kLkEpsilon);
        cv::calcOpticalFlowPyrLK(pyr_prev_, pyr_cur_, pts_prev_, pts_cur_, status_, err_, win, p_.lk_levels, term);
        cv::calcOpticalFlowPyrLK(pyr_cur_, pyr_prev_, pts_cur_, pts_back_, status_back_, err_, win, p_.lk_levels, term);
        good_prev_.clear();
        good_cur_.clear();
        const double fb2 = p_.max_forward_backward_px * p_.max_forward_backward_px;
        for (std::size_t i = 0; i < pts_prev_.size(); ++i) {
            const cv::Point2f d = pts_back_[i] - pts_prev_[i];
            if (status_[i] && status_back_[i] && d.dot(d) <= fb2) {
                good_prev_.push_back(pts_prev_[i]);
                good_cur_.push_back(pts_cur_[i]);
            }
        }
        tracked_ = static_cast<int>(good_prev_.size());
        if (tracked_ >= p_.min_inliers) {
            const cv::Mat H = cv::findHomography(good_prev_, good_cur_, cv::RANSAC, p_.ransac_threshold_px,
                inlier_mask_, kRansacIterations, kRansacConfidence);
            if (!H.empty()) {
                inliers_ = cv::countNonZero(inlier_mask_);
                if (inliers_ >= p_.min_inliers) {
                    H_cur_from_prev_ = cv::Matx33d(H);
                    ok = true;
                }
            }
        }
    }
    if (!ok) {
        ++failures_;
        inliers_ = 0;
    }
    std::swap(pyr_prev_, pyr_cur_);
    return ok;
}

} // namespace ocellus::mot
