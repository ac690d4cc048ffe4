// Camera and projector pose and the projection image (Lee and Jang 2018, section II); see pose.h.

#include "sar/pose.h"

#include <opencv2/calib3d.hpp>
#include <opencv2/imgproc.hpp>

#include <algorithm>
#include <cmath>
#include <limits>

namespace ocellus::sar {

namespace {
constexpr int kMinPoints = 4;
constexpr double kPnpConfidence = 0.99;
constexpr int kMaxProjectorSide = 8192;
constexpr double kMinDepthW = 1e-9; // content corners at or behind the projector: warp the whole image
} // namespace

bool PoseParams::valid(std::string* why) const
{
    if (!(K_cam(0, 0) > 0 && K_cam(1, 1) > 0)) {
        *why = "camera matrix needs positive focal lengths";
        return false;
    }
    if (!(world_per_object_px > 0)) {
        *why = "world units per object pixel must be positive";
        return false;
    }
    if (ransac_iterations < 1 || !(reprojection_px > 0)) {
        *why = "PnP RANSAC needs iterations >= 1 and a positive reprojection error";
        return false;
    }
    if (!dist_cam.empty() && dist_cam.size() != 4 && dist_cam.size() != 5 && dist_cam.size() != 8) {
        *why = "camera distortion needs 4, 5 or 8 coefficients, not " + std::to_string(dist_cam.size());
        return false;
    }
    return true;
}

bool PoseEstimator::configure(const PoseParams& params, int max_points, std::string* why)
{
    if (!params.valid(why)) {
        return false;
    }
    if (max_points < kMinPoints) {
        *why = "pose needs room for at least 4 points";
        return false;
    }
    params_ = params;
    K_ = cv::Mat(params.K_cam).clone();
    dist_ = params.dist_cam.empty() ? cv::Mat() : cv::Mat(params.dist_cam, true).reshape(1, 1);
    object_.reserve(static_cast<std::size_t>(max_points));
    image_.reserve(static_cast<std::size_t>(max_points));
    inliers_.reserve(static_cast<std::size_t>(max_points));
    rvec_ = cv::Mat::zeros(3, 1, CV_64F);
    tvec_ = cv::Mat::zeros(3, 1, CV_64F);
    return true;
}

bool PoseEstimator::estimate(std::span<const cv::Point2f> p_w, std::span<const cv::Point2f> tracked,
    RigidTransform* T_cam_from_world)
{
    if (p_w.size() != tracked.size() || static_cast<int>(p_w.size()) < kMinPoints ||
        p_w.size() > object_.capacity()) {
        return false;
    }
    object_.clear();
    image_.clear();
    const double s = params_.world_per_object_px;
    for (std::size_t i = 0; i < p_w.size(); ++i) {
        object_.emplace_back(static_cast<float>(p_w[i].x * s), static_cast<float>(p_w[i].y * s), 0.0f);
        image_.push_back(tracked[i]);
    }
    const bool ok = cv::solvePnPRansac(object_, image_, K_, dist_, rvec_, tvec_, false, params_.ransac_iterations,
        static_cast<float>(params_.reprojection_px), kPnpConfidence, inliers_, cv::SOLVEPNP_IPPE);
    if (!ok) {
        return false;
    }
    cv::Matx33d R;
    cv::Rodrigues(rvec_, R);
    T_cam_from_world->R = R;
    T_cam_from_world->t = cv::Vec3d(tvec_.at<double>(0), tvec_.at<double>(1), tvec_.at<double>(2));
    return true;
}

bool RendererParams::valid(std::string* why) const
{
    if (projector_width < 1 || projector_height < 1 || projector_width > kMaxProjectorSide ||
        projector_height > kMaxProjectorSide) {
        *why = "projector size must be 1..8192 px on each side";
        return false;
    }
    if (!(K_proj(0, 0) > 0 && K_proj(1, 1) > 0)) {
        *why = "projector matrix needs positive focal lengths";
        return false;
    }
    if (object_px.width < 1 || object_px.height < 1) {
        *why = "renderer needs the object image size";
        return false;
    }
    if (!(world_per_object_px > 0)) {
        *why = "world units per object pixel must be positive";
        return false;
    }
    return true;
}

bool ProjectionRenderer::configure(const RendererParams& params, std::string* why)
{
    if (!params.valid(why)) {
        return false;
    }
    params_ = params;
    image_.create(params.projector_height, params.projector_width, CV_8UC3);
    image_.setTo(cv::Scalar::all(0));
    return true;
}

cv::Matx33d ProjectionRenderer::H_proj_from_content(const RigidTransform& T_cam_from_world, cv::Size content) const
{
    const RigidTransform T = params_.T_proj_from_cam * T_cam_from_world;
    // World point on z = 0: (X, Y) -> K_p [r1 r2 t] (X, Y, 1).
    const cv::Matx33d Rt(T.R(0, 0), T.R(0, 1), T.t[0], T.R(1, 0), T.R(1, 1), T.t[1], T.R(2, 0), T.R(2, 1), T.t[2]);
    // Content pixel (u, v) -> object pixel -> world (origin at the object's centre).
    const double sx = static_cast<double>(params_.object_px.width) / std::max(1, content.width);
    const double sy = static_cast<double>(params_.object_px.height) / std::max(1, content.height);
    const double w = params_.world_per_object_px;
    const cv::Matx33d world_from_content(sx * w, 0, -0.5 * params_.object_px.width * w, 0, sy * w,
        -0.5 * params_.object_px.height * w, 0, 0, 1);
    return params_.K_proj * Rt * world_from_content;
}

cv::Matx33d ProjectionRenderer::render(const cv::Mat& content, const RigidTransform& T_cam_from_world)
{
    const cv::Matx33d H = H_proj_from_content(T_cam_from_world, content.size());
    const cv::Rect whole(0, 0, image_.cols, image_.rows);
    if (content.type() != CV_8UC3) {
        image_.setTo(cv::Scalar::all(0));
        drawn_ = cv::Rect();
        return H;
    }
    // Only the box the content lands in is warped (the rest of the projector image stays black): the
    // content grown by one pixel (what bilinear sampling reaches) mapped by H, plus a pixel.
    bool in_front = true;
    double x0 = std::numeric_limits<double>::max();
    double y0 = x0;
    double x1 = -x0;
    double y1 = -x0;
    const double cw = content.cols + 1.0;
    const double ch = content.rows + 1.0;
    for (const cv::Point2d c : {cv::Point2d(-1, -1), cv::Point2d(cw, -1), cv::Point2d(cw, ch), cv::Point2d(-1, ch)}) {
        const double w = H(2, 0) * c.x + H(2, 1) * c.y + H(2, 2);
        if (!(w > kMinDepthW)) {
            in_front = false;
            break;
        }
        const double x = (H(0, 0) * c.x + H(0, 1) * c.y + H(0, 2)) / w;
        const double y = (H(1, 0) * c.x + H(1, 1) * c.y + H(1, 2)) / w;
        x0 = std::min(x0, x);
        y0 = std::min(y0, y);
        x1 = std::max(x1, x);
        y1 = std::max(y1, y);
    }
    cv::Rect box = whole;
    if (in_front) {
        const auto clampi = [](double v) { return static_cast<int>(std::clamp(v, -1e6, 1e6)); };
        box = cv::Rect(cv::Point(clampi(std::floor(x0)) - 1, clampi(std::floor(y0)) - 1),
                  cv::Point(clampi(std::ceil(x1)) + 2, clampi(std::ceil(y1)) + 2)) &
            whole;
    }
    if (drawn_.area() > 0) {
        image_(drawn_).setTo(cv::Scalar::all(0));
    }
    if (box.area() > 0) {
        const cv::Matx33d shifted = cv::Matx33d(1, 0, -box.x, 0, 1, -box.y, 0, 0, 1) * H;
        cv::Mat dst = image_(box);
        cv::warpPerspective(content, dst, cv::Mat(shifted), box.size(), cv::INTER_LINEAR, cv::BORDER_CONSTANT);
    }
    drawn_ = box;
    return H;
}

} // namespace ocellus::sar
