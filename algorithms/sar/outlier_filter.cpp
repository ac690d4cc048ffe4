// Outlier filter (Lee and Jang 2018, Table 2); see outlier_filter.h.

#include "sar/outlier_filter.h"

#include <opencv2/calib3d.hpp>

#include <cmath>
#include <limits>

namespace ocellus::sar {

namespace {
constexpr int kMinPoints = 4;
constexpr int kRansacIterations = 500;
constexpr double kRansacConfidence = 0.995;
constexpr double kTinyW = 1e-12;
} // namespace

bool convex_quad(const std::array<cv::Point2f, 4>& c)
{
    double sign = 0;
    for (std::size_t i = 0; i < 4; ++i) {
        const cv::Point2f a = c[(i + 1) % 4] - c[i];
        const cv::Point2f b = c[(i + 2) % 4] - c[(i + 1) % 4];
        const double z = static_cast<double>(a.x) * b.y - static_cast<double>(a.y) * b.x;
        if (!std::isfinite(z) || z == 0 || (sign != 0 && (z > 0) != (sign > 0))) {
            return false;
        }
        sign = z;
    }
    return true;
}

cv::Point2f apply_homography(const cv::Matx33d& H, const cv::Point2f& q)
{
    const double w = H(2, 0) * q.x + H(2, 1) * q.y + H(2, 2);
    if (std::abs(w) < kTinyW) {
        return {std::numeric_limits<float>::infinity(), std::numeric_limits<float>::infinity()};
    }
    return {static_cast<float>((H(0, 0) * q.x + H(0, 1) * q.y + H(0, 2)) / w),
        static_cast<float>((H(1, 0) * q.x + H(1, 1) * q.y + H(1, 2)) / w)};
}

double transfer_distance_px(const cv::Matx33d& H, const cv::Point2f& q, const cv::Point2f& p)
{
    const cv::Point2f m = apply_homography(H, q);
    if (!std::isfinite(m.x) || !std::isfinite(m.y)) {
        return std::numeric_limits<double>::infinity();
    }
    return std::hypot(static_cast<double>(m.x - p.x), static_cast<double>(m.y - p.y));
}

OutlierFilterResult filter_outliers(std::span<const cv::Point2f> p_w, std::span<const cv::Point2f> tracked,
    double threshold_px, std::span<float> distance_px, std::span<uint8_t> inlier, cv::Mat& ransac_mask)
{
    OutlierFilterResult r;
    const std::size_t n = p_w.size();
    if (tracked.size() != n || distance_px.size() < n || inlier.size() < n) {
        return r;
    }
    for (std::size_t i = 0; i < n; ++i) {
        inlier[i] = 0;
        distance_px[i] = std::numeric_limits<float>::infinity();
    }
    if (static_cast<int>(n) < kMinPoints || !(threshold_px > 0)) {
        return r;
    }
    const cv::Mat src(static_cast<int>(n), 1, CV_32FC2, const_cast<cv::Point2f*>(p_w.data()));
    const cv::Mat dst(static_cast<int>(n), 1, CV_32FC2, const_cast<cv::Point2f*>(tracked.data()));
    const cv::Mat H = cv::findHomography(src, dst, cv::RANSAC, threshold_px, ransac_mask, kRansacIterations,
        kRansacConfidence);
    if (H.empty()) {
        return r;
    }
    r.H_cam_from_obj = cv::Matx33d(H);
    r.ok = true;
    for (std::size_t i = 0; i < n; ++i) {
        const double d = transfer_distance_px(r.H_cam_from_obj, p_w[i], tracked[i]);
        distance_px[i] = static_cast<float>(d);
        if (d < threshold_px) {
            inlier[i] = 1;
            ++r.inliers;
        }
    }
    if (r.inliers < kMinPoints) {
        r.ok = false;
    }
    return r;
}

} // namespace ocellus::sar
