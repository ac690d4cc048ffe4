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
        return fail(
            why, "camera motion: lk_window_px >= 5, lk_levels >= 0, max_forward_backward_px and ransac_threshold_px > 0");
    }
    if (min_inliers < 4 || !(box_margin_px >= 0)) {
        return fail(why, "camera motion: min_inliers >= 4 (a homography), box_margin_px >= 0");
    }
    return true;
}

bool CameraMotionEstimator::configure(int width_px, int height_px, const CameraMotionParams& params, std::string* why)
{
    configured_ = false;
    if (!params.valid(why)) {
        return false;
    }
    if (width_px < 16 || height_px < 16) {
        return fail(why, "camera motion: image must be at least 16x16");
    }
    p_ = params;
    width_ = width_px;
    height_ = height_px;
    prev_.create(height_, width_, CV_8UC1);
    mask_.create(height_, width_, CV_8UC1);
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
    if (!has_prev_) {
        grey.copyTo(prev_);
        has_prev_ = true;
        return false;
    }
    // Background only: the previous frame's tracked boxes, widened by a margin, are masked out.
    mask_.setTo(255);
    for (int i = 0; i < exclude_count; ++i) {
        const Box2& b = exclude[i];
        const double m = p_.box_margin_px;
        const cv::Rect r(cv::Point(static_cast<int>(std::floor(b.cx_px - b.half_w_px - m)),
                             static_cast<int>(std::floor(b.cy_px - b.half_h_px - m))),
            cv::Point(static_cast<int>(std::ceil(b.cx_px + b.half_w_px + m)),
                static_cast<int>(std::ceil(b.cy_px + b.half_h_px + m))));
        const cv::Rect clipped = r & cv::Rect(0, 0, width_, height_);
        if (clipped.area() > 0) {
            mask_(clipped).setTo(0);
        }
    }
    cv::goodFeaturesToTrack(
        prev_, pts_prev_, p_.max_features, p_.feature_quality, p_.min_feature_distance_px, mask_);
    bool ok = false;
    if (static_cast<int>(pts_prev_.size()) >= p_.min_inliers) {
        const cv::Size win(p_.lk_window_px, p_.lk_window_px);
        const cv::TermCriteria term(cv::TermCriteria::COUNT | cv::TermCriteria::EPS, kLkIterations, kLkEpsilon);
        cv::calcOpticalFlowPyrLK(prev_, grey, pts_prev_, pts_cur_, status_, err_, win, p_.lk_levels, term);
        cv::calcOpticalFlowPyrLK(grey, prev_, pts_cur_, pts_back_, status_back_, err_, win, p_.lk_levels, term);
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
    grey.copyTo(prev_);
    return ok;
}

} // namespace ocellus::mot
