#include "mot/detector.h"

#include <opencv2/imgproc.hpp>

#include <algorithm>
#include <filesystem>
#include <numeric>

namespace ocellus::mot {

bool DetectorParams::valid(std::string* why) const
{
    constexpr double kMinScale = 0.25;
    constexpr double kMaxScale = 4.0;
    if (!(scale >= kMinScale && scale <= kMaxScale)) {
        *why = "detector scale " + std::to_string(scale) + " is outside 0.25..4";
        return false;
    }
    if (max_detections < 1) {
        *why = "detector max_detections must be at least 1";
        return false;
    }
    if (kind == DetectorKind::Cascade && cascade_min_neighbours < 0) {
        *why = "cascade min_neighbours must not be negative";
        return false;
    }
    return true;
}

bool PersonDetector::configure(const DetectorParams& params, std::string* why)
{
    if (!params.valid(why)) {
        return false;
    }
    p_ = params;
    if (p_.kind == DetectorKind::Hog) {
        hog_.setSVMDetector(cv::HOGDescriptor::getDefaultPeopleDetector());
        return true;
    }
    std::error_code ec;
    if (!std::filesystem::is_regular_file(p_.cascade_file, ec)) {
        *why = p_.cascade_file + ": no such cascade file (Debian package opencv-data)";
        return false;
    }
    if (!cascade_.load(p_.cascade_file) || cascade_.empty()) {
        *why = p_.cascade_file + ": not a cascade classifier OpenCV can read";
        return false;
    }
    return true;
}

void PersonDetector::detect(const cv::Mat& bgr, std::vector<Detection>* out)
{
    out->clear();
    if (bgr.empty()) {
        return;
    }
    const cv::Mat* input = &bgr;
    if (p_.scale != 1.0) {
        cv::resize(bgr, scaled_, cv::Size(), p_.scale, p_.scale, p_.scale > 1.0 ? cv::INTER_LINEAR : cv::INTER_AREA);
        input = &scaled_;
    }
    rects_.clear();
    weights_.clear();
    if (p_.kind == DetectorKind::Hog) {
        hog_.detectMultiScale(*input, rects_, weights_, p_.hog_hit_threshold);
    } else {
        cv::cvtColor(*input, grey_, cv::COLOR_BGR2GRAY);
        cv::equalizeHist(grey_, grey_);
        levels_.clear();
        level_weights_.clear();
        cascade_.detectMultiScale(
            grey_, rects_, levels_, level_weights_, 1.1, p_.cascade_min_neighbours, 0, cv::Size(), cv::Size(), true);
        weights_ = level_weights_;
    }
    weights_.resize(rects_.size(), 1.0);
    std::vector<std::size_t> order(rects_.size());
    std::iota(order.begin(), order.end(), 0);
    std::stable_sort(order.begin(), order.end(), [&](std::size_t a, std::size_t b) { return weights_[a] > weights_[b]; });
    const double inv = 1.0 / p_.scale;
    for (std::size_t i : order) {
        if (static_cast<int>(out->size()) >= p_.max_detections) {
            break;
        }
        const cv::Rect& r = rects_[i];
        out->push_back({r.x * inv, r.y * inv, r.width * inv, r.height * inv, weights_[i]});
    }
}

} // namespace ocellus::mot
