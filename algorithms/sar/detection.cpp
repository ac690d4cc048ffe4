// Detection step and the transfer of its result (Lee and Jang 2018, section III.2, eq. 9-10); see
// detection.h.

#include "sar/detection.h"

#include "sar/outlier_filter.h"

#include <opencv2/calib3d.hpp>
#include <opencv2/imgproc.hpp>
#include <opencv2/video/tracking.hpp>

#include <algorithm>
#include <cmath>

namespace ocellus::sar {

namespace {
constexpr int kMinPoints = 4;
constexpr int kMinObjectFeatures = 8;
constexpr double kRoiMarginPx = 16.0;
constexpr double kTransferRansacPx = 3.0;
constexpr int kOrbEdgeThreshold = 15;
constexpr int kOrbPatchSize = 31;
constexpr double kCornerQuality = 0.01; // Shi-Tomasi quality level of the object's corners
constexpr double kCornerSpacingPx = 5.0;
constexpr int kVerifyWindowPx = 15;
constexpr int kVerifyLevels = 2;
constexpr int kVerifyIterations = 20;
constexpr double kVerifyEpsilon = 0.03;
constexpr double kVerifyBackPx = 1.0; // forward-backward limit of a verified corner
constexpr int kNccHalfPx = 4; // 9 x 9 patches
constexpr int kVerifyMarginPx = kVerifyWindowPx;

// Normalised cross-correlation of the (2h+1)^2 patches of a at pa and b at pb (integer centres).
double patch_ncc(const cv::Mat& a, cv::Point pa, const cv::Mat& b, cv::Point pb, int h)
{
    double sa = 0;
    double sb = 0;
    double saa = 0;
    double sbb = 0;
    double sab = 0;
    for (int dy = -h; dy <= h; ++dy) {
        const uint8_t* ra = a.ptr<uint8_t>(pa.y + dy) + pa.x;
        const uint8_t* rb = b.ptr<uint8_t>(pb.y + dy) + pb.x;
        for (int dx = -h; dx <= h; ++dx) {
            const double x = ra[dx];
            const double y = rb[dx];
            sa += x;
            sb += y;
            saa += x * x;
            sbb += y * y;
            sab += x * y;
        }
    }
    const double n = (2.0 * h + 1) * (2.0 * h + 1);
    const double va = saa - sa * sa / n;
    const double vb = sbb - sb * sb / n;
    if (!(va > 1e-6 && vb > 1e-6)) {
        return 0;
    }
    return (sab - sa * sb / n) / std::sqrt(va * vb);
}
} // namespace

bool DetectorParams::valid(std::string* why) const
{
    if (object_features < kMinObjectFeatures || scene_features < kMinObjectFeatures) {
        *why = "ORB feature counts must be at least 8";
        return false;
    }
    if (!(scale_factor > 1.0f) || levels < 1) {
        *why = "ORB needs a scale factor above 1 and at least one level";
        return false;
    }
    if (fast_threshold < 1 || !(ratio > 0 && ratio <= 1) || !(verify_px > 0) || min_matches < kMinPoints) {
        *why = "detector needs fast threshold >= 1, ratio in (0, 1], verify_px > 0, min_matches >= 4";
        return false;
    }
    if (object_corners < 0 || verified_points < 0 || !(min_ncc > -1 && min_ncc <= 1)) {
        *why = "detector object_corners and verified_points must be >= 0, min_ncc in (-1, 1]";
        return false;
    }
    return true;
}

std::vector<cv::Point2f> ObjectModel::corners() const
{
    const float hw = 0.5f * static_cast<float>(size_px.width);
    const float hh = 0.5f * static_cast<float>(size_px.height);
    return {{-hw, -hh}, {hw, -hh}, {hw, hh}, {-hw, hh}};
}

bool build_object_model(const cv::Mat& object_image, const DetectorParams& params, ObjectModel* model,
    std::string* why, const cv::Mat& mask)
{
    if (!params.valid(why)) {
        return false;
    }
    if (object_image.empty() || (object_image.type() != CV_8UC1 && object_image.type() != CV_8UC3)) {
        *why = "object image must be a non-empty 8-bit grey or BGR image";
        return false;
    }
    if (!mask.empty() && (mask.type() != CV_8UC1 || mask.size() != object_image.size())) {
        *why = "object mask must be an 8-bit image of the object image's size";
        return false;
    }
    cv::Mat grey;
    if (object_image.channels() == 3) {
        cv::cvtColor(object_image, grey, cv::COLOR_BGR2GRAY);
    } else {
        grey = object_image;
    }
    cv::Ptr<cv::ORB> orb = cv::ORB::create(params.object_features, params.scale_factor, params.levels,
        kOrbEdgeThreshold, 0, 2, cv::ORB::HARRIS_SCORE, kOrbPatchSize, params.fast_threshold);
    std::vector<cv::KeyPoint> kp;
    orb->detectAndCompute(grey, mask, kp, model->descriptors);
    if (static_cast<int>(kp.size()) < kMinObjectFeatures) {
        *why = "object image has only " + std::to_string(kp.size()) + " ORB features (needs 8)";
        return false;
    }
    model->size_px = grey.size();
    model->p_w.clear();
    const float cx = 0.5f * static_cast<float>(grey.cols);
    const float cy = 0.5f * static_cast<float>(grey.rows);
    for (const cv::KeyPoint& k : kp) {
        model->p_w.emplace_back(k.pt.x - cx, k.pt.y - cy);
    }
    model->orb_features = static_cast<int>(kp.size());
    model->grey = grey.clone();
    if (params.object_corners > 0) {
        std::vector<cv::Point2f> corners;
        cv::goodFeaturesToTrack(grey, corners, params.object_corners, kCornerQuality, kCornerSpacingPx,
            mask);
        for (const cv::Point2f& c : corners) {
            model->p_w.emplace_back(c.x - cx, c.y - cy);
        }
    }
    return true;
}

bool Detector::configure(const DetectorParams& params, const ObjectModel* model, std::string* why)
{
    if (!params.valid(why)) {
        return false;
    }
    const int orb = model == nullptr ? 0 : (model->orb_features > 0 ? model->orb_features : static_cast<int>(model->p_w.size()));
    if (model == nullptr || model->p_w.empty() || model->descriptors.rows != orb ||
        orb > static_cast<int>(model->p_w.size())) {
        *why = "detector needs a built object model";
        return false;
    }
    if (params.verified_points > 0 && (model->grey.empty() || model->grey.size() != model->size_px)) {
        *why = "corner verification needs the object image in the model (build_object_model keeps it)";
        return false;
    }
    params_ = params;
    model_ = model;
    orb_ = cv::ORB::create(params.scene_features, params.scale_factor, params.levels, kOrbEdgeThreshold, 0, 2,
        cv::ORB::HARRIS_SCORE, kOrbPatchSize, params.fast_threshold);
    return true;
}

void Detector::detect(const cv::Mat& grey, int64_t frame_index, std::span<const cv::Point2f> roi_quad,
    DetectionResult* out)
{
    out->frame_index = frame_index;
    out->points_px.clear();
    out->object_index.clear();
    out->keypoints = 0;
    out->matches = 0;
    if (orb_.empty() || grey.empty() || grey.type() != CV_8UC1) {
        return;
    }
    cv::Mat mask; // empty: the whole frame
    if (roi_quad.size() == 4) {
        // Grow the quad about its centroid by the margin.
        cv::Point2f c(0, 0);
        for (const cv::Point2f& p : roi_quad) {
            c += p * 0.25f;
        }
        cv::Point poly[4];
        for (int i = 0; i < 4; ++i) {
            const cv::Point2f d = roi_quad[static_cast<std::size_t>(i)] - c;
            const double len = std::hypot(d.x, d.y);
            const double grow = len > 0 ? (len + kRoiMarginPx) / len : 1.0;
            poly[i] = cv::Point(cvRound(c.x + d.x * grow), cvRound(c.y + d.y * grow));
        }
        mask_.create(grey.size(), CV_8UC1);
        mask_.setTo(cv::Scalar::all(0));
        cv::fillConvexPoly(mask_, poly, 4, cv::Scalar::all(255));
        mask = mask_;
    }
    orb_->detectAndCompute(grey, mask, keypoints_, descriptors_);
    out->keypoints = static_cast<int>(keypoints_.size());
    if (keypoints_.size() < static_cast<std::size_t>(params_.min_matches)) {
        return;
    }
    knn_.clear(); // knnMatch appends
    matcher_.knnMatch(descriptors_, model_->descriptors, knn_, 2);
    obj_pts_.clear();
    scene_pts_.clear();
    obj_idx_.clear();
    for (const std::vector<cv::DMatch>& m : knn_) {
        if (m.size() == 2 && m[0].distance < params_.ratio * m[1].distance) {
            scene_pts_.push_back(keypoints_[static_cast<std::size_t>(m[0].queryIdx)].pt);
            obj_pts_.push_back(model_->p_w[static_cast<std::size_t>(m[0].trainIdx)]);
            obj_idx_.push_back(m[0].trainIdx);
        }
    }
    out->matches = static_cast<int>(scene_pts_.size());
    if (static_cast<int>(scene_pts_.size()) < params_.min_matches) {
        return;
    }
    const cv::Mat H = cv::findHomography(obj_pts_, scene_pts_, cv::RANSAC, params_.verify_px, inlier_mask_);
    if (H.empty()) {
        return;
    }
    int kept = 0;
    for (std::size_t i = 0; i < scene_pts_.size(); ++i) {
        kept += inlier_mask_.at<uint8_t>(static_cast<int>(i)) != 0;
    }
    if (kept < params_.min_matches) {
        return;
    }
    out->H_cam_from_obj = cv::Matx33d(H);
    for (std::size_t i = 0; i < scene_pts_.size(); ++i) {
        if (inlier_mask_.at<uint8_t>(static_cast<int>(i)) != 0) {
            out->points_px.push_back(scene_pts_[i]);
            out->object_index.push_back(obj_idx_[i]);
        }
    }
    if (params_.verified_points > 0 && model_->orb_features > 0 &&
        static_cast<int>(model_->p_w.size()) > model_->orb_features) {
        verify_corners(grey, out);
    }
}

void Detector::verify_corners(const cv::Mat& grey, DetectionResult* out)
{
    // The object image as the ORB fit says it appears in frame l.
    const double cx = 0.5 * model_->size_px.width;
    const double cy = 0.5 * model_->size_px.height;
    const cv::Matx33d H = out->H_cam_from_obj * cv::Matx33d(1, 0, -cx, 0, 1, -cy, 0, 0, 1);
    cv::warpPerspective(model_->grey, warped_, cv::Mat(H), grey.size(), cv::INTER_LINEAR, cv::BORDER_CONSTANT);
    guess_.clear();
    corner_idx_.clear();
    const float lo = static_cast<float>(kVerifyMarginPx);
    const float hi_x = static_cast<float>(grey.cols - 1 - kVerifyMarginPx);
    const float hi_y = static_cast<float>(grey.rows - 1 - kVerifyMarginPx);
    for (int j = model_->orb_features; j < static_cast<int>(model_->p_w.size()); ++j) {
        const cv::Point2f q = apply_homography(out->H_cam_from_obj, model_->p_w[static_cast<std::size_t>(j)]);
        if (q.x >= lo && q.y >= lo && q.x <= hi_x && q.y <= hi_y) {
            guess_.push_back(q);
            corner_idx_.push_back(j);
        }
    }
    if (guess_.empty()) {
        return;
    }
    const cv::Size win(kVerifyWindowPx, kVerifyWindowPx);
    const cv::TermCriteria crit(cv::TermCriteria::COUNT | cv::TermCriteria::EPS, kVerifyIterations, kVerifyEpsilon);
    aligned_.assign(guess_.begin(), guess_.end());
    cv::calcOpticalFlowPyrLK(warped_, grey, guess_, aligned_, status_, err_, win, kVerifyLevels, crit,
        cv::OPTFLOW_USE_INITIAL_FLOW);
    back_.assign(guess_.begin(), guess_.end());
    cv::calcOpticalFlowPyrLK(grey, warped_, aligned_, back_, back_status_, err_, win, kVerifyLevels, crit,
        cv::OPTFLOW_USE_INITIAL_FLOW);
    const double v2 = params_.verify_px * params_.verify_px;
    const double b2 = kVerifyBackPx * kVerifyBackPx;
    int added = 0;
    for (std::size_t i = 0; i < guess_.size() && added < params_.verified_points; ++i) {
        if (status_[i] == 0 || back_status_[i] == 0) {
            continue;
        }
        const cv::Point2f d = aligned_[i] - guess_[i];
        const cv::Point2f e = back_[i] - guess_[i];
        if (static_cast<double>(d.x) * d.x + static_cast<double>(d.y) * d.y > v2 ||
            static_cast<double>(e.x) * e.x + static_cast<double>(e.y) * e.y > b2) {
            continue;
        }
        const cv::Point pa(cvRound(guess_[i].x), cvRound(guess_[i].y));
        const cv::Point pb(cvRound(aligned_[i].x), cvRound(aligned_[i].y));
        if (pb.x < kNccHalfPx || pb.y < kNccHalfPx || pb.x >= grey.cols - kNccHalfPx || pb.y >= grey.rows - kNccHalfPx) {
            continue;
        }
        if (patch_ncc(warped_, pa, grey, pb, kNccHalfPx) < params_.min_ncc) {
            continue;
        }
        out->points_px.push_back(aligned_[i]);
        out->object_index.push_back(corner_idx_[i]);
        ++added;
    }
}

int transfer_to_frame(std::span<const uint64_t> ids_l, std::span<const cv::Point2f> pts_l,
    std::span<const uint64_t> ids_k, std::span<const cv::Point2f> pts_k, std::span<const cv::Point2f> new_l,
    std::span<cv::Point2f> new_k, std::vector<cv::Point2f>& scratch_l, std::vector<cv::Point2f>& scratch_k,
    cv::Matx33d* H_k_from_l)
{
    scratch_l.clear();
    scratch_k.clear();
    std::size_t a = 0;
    std::size_t b = 0;
    while (a < ids_l.size() && b < ids_k.size()) {
        if (ids_l[a] == ids_k[b]) {
            scratch_l.push_back(pts_l[a++]);
            scratch_k.push_back(pts_k[b++]);
        } else if (ids_l[a] < ids_k[b]) {
            ++a;
        } else {
            ++b;
        }
    }
    cv::Matx33d H = cv::Matx33d::eye();
    int used = 0;
    if (static_cast<int>(scratch_l.size()) >= kMinPoints) {
        const cv::Mat h = cv::findHomography(scratch_l, scratch_k, cv::RANSAC, kTransferRansacPx);
        if (!h.empty()) {
            H = cv::Matx33d(h);
            used = static_cast<int>(scratch_l.size());
        }
    }
    const std::size_t n = std::min(new_l.size(), new_k.size());
    for (std::size_t i = 0; i < n; ++i) {
        new_k[i] = apply_homography(H, new_l[i]);
    }
    if (H_k_from_l != nullptr) {
        *H_k_from_l = H;
    }
    return used;
}

int reject_duplicates(std::span<const cv::Point2f> candidates, std::span<const cv::Point2f> tracked,
    double min_distance_px, cv::Rect2f bounds, std::span<uint8_t> keep)
{
    const double d2 = min_distance_px * min_distance_px;
    int kept = 0;
    const std::size_t n = std::min(candidates.size(), keep.size());
    for (std::size_t i = 0; i < n; ++i) {
        const cv::Point2f& c = candidates[i];
        bool ok = std::isfinite(c.x) && std::isfinite(c.y) && bounds.contains(c);
        for (std::size_t j = 0; ok && j < tracked.size(); ++j) {
            const double dx = c.x - tracked[j].x;
            const double dy = c.y - tracked[j].y;
            ok = dx * dx + dy * dy >= d2;
        }
        // Candidates among themselves: the first one of a close pair wins.
        for (std::size_t j = 0; ok && j < i; ++j) {
            if (keep[j] != 0) {
                const double dx = c.x - candidates[j].x;
                const double dy = c.y - candidates[j].y;
                ok = dx * dx + dy * dy >= d2;
            }
        }
        keep[i] = ok ? 1 : 0;
        kept += ok;
    }
    return kept;
}

} // namespace ocellus::sar
