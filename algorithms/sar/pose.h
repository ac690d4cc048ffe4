#pragma once
// Pose and projection image of Lee and Jang 2018, section II. The camera extrinsics X_w
// (T_cam_from_world) come from PnP with RANSAC between the object features p_w, lifted to the plane
// z = 0 with the origin at the object image's centre and scaled to world units, and their tracked
// positions (OpenCV's solvePnPRansac, IPPE on the plane). The projector pose is X X_w with X the
// calibrated T_proj_from_cam (eq. 6). The projection image I_p = M_p X X_w I_w (eq. 8) is, for a planar
// object, the homography K_p [r1 r2 t] of the projector pose composed with the map from the content
// image's pixels to the object plane; ProjectionRenderer warps the content into a projector-sized image
// allocated once at configure(). Limits: lens distortion of the projector is ignored; the content image
// is stretched over the whole object.

#include <opencv2/core/mat.hpp>
#include <opencv2/core/matx.hpp>
#include <opencv2/core/types.hpp>

#include <span>
#include <string>
#include <vector>

namespace ocellus::sar {

struct RigidTransform {
    cv::Matx33d R = cv::Matx33d::eye();
    cv::Vec3d t = {0, 0, 0};
    RigidTransform operator*(const RigidTransform& o) const { return {R * o.R, R * o.t + t}; }
};

struct PoseParams {
    cv::Matx33d K_cam = cv::Matx33d::eye();
    std::vector<double> dist_cam; // OpenCV order, empty: none
    double world_per_object_px = 1.0; // world units (m) per object image pixel
    int ransac_iterations = 50;
    double reprojection_px = 3.0;
    bool valid(std::string* why) const;
};

class PoseEstimator {
public:
    bool configure(const PoseParams& params, int max_points, std::string* why);
    // p_w in object pixels (origin at the centre); false when PnP fails or < 4 points.
    bool estimate(std::span<const cv::Point2f> p_w, std::span<const cv::Point2f> tracked,
        RigidTransform* T_cam_from_world);

private:
    PoseParams params_;
    cv::Mat K_;
    cv::Mat dist_;
    std::vector<cv::Point3f> object_;
    std::vector<cv::Point2f> image_;
    std::vector<int> inliers_;
    cv::Mat rvec_;
    cv::Mat tvec_;
};

struct RendererParams {
    int projector_width = 0;
    int projector_height = 0;
    cv::Matx33d K_proj = cv::Matx33d::eye();
    RigidTransform T_proj_from_cam; // X
    cv::Size object_px; // object image size (p_w's frame)
    double world_per_object_px = 1.0;
    bool valid(std::string* why) const;
};

class ProjectionRenderer {
public:
    bool configure(const RendererParams& params, std::string* why);
    // The homography from content pixels (content of size `content`) to projector pixels.
    cv::Matx33d H_proj_from_content(const RigidTransform& T_cam_from_world, cv::Size content) const;
    // Renders `content` (BGR or grey) for the pose into image(); returns the homography used. Only the
    // box the content lands in is warped and the previous one cleared: the same image as a full warp.
    cv::Matx33d render(const cv::Mat& content, const RigidTransform& T_cam_from_world);
    const cv::Mat& image() const { return image_; }

private:
    RendererParams params_;
    cv::Mat image_;
    cv::Rect drawn_; // where the last content was warped (cleared before the next)
};

} // namespace ocellus::sar
