#pragma once
// Tracking step of Lee and Jang's multithreaded planar-object tracker (ETRI Journal 40(2), 2018,
// Table 1): per frame, pyramidal Lucas-Kanade tracking of the scene features (OpenCV's
// calcOpticalFlowPyrLK on pyramids built once per frame), the new features of a finished detection step
// moved into this frame (eq. 9-10, detection.h) with duplicates dropped, the outlier filter (Table 2,
// outlier_filter.h) with the adaptive threshold (Table 3, adaptive_threshold.h), and PnP for the camera
// pose (pose.h). Each scene feature keeps the index of the object feature p_w it was matched to, an id
// (ascending, never reused) and a threshold slot. The detection step itself is not called here: the
// caller asks detection_due(), runs Detector::detect on a copy of grey() (now or on another thread),
// calls detection_started() on the frame it copied, and hands the result to a later track() call.
// A fit with fewer than 8 inliers, or whose object outline is not convex, leaves the image by more than
// an image size, covers less than 0.2 % or more than 4 images, or changed its area by 1.5x or more since
// the previous frame, or moved a corner by more than max_corner_jump object diagonals, is reported as not tracking (the caller holds the last outline); after 3 such frames in a row the
// features are dropped and tracking restarts from the next detection.
// LK results are checked forward-backward (Kalal et al.'s median-flow test, an addition to the paper):
// a feature tracked back to more than lk_forward_backward_px from where it started is dropped.
// Before LK each grey frame is scaled to a fixed mean level (normalize_brightness), an addition to the
// paper against its sudden lighting changes. New features of a detection are first checked for
// duplicates at eq. 10's positions, and only the remaining ones are refined by LK from frame l's
// pyramid (copied at detection_started(), not rebuilt) to this frame. After a loss the detection's own
// fit at frame l is the reference outline of the corner-jump test, and detection_quad() offers the last
// outline, grown, as the detector's search region. Filter modes: Adaptive (the paper), Fixed (t_nor stays at t0 / s, never updated), None (no feature
// is removed by distance; the object homography is still a RANSAC fit, as HFT does without the
// paper's filter). All buffers are sized at configure(); OpenCV's LK, RANSAC and PnP allocate small
// internal buffers per call (a known limit). Not thread-safe; one tracker per camera.

#include "core/image.h"
#include "sar/adaptive_threshold.h"
#include "sar/detection.h"
#include "sar/pose.h"

#include <opencv2/core/mat.hpp>

#include <array>
#include <cstdint>
#include <span>
#include <string>
#include <vector>

namespace ocellus::sar {

enum class FilterMode : uint8_t { Adaptive, Fixed, None };

// The outline test's limits: corners within reach_images image sizes around the image, area at most
// max_area_images images (a mosaic tracked as the object is larger than the view).
struct OutlineLimits {
    double reach_images = 1.0;
    double max_area_images = 4.0;
};

struct PlanarTrackerParams {
    int image_width = 0;
    int image_height = 0;
    int max_features = 600;
    int max_new_features = 2000; // largest detection result accepted
    int min_tracked = 100; // fewer tracked features: detection is due
    int detect_interval_frames = 30; // detection is due at least this often (0: only on low count)
    int lk_window_px = 11;
    int lk_levels = 3;
    int lk_iterations = 20;
    double lk_epsilon = 0.03;
    double lk_forward_backward_px = 1.0; // drop features that do not track back within this (0: off)
    double duplicate_px = 4.0; // a new feature this close to a tracked one is a duplicate
    // A fit whose corner moved more than this many object diagonals since the previous frame is not
    // tracking (0: off).
    double max_corner_jump = 0.15;
    int search_frames = 30; // detection_quad(): frames after a loss the last outline is searched
    double search_grow = 1.6; // detection_quad(): its growth about the centre after a loss
    // Scale each grey frame to a fixed mean level before LK (LK assumes constant brightness; a sudden
    // global lighting change otherwise moves every feature).
    bool normalize_brightness = true;
    FilterMode filter = FilterMode::Adaptive;
    OutlineLimits outline;
    AdaptiveThresholdParams threshold;
    double no_filter_ransac_px = 3.0; // FilterMode::None: the object homography's RANSAC threshold
    bool estimate_pose = true;
    PoseParams pose;
    bool valid(std::string* why) const;
};

struct TrackTimes {
    double lk_ms = 0;
    double transfer_ms = 0;
    double filter_ms = 0;
    double threshold_ms = 0;
    double pnp_ms = 0;
};

struct TrackResult {
    int64_t frame_index = -1;
    bool tracking = false; // the object homography is valid this frame
    int features = 0; // tracked after the filter
    int lk_lost = 0; // dropped by LK this frame
    int outliers = 0; // dropped by the filter this frame
    int added = 0; // new features from a detection result this frame
    int duplicates = 0;
    double threshold_px = 0;
    double t_nor = 0;
    double object_diagonal_px = 0;
    cv::Matx33d H_cam_from_obj = cv::Matx33d::eye();
    std::array<cv::Point2f, 4> corners_px{}; // TL, TR, BR, BL
    bool pose_ok = false;
    RigidTransform T_cam_from_world;
    TrackTimes times;
};

// The outline test above (convex, near the image, sane area, area ratio to `previous_area_px2` when
// that is positive); exposed for the evaluation's baselines.
bool plausible_outline(const std::array<cv::Point2f, 4>& corners_px, double previous_area_px2, cv::Size image);
bool plausible_outline(const std::array<cv::Point2f, 4>& corners_px, double previous_area_px2, cv::Size image,
    const OutlineLimits& limits);

class PlanarTracker {
public:
    bool configure(const PlanarTrackerParams& params, const ObjectModel* model, std::string* why);
    void reset();
    // The object changed to `model` whose pixels are the old model's shifted by `shift_px` (a mosaic
    // that grew: panorama.h). The tracked features keep tracking, their object points move with it;
    // a started detection is void (its result refers to the old model: do not hand it to track()).
    // The model must outlive the tracker's use of it, as configure()'s.
    bool rebase(const ObjectModel* model, cv::Point2f shift_px, std::string* why);
    // One frame. `arrived` is a detection result that finished for this frame (or nullptr).
    const TrackResult& track(const ImageView& frame, const DetectionResult* arrived);
    // True when a detection step should start on the current frame (and none is pending).
    bool detection_due() const;
    // The caller copied grey() of the current frame for a detection; remembers the tracked points.
    void detection_started();
    // The caller gave up on the started detection (a live worker was busy).
    void detection_cancelled() { pending_ = false; }
    bool detection_pending() const { return pending_; }
    const cv::Mat& grey() const { return grey_; }
    // The object outline of the current frame when tracking (for the detector's mask), else empty.
    std::span<const cv::Point2f> predicted_quad() const;
    // Where a detection should look: the predicted outline when tracking; after a loss, for
    // search_frames frames, the last outline grown by search_grow about its centre (an occluded or
    // blurred object is found more often among ORB features of its own region than of the whole
    // frame); else empty (the whole frame).
    std::span<const cv::Point2f> detection_quad() const;
    std::span<const cv::Point2f> points() const { return pts_; }
    // The features the outlier filter dropped on the last frame, where LK had them (empty when the
    // fit failed or the filter is off).
    std::span<const cv::Point2f> outlier_points() const { return outlier_pts_; }
    const TrackResult& last() const { return result_; }
    int rejected_results() const { return rejected_results_; }

private:
    void add_detection(const DetectionResult& det);
    void compact(std::span<const uint8_t> keep);
    int take_slot();

    PlanarTrackerParams params_;
    const ObjectModel* model_ = nullptr;
    AdaptiveThreshold threshold_;
    PoseEstimator pose_;
    cv::Mat grey_;
    std::vector<cv::Mat> pyr_prev_;
    std::vector<cv::Mat> pyr_cur_;
    bool have_prev_ = false;
    std::vector<cv::Point2f> pts_;
    std::vector<cv::Point2f> next_;
    std::vector<cv::Point2f> objp_;
    std::vector<uint64_t> id_;
    std::vector<int> slot_;
    std::vector<uint8_t> status_;
    std::vector<cv::Point2f> back_;
    std::vector<uint8_t> back_status_;
    std::vector<float> err_;
    std::vector<float> dist_;
    std::vector<uint8_t> keep_;
    std::vector<cv::Point2f> outlier_pts_;
    std::vector<int> free_slots_;
    cv::Mat ransac_mask_;
    // Detection bookkeeping (eq. 9-10).
    bool pending_ = false;
    int64_t snap_frame_ = -1;
    std::vector<uint64_t> snap_id_;
    std::vector<cv::Point2f> snap_pts_;
    std::vector<cv::Point2f> new_k_;
    std::vector<uint8_t> new_keep_;
    std::vector<cv::Point2f> scratch_l_;
    std::vector<cv::Point2f> scratch_k_;
    cv::Mat snap_grey_; // frame l
    std::vector<cv::Mat> snap_pyr_; // frame l's pyramid, copied at detection_started()
    std::vector<cv::Mat> snap_full_; // its buffers with borders
    std::vector<cv::Point2f> lk_from_;
    std::vector<cv::Point2f> lk_to_;
    std::vector<uint8_t> lk_status_;
    std::vector<float> lk_err_;
    std::vector<int> refine_idx_;
    std::vector<uint8_t> refine_keep_;
    std::array<cv::Point2f, 4> quad_{};
    std::array<cv::Point2f, 4> search_{};
    bool have_quad_ = false;
    int64_t last_tracked_frame_ = -1;
    std::array<cv::Point2f, 4> obj_corners_{};
    uint64_t next_id_ = 1;
    int64_t frame_index_ = -1;
    int64_t last_detection_frame_ = -1;
    double s_px_ = 0;
    int failed_frames_ = 0;
    double area_px2_ = 0; // the object's image area at the last tracked frame
    int rejected_results_ = 0;
    TrackResult result_;
};

} // namespace ocellus::sar
