#pragma once
// Outlier filter of Lee and Jang 2018, Table 2: the homography H from the object features p_w (object
// image pixels, origin at the image centre) to their tracked positions p_i is fitted by RANSAC with the
// current distance threshold; each feature's distance d_i = |p_i - H p_w,i| is computed and the feature
// is an inlier when d_i is below the threshold. OpenCV's findHomography does the RANSAC and refines H
// on its inliers (Levenberg-Marquardt). Needs at least 4 features; fewer, or a degenerate fit, gives
// ok = false and every feature an outlier. The caller owns every buffer (sized once); OpenCV's RANSAC
// itself allocates small internal buffers, a known limit.

#include <opencv2/core/mat.hpp>
#include <opencv2/core/matx.hpp>
#include <opencv2/core/types.hpp>

#include <array>
#include <cstdint>
#include <span>

namespace ocellus::sar {

struct OutlierFilterResult {
    bool ok = false;
    cv::Matx33d H_cam_from_obj = cv::Matx33d::eye();
    int inliers = 0;
};

// p_w and tracked have the same length n; distance_px and inlier must hold at least n entries.
// ransac_mask is scratch the caller keeps between calls.
OutlierFilterResult filter_outliers(std::span<const cv::Point2f> p_w, std::span<const cv::Point2f> tracked,
    double threshold_px, std::span<float> distance_px, std::span<uint8_t> inlier, cv::Mat& ransac_mask);

// |p - H q| for one point; infinity when H sends q to infinity.
double transfer_distance_px(const cv::Matx33d& H, const cv::Point2f& q, const cv::Point2f& p);
cv::Point2f apply_homography(const cv::Matx33d& H, const cv::Point2f& q);
// The quadrilateral c[0..3] is convex, in either winding, and not degenerate (finite, no zero turn).
bool convex_quad(const std::array<cv::Point2f, 4>& c);

} // namespace ocellus::sar
