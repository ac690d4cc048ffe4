// Floor fit on v-disparity with outliers, floor removal, blob extraction with the 3D box and height,
// nearest obstacle in the corridor and time to collision.

#include "agv/collision.h"
#include "agv/obstacles.h"
#include "scene_renderer.h"

#include <doctest/doctest.h>
#include <opencv2/core.hpp>

#include <cmath>
#include <limits>
#include <random>

using namespace ocellus::agv;

TEST_CASE("floor fit finds the v-disparity line in spite of obstacles and noise")
{
    struct Case {
        double true_tilt_rad; // the floor the data show; the calibration says 0.15
        double true_height_m;
        double outlier_fraction;
    };
    const Case cases[] = {{0.15, 0.45, 0.0}, {0.17, 0.45, 0.2}, {0.13, 0.50, 0.3}, {0.15, 0.40, 0.4}};
    for (const Case& c : cases) {
        CAPTURE(c.outlier_fraction);
        StereoCamera cam;
        StereoCamera truth = cam;
        truth.tilt_rad = c.true_tilt_rad;
        truth.height_m = c.true_height_m;
        const FloorFit expected = calibrated_floor(truth);
        cv::Mat disp(cam.height_px, cam.width_px, CV_16SC1, cv::Scalar(-16));
        cv::Mat valid(cam.height_px, cam.width_px, CV_8UC1, cv::Scalar(0));
        std::mt19937 rng(42);
        std::uniform_real_distribution<double> uni(0.0, 1.0);
        for (int v = 0; v < cam.height_px; ++v) {
            for (int u = 0; u < cam.width_px; ++u) {
                double d = expected.disparity_px(v);
                if (u > 250 && u < 350 && v > 150 && v < 330) {
                    d = 20.0; // a box: one disparity over many rows
                } else if (uni(rng) < c.outlier_fraction) {
                    d = 1.0 + 60.0 * uni(rng);
                }
                if (d > 0.5) {
                    disp.at<int16_t>(v, u) = static_cast<int16_t>(std::lround(d * 16.0));
                    valid.at<uint8_t>(v, u) = 1;
                }
            }
        }
        FloorEstimator est;
        std::string why;
        REQUIRE(est.configure(cam, FloorParams{}, &why));
        const FloorFit f = est.fit(disp, valid);
        CHECK(f.fitted);
        CHECK(f.slope_px_per_row == doctest::Approx(expected.slope_px_per_row).epsilon(0.01));
        for (int v : {200, 300, 470}) {
            CHECK(std::abs(f.disparity_px(v) - expected.disparity_px(v)) < 0.3);
        }
        // Same input, same answer.
        CHECK(est.fit(disp, valid).offset_px == f.offset_px);
    }
}

TEST_CASE("boxes on the floor become obstacles with their distance, extent and height")
{
    struct Case {
        double x_m; // near face
        double y_m;
        double height_m;
    };
    const Case cases[] = {{1.5, 0.0, 0.15}, {2.0, 0.4, 0.30}, {3.5, -0.5, 0.60}, {4.0, 0.3, 1.0}, {5.5, 0.0, 0.5}};
    const StereoCamera cam;
    ObstacleDetector det;
    std::string why;
    REQUIRE(det.configure(cam, FloorParams{}, ObstacleParams{}, &why));
    for (const Case& c : cases) {
        CAPTURE(c.x_m);
        sim::Scene scene;
        scene.max_x_m = 9.0;
        scene.boxes = {{{c.x_m + 0.15, c.y_m}, {0.3, 0.4, c.height_m}, 0.0, 150}};
        sim::RenderedPair r;
        sim::render(scene, cam, Pose2D{}, false, &r);
        const auto obs = det.process(r.disparity_q4, r.valid);
        CHECK(det.floor().fitted);
        // The box, and maybe the far wall (beyond the depth limit it is dropped).
        const Obstacle* box = nullptr;
        for (const Obstacle& o : obs) {
            if (std::abs(o.nearest_x_m - c.x_m) < 0.5) {
                box = &o;
            }
        }
        REQUIRE(box != nullptr);
        CHECK(box->nearest_x_m == doctest::Approx(c.x_m).epsilon(0.03));
        CHECK(box->height_m == doctest::Approx(c.height_m).epsilon(0.12));
        CHECK(std::abs(box->min_y_m - (c.y_m - 0.2)) < 0.05 * c.x_m);
        CHECK(std::abs(box->max_y_m - (c.y_m + 0.2)) < 0.05 * c.x_m);
        CHECK(box->depth_m == doctest::Approx(c.x_m).epsilon(0.05)); // camera depth, tilted axis
    }
}

TEST_CASE("the floor alone, painted lines and boxes below the minimum height give no obstacle")
{
    const StereoCamera cam;
    ObstacleDetector det;
    std::string why;
    REQUIRE(det.configure(cam, FloorParams{}, ObstacleParams{}, &why));
    sim::Scene scene;
    scene.walls = false;
    scene.map.lines = {{{0.5, 0.3}, {6.0, 0.3}, 0.05}};
    scene.boxes = {{{2.5, -0.3}, {0.3, 0.3, 0.05}, 0.0, 150}};
    sim::RenderedPair r;
    sim::render(scene, cam, Pose2D{}, false, &r);
    CHECK(det.process(r.disparity_q4, r.valid).empty());
    CHECK(det.floor().fitted);
    // The renderer is deterministic: the same scene and pose give the same pixels.
    sim::RenderedPair again;
    sim::render(scene, cam, Pose2D{}, false, &again);
    CHECK(cv::norm(r.left, again.left, cv::NORM_INF) == 0.0);
    CHECK(cv::norm(r.disparity_q4, again.disparity_q4, cv::NORM_INF) == 0.0);
}

TEST_CASE("time to collision from the closing distance and from odometry, and the speed command")
{
    CollisionParams p;
    p.corridor_width_m = 0.8;
    p.ttc_slow_s = 4.0;
    p.ttc_stop_s = 1.5;
    CollisionMonitor mon;
    std::string why;
    REQUIRE(mon.configure(p, &why));
    Obstacle ahead;
    ahead.min_y_m = -0.1;
    ahead.max_y_m = 0.2;
    Obstacle aside = ahead;
    aside.min_y_m = 0.5; // outside the corridor
    aside.max_y_m = 0.9;
    aside.nearest_x_m = 0.6;
    struct Step {
        double t_s;
        double distance_m;
        double speed_mps;
        double expect_ttc_depth_s;
        double expect_ttc_odometry_s;
        SpeedCommand command;
    };
    const double inf = std::numeric_limits<double>::infinity();
    // Closing at 0.5 m/s; the odometry says 0.25 m/s (the obstacle also moves towards us).
    const Step steps[] = {{0.0, 5.0, 0.25, inf, 20.0, SpeedCommand::Normal},
        {0.1, 4.95, 0.25, 4.95 / 0.25, 19.8, SpeedCommand::Normal}, // smoothed: 0.5 * 0.5
        {0.2, 4.90, 0.25, 4.90 / 0.375, 19.6, SpeedCommand::Normal},
        {0.3, 1.5, 0.25, inf, 6.0, SpeedCommand::Normal}, // a jump: the track restarts
        {0.4, 0.9, 1.0, inf, 0.9, SpeedCommand::Stop}, {0.5, 0.35, 0.0, inf, inf, SpeedCommand::Stop},
        {0.6, 2.0, 0.6, inf, 2.0 / 0.6, SpeedCommand::Slow}};
    for (const Step& s : steps) {
        CAPTURE(s.t_s);
        ahead.nearest_x_m = s.distance_m;
        const Obstacle both[] = {aside, ahead};
        const CollisionState st = mon.process(static_cast<int64_t>(s.t_s * 1e9), both, s.speed_mps);
        REQUIRE(st.has_obstacle);
        CHECK(st.obstacle_index == 1);
        CHECK(st.distance_m == doctest::Approx(s.distance_m));
        if (std::isinf(s.expect_ttc_depth_s)) {
            CHECK(std::isinf(st.ttc_depth_s));
        } else {
            CHECK(st.ttc_depth_s == doctest::Approx(s.expect_ttc_depth_s).epsilon(0.01));
        }
        if (std::isinf(s.expect_ttc_odometry_s)) {
            CHECK(std::isinf(st.ttc_odometry_s));
        } else {
            CHECK(st.ttc_odometry_s == doctest::Approx(s.expect_ttc_odometry_s).epsilon(0.01));
        }
        CHECK(st.command == s.command);
    }
    const Obstacle only_aside[] = {aside};
    CHECK_FALSE(mon.process(700000000, only_aside, 1.0).has_obstacle);
    p.ttc_slow_s = 1.0;
    CHECK_FALSE(p.valid(&why));
    CHECK(why.find("ttc_slow_s") != std::string::npos);
}
