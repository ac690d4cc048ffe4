#pragma once
// Camera-motion compensation for the multi-target tracker (Cai, de Freitas, Little, ECCV 2006, section 3.1:
// for a panning camera the image-to-ground homography changes every frame, so that the targets' states stay
// in ground coordinates that are consistent over time, separated from the camera's motion). The global
// motion between two consecutive frames is a homography H_cur_from_prev estimated on background features: Shi-Tomasi
// corners of the previous frame outside every tracked box (the targets move on their own and would bias the estimate),
// followed into the current frame by pyramidal Lucas-Kanade, kept when the backward track returns within
// `max_forward_backward_px`, then fitted by RANSAC (reprojection threshold `ransac_threshold_px`). With
// fewer than `min_inliers` inliers the motion is taken as the identity and the frame counted as failed.
// The tracker chains it onto its ground mapping, H_ground_from_image(t) = H_ground_from_image(t-1) *
// H_cur_from_prev^-1, so the particles (and their history, which the second-order dynamics use) need no
// change.
// The image pyramids (with their derivatives) are kept from one frame to the next, so each frame builds
// one pyramid, which the forward and the backward flow share; the corners are searched on the pyramid's
// level `corner_level` (1: the image halved), a quarter of the work of the full image per level, and
// followed at full resolution.
// A pure camera rotation (a pan or tilt on a fixed tripod) maps images exactly by a homography; for a
// translating camera the background is not a plane and the fit is the dominant plane's motion.
// Limits: OpenCV's feature detector, LK and RANSAC allocate their own temporaries, so a tracker with
// motion compensation on allocates per frame inside OpenCV (the tracker's own buffers are still pre-sized).

#include "mot/colour_model.h"

#include <opencv2/core/mat.hpp>
#include <opencv2/core/matx.hpp>

#include <string>
#include <vector>

namespace ocellus::mot {

struct CameraMotionParams {
    int max_features = 300;
    double feature_quality = 0.01; // Shi-Tomasi, relative to the best corner
    double min_feature_distance_px = 7;
    int lk_window_px = 21;
    int lk_levels = 3;
    double max_forward_backward_px = 1.0;
    double ransac_threshold_px = 1.5;
    int min_inliers = 12;
    double box_margin_px = 4; // features this close to a tracked box are left out
    int corner_level = 1; // pyramid level of the corner search, 0..lk_levels (0: the full image)
    bool valid(std::string* why) const;
};

class CameraMotionEstimator {
public:
    bool configure(int width_px, int height_px, const CameraMotionParams& params, std::string* why);

    // grey: CV_8UC1 of the configured size. `exclude` are the tracked boxes of the previous frame. The
    // first call after configure() or reset() only stores the frame. Returns true when a motion was
    // estimated (else H_cur_from_prev() is the identity).
    bool estimate(const cv::Mat& grey, const Box2* exclude, int exclude_count);

    const cv::Matx33d& H_cur_from_prev() const { return H_cur_from_prev_; }
    int tracked() const { return tracked_; }
    int inliers() const { return inliers_; }
    int failures() const { return failures_; }
    void reset() { has_prev_ = false; }

private:
    CameraMotionParams p_;
    int width_ = 0;
    int height_ = 0;
    bool configured_ = false;
    bool has_prev_ = false;
    std::vector<cv::Mat> pyr_prev_; // image, derivatives per level (cv::buildOpticalFlowPyramid)
    std::vector<cv::Mat> pyr_cur_;
    cv::Mat mask_;
    cv::Mat inlier_mask_;
    std::vector<cv::Point2f> pts_prev_;
    std::vector<cv::Point2f> pts_cur_;
    std::vector<cv::Point2f> pts_back_;
    std::vector<cv::Point2f> good_prev_;
    std::vector<cv::Point2f> good_cur_;
    std::vector<uint8_t> status_;
    std::vector<uint8_t> status_back_;
    std::vector<float> err_;
    cv::Matx33d H_cur_from_prev_ = cv::Matx33d::eye();
    int tracked_ = 0;
    int inliers_ = 0;
    int failures_ = 0;
};

} // namespace ocellus::mot
