// The outlier filter (Table 2), the transfer of new features from frame l to frame k by the homography
// of the features tracked at both (eq. 9-10), duplicate rejection, pose and the projection homography.

#include "sar/detection.h"
#include "sar/outlier_filter.h"
#include "sar/pose.h"

#include <doctest/doctest.h>
#include <opencv2/calib3d.hpp>
#include <opencv2/imgproc.hpp>

#include <cmath>
#include <cstdint>
#include <vector>

using namespace ocellus::sar;

namespace {

std::vector<cv::Point2f> grid(int nx, int ny, float step, cv::Point2f origin)
{
    std::vector<cv::Point2f> pts;
    for (int y = 0; y < ny; ++y) {
        for (int x = 0; x < nx; ++x) {
            pts.emplace_back(origin.x + x * step, origin.y + y * step);
        }
    }
    return pts;
}

} // namespace

TEST_CASE("outlier filter: corrupted features are outliers, the homography is the true one")
{
    struct Case {
        const char* name;
        cv::Matx33d H;
    };
    const Case cases[] = {
        {"translation", cv::Matx33d(1, 0, 320, 0, 1, 240, 0, 0, 1)},
        {"similarity", cv::Matx33d(0.8 * std::cos(0.3), -0.8 * std::sin(0.3), 300, 0.8 * std::sin(0.3),
                           0.8 * std::cos(0.3), 250, 0, 0, 1)},
        {"perspective", cv::Matx33d(0.9, 0.1, 310, -0.05, 0.85, 230, 2e-4, -1e-4, 1)},
    };
    const std::vector<cv::Point2f> p_w = grid(10, 6, 20.0f, {-90, -50});
    for (const Case& c : cases) {
        CAPTURE(c.name);
        std::vector<cv::Point2f> tracked;
        for (const cv::Point2f& q : p_w) {
            tracked.push_back(apply_homography(c.H, q));
        }
        std::vector<bool> corrupted(p_w.size(), false);
        for (std::size_t i = 3; i < p_w.size(); i += 6) { // 10 of 60 moved by 6..15 px (an occluder)
            tracked[i] += cv::Point2f(6.0f + static_cast<float>(i % 10), -4.0f);
            corrupted[i] = true;
        }
        std::vector<float> d(p_w.size());
        std::vector<uint8_t> inlier(p_w.size());
        cv::Mat mask;
        const OutlierFilterResult r = filter_outliers(p_w, tracked, 3.0, d, inlier, mask);
        REQUIRE(r.ok);
        CHECK(r.inliers == 50);
        for (std::size_t i = 0; i < p_w.size(); ++i) {
            CHECK(static_cast<bool>(inlier[i]) == !corrupted[i]);
            if (!corrupted[i]) {
                CHECK(d[i] < 1e-2);
            } else {
                CHECK(d[i] > 6.0);
            }
        }
        const cv::Point2f probe(55, -33);
        const cv::Point2f a = apply_homography(r.H_cam_from_obj, probe);
        const cv::Point2f b = apply_homography(c.H, probe);
        CHECK(std::hypot(a.x - b.x, a.y - b.y) < 1e-2);
    }
}

TEST_CASE("outlier filter: fewer than 4 features or no threshold is no fit")
{
    const std::vector<cv::Point2f> p = {{0, 0}, {1, 0}, {0, 1}};
    std::vector<float> d(3);
    std::vector<uint8_t> inlier(3, 1);
    cv::Mat mask;
    CHECK_FALSE(filter_outliers(p, p, 3.0, d, inlier, mask).ok);
    CHECK(inlier[0] == 0);
    const std::vector<cv::Point2f> q = grid(3, 3, 10.0f, {0, 0});
    std::vector<float> d9(9);
    std::vector<uint8_t> in9(9);
    CHECK_FALSE(filter_outliers(q, q, 0.0, d9, in9, mask).ok);
}

TEST_CASE("transfer to frame k by the homography of the features tracked at l and k (eq. 9-10)")
{
    const cv::Matx33d H_k_from_l(0.98, 0.05, 12, -0.04, 1.01, -7, 1e-5, 2e-5, 1);
    std::vector<uint64_t> ids_l;
    const std::vector<cv::Point2f> pts_l = grid(6, 5, 30.0f, {100, 80});
    for (std::size_t i = 0; i < pts_l.size(); ++i) {
        ids_l.push_back(10 + i);
    }
    // At k: every other feature survived, plus two newer ones with higher ids.
    std::vector<uint64_t> ids_k;
    std::vector<cv::Point2f> pts_k;
    for (std::size_t i = 0; i < pts_l.size(); i += 2) {
        ids_k.push_back(ids_l[i]);
        pts_k.push_back(apply_homography(H_k_from_l, pts_l[i]));
    }
    ids_k.push_back(1000);
    pts_k.emplace_back(5, 5);
    ids_k.push_back(1001);
    pts_k.emplace_back(600, 5);
    const std::vector<cv::Point2f> new_l = {{50, 60}, {250, 200}, {400, 120}};
    std::vector<cv::Point2f> new_k(3);
    std::vector<cv::Point2f> sa;
    std::vector<cv::Point2f> sb;
    cv::Matx33d H;
    CHECK(transfer_to_frame(ids_l, pts_l, ids_k, pts_k, new_l, new_k, sa, sb, &H) == 15);
    for (std::size_t i = 0; i < new_l.size(); ++i) {
        const cv::Point2f want = apply_homography(H_k_from_l, new_l[i]);
        CHECK(std::hypot(new_k[i].x - want.x, new_k[i].y - want.y) < 1e-2);
    }
    // Fewer than four common features: identity.
    const std::vector<uint64_t> few = {ids_l[0], ids_l[2], ids_l[4]};
    const std::vector<cv::Point2f> few_pts(3, cv::Point2f(1, 1));
    CHECK(transfer_to_frame(ids_l, pts_l, few, few_pts, new_l, new_k, sa, sb, &H) == 0);
    CHECK(new_k[1] == new_l[1]);
}

TEST_CASE("duplicate rejection against tracked points and among the new ones")
{
    const std::vector<cv::Point2f> tracked = {{10, 10}, {50, 50}};
    const std::vector<cv::Point2f> candidates = {
        {11, 10}, // 1 px from a tracked point
        {30, 30}, // free
        {50, 53.9f}, // 3.9 px: duplicate at 4 px
        {50, 54.1f}, // 4.1 px: kept
        {30.5f, 30}, // 0.5 px from candidate 1, which was kept first
        {-1, 5}, // outside the image
        {200, 100}, // free
    };
    std::vector<uint8_t> keep(candidates.size());
    const int kept = reject_duplicates(candidates, tracked, 4.0, cv::Rect2f(0, 0, 639, 479), keep);
    CHECK(kept == 3);
    const std::vector<uint8_t> want = {0, 1, 0, 1, 0, 0, 1};
    CHECK(keep == want);
}

TEST_CASE("PnP on the plane recovers the pose; the projector homography maps the content's corners")
{
    const cv::Matx33d K(500, 0, 320, 0, 500, 240, 0, 0, 1);
    cv::Matx33d R;
    cv::Rodrigues(cv::Vec3d(0.2, -0.3, 0.1), R);
    const cv::Vec3d t(0.05, -0.02, 1.5);
    const double world_per_px = 0.002; // a 200 x 150 px object is 0.4 x 0.3 m
    const std::vector<cv::Point2f> p_w = grid(8, 6, 25.0f, {-90, -65});
    std::vector<cv::Point2f> img;
    for (const cv::Point2f& q : p_w) {
        const cv::Vec3d X = R * cv::Vec3d(q.x * world_per_px, q.y * world_per_px, 0) + t;
        const cv::Vec3d u = K * X;
        img.emplace_back(static_cast<float>(u[0] / u[2]), static_cast<float>(u[1] / u[2]));
    }
    PoseParams pp;
    pp.K_cam = K;
    pp.world_per_object_px = world_per_px;
    PoseEstimator est;
    std::string why;
    REQUIRE(est.configure(pp, 64, &why));
    RigidTransform T;
    REQUIRE(est.estimate(p_w, img, &T));
    CHECK(cv::norm(T.t - t) < 1e-3);
    CHECK(cv::norm(T.R - R) < 1e-3);

    // With the projector at the camera (X = identity, K_p = K), content corners land where the
    // object's corners are seen.
    RendererParams rp;
    rp.projector_width = 640;
    rp.projector_height = 480;
    rp.K_proj = K;
    rp.object_px = cv::Size(200, 150);
    rp.world_per_object_px = world_per_px;
    ProjectionRenderer renderer;
    REQUIRE(renderer.configure(rp, &why));
    const cv::Mat content(75, 100, CV_8UC3, cv::Scalar(0, 0, 255));
    const cv::Matx33d H = renderer.render(content, T);
    const cv::Point2f c = apply_homography(H, {100, 75}); // content's far corner = object's (100, 75)
    const cv::Vec3d X = R * cv::Vec3d(100 * world_per_px, 75 * world_per_px, 0) + t;
    const cv::Vec3d u = K * X;
    CHECK(std::hypot(c.x - u[0] / u[2], c.y - u[1] / u[2]) < 1e-2);
    // The rendered image is red inside the object's outline and black far outside.
    const cv::Point2f centre = apply_homography(H, {50, 37.5f});
    CHECK(renderer.image().at<cv::Vec3b>(cvRound(centre.y), cvRound(centre.x)) == cv::Vec3b(0, 0, 255));
    CHECK(renderer.image().at<cv::Vec3b>(2, 2) == cv::Vec3b(0, 0, 0));
    RendererParams bad = rp;
    bad.projector_width = 0;
    CHECK_FALSE(renderer.configure(bad, &why));
    CHECK(why.find("projector size") != std::string::npos);
}

TEST_CASE("the renderer warps only the content's box: the same image as a full warp, the old one cleared")
{
    const cv::Matx33d K(500, 0, 320, 0, 500, 240, 0, 0, 1);
    RendererParams rp;
    rp.projector_width = 640;
    rp.projector_height = 480;
    rp.K_proj = K;
    rp.object_px = cv::Size(200, 150);
    rp.world_per_object_px = 0.002;
    ProjectionRenderer renderer;
    std::string why;
    REQUIRE(renderer.configure(rp, &why));
    cv::Mat content(75, 100, CV_8UC3);
    cv::randu(content, cv::Scalar::all(0), cv::Scalar::all(255));
    struct Case {
        const char* name;
        cv::Vec3d rvec;
        cv::Vec3d t;
    };
    const Case cases[] = {
        {"centred", {0.2, -0.3, 0.1}, {0.05, -0.02, 1.5}},
        {"near, turned", {0.5, 0.2, 1.0}, {-0.1, 0.05, 0.6}},
        {"half outside the image", {0.0, 0.1, -0.2}, {0.45, 0.1, 1.2}},
        {"far", {-0.2, 0.0, 0.3}, {0.0, 0.0, 4.0}},
    };
    for (const Case& c : cases) {
        CAPTURE(c.name);
        RigidTransform T;
        cv::Rodrigues(c.rvec, T.R);
        T.t = c.t;
        const cv::Matx33d H = renderer.render(content, T);
        cv::Mat full;
        cv::warpPerspective(content, full, cv::Mat(H), cv::Size(640, 480), cv::INTER_LINEAR, cv::BORDER_CONSTANT);
        cv::Mat diff;
        cv::absdiff(renderer.image(), full, diff);
        double worst = 0;
        cv::minMaxLoc(diff.reshape(1), nullptr, &worst);
        CHECK(worst <= 1.0); // rounding of the shifted homography at most
        CHECK(cv::countNonZero(diff.reshape(1) > 1) == 0);
    }
}
