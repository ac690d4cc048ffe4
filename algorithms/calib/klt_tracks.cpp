#include "calib/klt_tracks.h"

#include <opencv2/imgproc.hpp>
#include <opencv2/video/tracking.hpp>

#include <cmath>

namespace ocellus::calib {

namespace {

constexpr int kLkMaxIterations = 30;
constexpr double kLkEpsilon = 0.01;

} // namespace

bool KltParams::valid(std::string* why) const
{
    if (max_corners < 8 || !(quality > 0 && quality < 1) || !(min_distance_px >= 1) || window_px < 5 ||
        pyramid_levels < 0 || !(max_fb_error_px > 0) || border_px < 0) {
        *why = "KLT wants max_corners >= 8, 0 < quality < 1, min_distance_px >= 1, window_px >= 5, "
               "pyramid_levels >= 0, max_fb_error_px > 0, border_px >= 0";
        return false;
    }
    return true;
}

bool KltTracker::configure(const KltParams& params, int image_width, int image_height, std::string* why)
{
    if (!params.valid(why)) {
        return false;
    }
    if (image_width <= 2 * params.border_px || image_height <= 2 * params.border_px) {
        *why = "KLT: image size too small for the border";
        return false;
    }
    params_ = params;
    width_ = image_width;
    height_ = image_height;
    images_ = 0;
    prev_.release();
    all_.clear();
    live_.clear();
    const auto n = static_cast<std::size_t>(params.max_corners);
    live_.reserve(n);
    p0_.reserve(n);
    p1_.reserve(n);
    back_.reserve(n);
    corners_.reserve(n);
    mask_.create(image_height, image_width, CV_8UC1);
    return true;
}

bool KltTracker::add_image(const cv::Mat& grey, std::string* why)
{
    if (grey.type() != CV_8UC1 || grey.cols != width_ || grey.rows != height_) {
        *why = "KLT: image " + std::to_string(images_) + " is not 8-bit grey of " + std::to_string(width_) + "x" +
            std::to_string(height_);
        return false;
    }
    const cv::Size win(params_.window_px, params_.window_px);
    const cv::TermCriteria term(cv::TermCriteria::COUNT | cv::TermCriteria::EPS, kLkMaxIterations, kLkEpsilon);
    if (!live_.empty()) {
        p0_.clear();
        for (const int t : live_) {
            p0_.emplace_back(all_[static_cast<std::size_t>(t)].obs.back().px);
        }
        cv::calcOpticalFlowPyrLK(prev_, grey, p0_, p1_, status_, err_, win, params_.pyramid_levels, term);
        back_ = p0_;
        cv::calcOpticalFlowPyrLK(grey, prev_, p1_, back_, status_back_, err_, win, params_.pyramid_levels, term,
            cv::OPTFLOW_USE_INITIAL_FLOW);
        std::size_t kept = 0;
        for (std::size_t k = 0; k < live_.size(); ++k) {
            const cv::Point2f& p = p1_[k];
            const bool inside = p.x >= 0 && p.y >= 0 && p.x <= width_ - 1 && p.y <= height_ - 1;
            const double fb = std::hypot(back_[k].x - p0_[k].x, back_[k].y - p0_[k].y);
            if (status_[k] && status_back_[k] && inside && fb <= params_.max_fb_error_px) {
                all_[static_cast<std::size_t>(live_[k])].obs.push_back({images_, cv::Point2d(p)});
                live_[kept++] = live_[k];
            }
        }
        live_.resize(kept);
    }
    const int want = params_.max_corners - static_cast<int>(live_.size());
    if (want > 0) {
        mask_.setTo(0);
        const int b = params_.border_px;
        mask_(cv::Rect(b, b, width_ - 2 * b, height_ - 2 * b)).setTo(255);
        for (const int t : live_) {
            cv::circle(mask_, cv::Point(all_[static_cast<std::size_t>(t)].obs.back().px), static_cast<int>(params_.min_distance_px), 0, -1);
        }
        cv::goodFeaturesToTrack(grey, corners_, want, params_.quality, params_.min_distance_px, mask_);
        for (const cv::Point2f& c : corners_) {
            PointTrack tr;
            tr.obs.push_back({images_, cv::Point2d(c)});
            live_.push_back(static_cast<int>(all_.size()));
            all_.push_back(std::move(tr));
        }
    }
    grey.copyTo(prev_);
    ++images_;
    return true;
}

std::vector<PointTrack> KltTracker::tracks() const
{
    std::vector<PointTrack> out;
    for (const PointTrack& t : all_) {
        if (t.obs.size() >= 2) {
            out.push_back(t);
        }
    }
    return out;
}

} // namespace ocellus::calib
