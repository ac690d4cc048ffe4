#pragma once
// Detection step of Lee and Jang 2018, section III.2 (Fig. 6, eq. 9-10). The object model holds the
// object features p_w found once with ORB on the object image (origin at its centre, z = 0). The
// detector finds ORB features on a camera frame l, matches them to the object's descriptors (Hamming,
// nearest neighbour with Lowe's ratio test) and keeps the matches consistent with one homography
// (RANSAC), giving new scene features with their object index. It is slow (tens of ms) and is called
// by the caller, on whichever thread it likes, on a copy of frame l; nothing in it is shared with the
// tracker. When the result arrives at frame k, transfer_to_frame() maps the new points into frame k
// with the homography between the features tracked at both l and k (eq. 9: p_k = H p_l, eq. 10:
// p'_new = H p_new), and reject_duplicates() drops new points closer than a threshold to a tracked one.
// When fewer than 4 features are common to l and k, the transfer assumes no motion (identity), which is
// exact for l = k; the tracker (planar_tracker.h) then tracks the new points from frame l's pyramid
// to frame k's instead (start-up, after a loss).
// Addition to the paper, against its few features under occlusion: ORB alone gives a few dozen inliers
// on a partly covered object, too few to carry the tracker through the next occlusion. The object model
// also holds up to `object_corners` Shi-Tomasi corners of the object image (after the ORB features in
// p_w, without descriptors). With `verified_points` > 0, detect() projects them into frame l by the
// ORB fit, aligns each one by Lucas-Kanade between the object image warped by that fit and frame l,
// and keeps the ones that converge within verify_px, track back (forward-backward) and whose patch
// correlates with the object's (normalised cross-correlation >= min_ncc: a hand or a projected pattern
// over the point does not). The fit itself (H_cam_from_obj) stays the ORB one. Limits: ORB's own
// allocations happen inside detect(); the detector is not for the frame path.

#include <opencv2/core/mat.hpp>
#include <opencv2/core/matx.hpp>
#include <opencv2/core/types.hpp>
#include <opencv2/features2d.hpp>

#include <cstdint>
#include <span>
#include <string>
#include <vector>

namespace ocellus::sar {

struct DetectorParams {
    int object_features = 1000; // ORB features on the object image
    int scene_features = 1500; // ORB features on a camera frame
    float scale_factor = 1.2f;
    int levels = 8;
    int fast_threshold = 12;
    double ratio = 0.8; // Lowe's ratio test
    double verify_px = 6.0; // RANSAC threshold of the geometric check
    int min_matches = 8;
    int object_corners = 1500; // Shi-Tomasi corners of the object image added to the model (0: none)
    int verified_points = 0; // at most this many model corners verified into a result (0: ORB only)
    double min_ncc = 0.7; // a verified corner's patch correlation with the warped object
    bool valid(std::string* why) const;
};

struct ObjectModel {
    cv::Size size_px; // object image size
    std::vector<cv::Point2f> p_w; // object pixels, origin at the image centre
    cv::Mat descriptors; // one ORB row per ORB feature, the first orb_features entries of p_w
    int orb_features = 0; // p_w[0..orb_features) are ORB features (0: all are), the rest corners
    cv::Mat grey; // the object image, for the verification of corners
    // The object's corners TL, TR, BR, BL in p_w's frame.
    std::vector<cv::Point2f> corners() const;
};

// Builds the model from the object's image (grey or BGR); false with a reason when it has too few
// features. `mask` (optional, 8-bit, the image's size): features only where it is non-zero.
bool build_object_model(const cv::Mat& object_image, const DetectorParams& params, ObjectModel* model,
    std::string* why, const cv::Mat& mask = cv::Mat());

struct DetectionResult {
    int64_t frame_index = -1; // l
    std::vector<cv::Point2f> points_px; // in frame l
    std::vector<int> object_index; // into ObjectModel::p_w
    int keypoints = 0;
    int matches = 0;
    cv::Matx33d H_cam_from_obj = cv::Matx33d::eye(); // the geometric check's fit (valid when ok())
    bool ok() const { return frame_index >= 0 && !points_px.empty(); }
};

class Detector {
public:
    bool configure(const DetectorParams& params, const ObjectModel* model, std::string* why);
    // Detects on frame l (grey). `roi_quad` (4 corners, may be empty) limits detection to the object's
    // predicted outline, grown by `roi_margin_px`.
    void detect(const cv::Mat& grey, int64_t frame_index, std::span<const cv::Point2f> roi_quad,
        DetectionResult* out);

private:
    DetectorParams params_;
    const ObjectModel* model_ = nullptr;
    cv::Ptr<cv::ORB> orb_;
    cv::BFMatcher matcher_{cv::NORM_HAMMING};
    std::vector<cv::KeyPoint> keypoints_;
    cv::Mat descriptors_;
    cv::Mat mask_;
    std::vector<std::vector<cv::DMatch>> knn_;
    std::vector<cv::Point2f> obj_pts_;
    std::vector<cv::Point2f> scene_pts_;
    std::vector<int> obj_idx_;
    cv::Mat inlier_mask_;
    // Corner verification scratch.
    cv::Mat warped_;
    std::vector<cv::Point2f> guess_;
    std::vector<cv::Point2f> aligned_;
    std::vector<cv::Point2f> back_;
    std::vector<uint8_t> status_;
    std::vector<uint8_t> back_status_;
    std::vector<float> err_;
    std::vector<int> corner_idx_;
    void verify_corners(const cv::Mat& grey, DetectionResult* out);
};

// Eq. 9-10: H_k_from_l from the features tracked at both frames (matched by id; both id lists
// ascending), then new points from frame l into frame k. Returns the number of common features used
// (0: identity was used). `scratch_l` and `scratch_k` are caller-owned.
int transfer_to_frame(std::span<const uint64_t> ids_l, std::span<const cv::Point2f> pts_l,
    std::span<const uint64_t> ids_k, std::span<const cv::Point2f> pts_k, std::span<const cv::Point2f> new_l,
    std::span<cv::Point2f> new_k, std::vector<cv::Point2f>& scratch_l, std::vector<cv::Point2f>& scratch_k,
    cv::Matx33d* H_k_from_l);

// keep[i] = 0 when candidate i is closer than min_distance_px to any tracked point (or outside
// `bounds`), 1 otherwise. Returns the number kept.
int reject_duplicates(std::span<const cv::Point2f> candidates, std::span<const cv::Point2f> tracked,
    double min_distance_px, cv::Rect2f bounds, std::span<uint8_t> keep);

} // namespace ocellus::sar
