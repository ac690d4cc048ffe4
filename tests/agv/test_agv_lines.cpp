// Inverse perspective mapping against direct projections, and the heading from painted floor lines.

#include "agv/floor_lines.h"
#include "scene_renderer.h"

#include <doctest/doctest.h>
#include <opencv2/core.hpp>

#include <cmath>
#include <numbers>

using namespace ocellus::agv;

TEST_CASE("the floor homography projects floor points as the camera does")
{
    struct Case {
        double tilt_rad;
        double height_m;
    };
    const Case cams[] = {{0.0, 0.3}, {0.15, 0.45}, {0.4, 1.0}, {-0.05, 0.5}};
    const cv::Vec2d points[] = {{1.0, 0.0}, {2.0, 0.5}, {3.5, -1.2}, {0.8, 0.3}, {6.0, 2.0}};
    for (const Case& c : cams) {
        StereoCamera cam;
        cam.tilt_rad = c.tilt_rad;
        cam.height_m = c.height_m;
        const cv::Matx33d H = cam.floor_to_image();
        for (const cv::Vec2d& p : points) {
            CAPTURE(p[0]);
            const cv::Vec3d pc = cam.vehicle_to_cam({p[0], p[1], 0.0});
            REQUIRE(pc[2] > 0.0);
            const double u = cam.f_px * pc[0] / pc[2] + cam.cx_px;
            const double v = cam.f_px * pc[1] / pc[2] + cam.cy_px;
            const cv::Vec3d q = H * cv::Vec3d(p[0], p[1], 1.0);
            CHECK(q[0] / q[2] == doctest::Approx(u).epsilon(1e-9));
            CHECK(q[1] / q[2] == doctest::Approx(v).epsilon(1e-9));
            // And back: the pixel's ray meets the floor at the point.
            const cv::Vec3d back = H.inv() * cv::Vec3d(u, v, 1.0);
            CHECK(back[0] / back[2] == doctest::Approx(p[0]).epsilon(1e-9));
            CHECK(back[1] / back[2] == doctest::Approx(p[1]).epsilon(1e-9));
        }
    }
    // The camera frame round trip and the calibrated horizon row.
    const StereoCamera cam;
    const cv::Vec3d p(2.0, -0.7, 0.3);
    const cv::Vec3d rt = cam.cam_to_vehicle(cam.vehicle_to_cam(p));
    CHECK(cv::norm(rt - p) < 1e-12);
}

TEST_CASE("painted lines parallel and orthogonal to the map axes give the yaw modulo 90 degrees")
{
    const StereoCamera cam;
    FloorLineDetector det;
    std::string why;
    REQUIRE(det.configure(cam, FloorLineParams{}, &why));
    sim::Scene scene;
    scene.min_x_m = -6.0;
    scene.max_x_m = 6.0;
    scene.min_y_m = -6.0;
    scene.max_y_m = 6.0;
    scene.map.lines = {{{-5.0, 0.6}, {5.0, 0.6}, 0.05}, {{-5.0, -0.8}, {5.0, -0.8}, 0.05}, {{2.0, -5.0}, {2.0, 5.0}, 0.05},
        {{-5.0, 1.8}, {5.0, 1.8}, 0.05}};
    const double deg = std::numbers::pi / 180.0;
    for (const double yaw_deg : {-30.0, -12.0, -3.0, 0.0, 5.0, 17.0, 40.0, 95.0}) {
        CAPTURE(yaw_deg);
        const Pose2D pose{0.0, 0.0, yaw_deg * deg};
        sim::RenderedPair r;
        sim::render(scene, cam, pose, false, &r);
        const FloorLineResult res = det.process(r.left);
        REQUIRE(res.found);
        const double expected = std::remainder(yaw_deg * deg, 0.5 * std::numbers::pi);
        CHECK(std::abs(std::remainder(res.yaw_mod_quarter_rad - expected, 0.5 * std::numbers::pi)) < 0.75 * deg);
        // Resolved against a prediction within 45 degrees.
        CHECK(std::abs(wrap_angle_rad(yaw_from_lines(res.yaw_mod_quarter_rad, pose.yaw_rad + 20 * deg) - pose.yaw_rad))
            < 0.75 * deg);
    }
}

TEST_CASE("texture alone gives no line")
{
    const StereoCamera cam;
    FloorLineDetector det;
    std::string why;
    REQUIRE(det.configure(cam, FloorLineParams{}, &why));
    sim::Scene scene;
    scene.max_x_m = 8.0;
    sim::RenderedPair r;
    sim::render(scene, cam, Pose2D{}, false, &r);
    CHECK_FALSE(det.process(r.left).found);
    FloorLineParams bad;
    bad.far_m = 0.5;
    CHECK_FALSE(bad.valid(&why));
}
