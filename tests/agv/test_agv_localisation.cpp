// Position from three landmarks and from one landmark plus the yaw, correction acceptance by the stereo
// error model, odometry integration, and the whole navigator on rendered frames.

#include "agv/localisation.h"
#include "agv/navigator.h"
#include "alloc_counter.h"
#include "scene_renderer.h"

#include <doctest/doctest.h>

#include <cmath>
#include <numbers>
#include <vector>

using namespace ocellus;
using namespace ocellus::agv;

namespace {

AgvMap square_map()
{
    AgvMap m;
    m.landmarks = {{1, {3.0, 0.0, 0.5}, false, std::numbers::pi}, {2, {3.0, 2.0, 0.5}, false, std::numbers::pi},
        {3, {0.0, 3.0, 0.5}, false, -0.5 * std::numbers::pi}, {4, {-2.0, -3.0, 0.5}, false, 0.5 * std::numbers::pi}};
    return m;
}

LandmarkFix fix_of(const Pose2D& pose, const MapLandmark& lm)
{
    const cv::Vec2d p = pose.to_vehicle({lm.position_m[0], lm.position_m[1]});
    return {lm.id, std::hypot(p[0], p[1]), std::atan2(p[1], p[0]), p[0]};
}

} // namespace

TEST_CASE("three or more landmarks give the position and the yaw")
{
    const AgvMap map = square_map();
    const Pose2D poses[] = {{0.0, 0.0, 0.0}, {0.5, -0.4, 0.3}, {-1.0, 1.2, -2.0}, {1.5, 1.0, 3.0}};
    for (const Pose2D& truth : poses) {
        CAPTURE(truth.x_m);
        std::vector<LandmarkFix> fixes;
        for (const MapLandmark& lm : map.landmarks) {
            fixes.push_back(fix_of(truth, lm));
        }
        Pose2D est;
        double rms = 1.0;
        for (std::size_t n : {std::size_t{3}, std::size_t{4}}) {
            REQUIRE(pose_from_landmarks(std::span(fixes).first(n), map, &est, &rms));
            CHECK(est.x_m == doctest::Approx(truth.x_m).epsilon(1e-6).scale(1.0));
            CHECK(est.y_m == doctest::Approx(truth.y_m).epsilon(1e-6).scale(1.0));
            CHECK(std::abs(wrap_angle_rad(est.yaw_rad - truth.yaw_rad)) < 1e-6);
            CHECK(rms < 1e-6);
        }
        // Ranges 2 cm off: the position stays within a few centimetres.
        for (std::size_t i = 0; i < fixes.size(); ++i) {
            fixes[i].range_m += (i % 2 == 0) ? 0.02 : -0.02;
        }
        REQUIRE(pose_from_landmarks(fixes, map, &est, &rms));
        CHECK(std::hypot(est.x_m - truth.x_m, est.y_m - truth.y_m) < 0.06);
        // Two landmarks are not enough.
        CHECK_FALSE(pose_from_landmarks(std::span(fixes).first(2), map, &est, &rms));
    }
    // Collinear landmarks are degenerate.
    AgvMap line;
    line.landmarks = {{1, {1.0, 0.0, 0.5}, false, 0.0}, {2, {2.0, 0.0, 0.5}, false, 0.0}, {3, {3.0, 0.0, 0.5}, false, 0.0}};
    const Pose2D p{0.0, -1.0, 0.0};
    const LandmarkFix f[] = {fix_of(p, line.landmarks[0]), fix_of(p, line.landmarks[1]), fix_of(p, line.landmarks[2])};
    Pose2D est;
    CHECK_FALSE(pose_from_landmarks(f, line, &est, nullptr));
}

TEST_CASE("one landmark and the yaw give the position")
{
    const AgvMap map = square_map();
    const Pose2D truth{0.4, -0.3, 0.2};
    for (const MapLandmark& lm : map.landmarks) {
        Pose2D est;
        REQUIRE(pose_from_landmark_and_yaw(fix_of(truth, lm), map, truth.yaw_rad, &est));
        CHECK(est.x_m == doctest::Approx(truth.x_m));
        CHECK(est.y_m == doctest::Approx(truth.y_m));
    }
    Pose2D est;
    CHECK_FALSE(pose_from_landmark_and_yaw({9, 1.0, 0.0, 1.0}, map, 0.0, &est)); // not in the map
}

TEST_CASE("a correction is accepted only when it is below the stereo error at that distance")
{
    const StereoCamera cam; // f B = 63 px m
    const StereoErrorModel err; // 0.5 px disparity, 1 px column
    PoseFilterParams fp;
    fp.gate_sigmas = 3.0;
    struct Case {
        double depth_m;
        double correction_m;
        bool accepted;
    };
    // 3 sigma: 1 m: 2.4 cm, 2 m: 9.5 cm, 6 m: 86 cm.
    const Case cases[] = {{1.0, 0.01, true}, {1.0, 0.05, false}, {2.0, 0.05, true}, {2.0, 0.2, false},
        {6.0, 0.5, true}, {6.0, 1.0, false}};
    for (const Case& c : cases) {
        CAPTURE(c.depth_m);
        CAPTURE(c.correction_m);
        PoseFilter f;
        std::string why;
        REQUIRE(f.configure(fp, &why));
        f.reset({0.0, 2.0, 0.0}, 0);
        // Drive 1 m so the odometry is uncertain enough for the correction to pull.
        for (int i = 0; i <= 100; ++i) {
            f.predict({i * 100000000LL, 0.1, 0.0});
        }
        const Pose2D before = f.pose();
        const double sigma = err.position_sigma_m(cam, c.depth_m);
        CHECK(f.correct_position({before.x_m + c.correction_m, before.y_m}, sigma) == c.accepted);
        if (c.accepted) {
            CHECK(f.pose().x_m > before.x_m);
            CHECK(f.pose().x_m <= before.x_m + c.correction_m);
        } else {
            CHECK(f.pose().x_m == before.x_m);
        }
    }
    CHECK(err.depth_sigma_m(cam, 2.0) == doctest::Approx(4.0 * 0.5 / 63.0));
}

TEST_CASE("odometry integration: a full circle comes back to the start")
{
    PoseFilter f;
    std::string why;
    REQUIRE(f.configure(PoseFilterParams{}, &why));
    f.reset({1.0, -1.0, 0.5}, 0);
    const double omega = 0.5;
    const int steps = 400;
    const double period_s = 2.0 * std::numbers::pi / omega;
    for (int i = 0; i <= steps; ++i) {
        f.predict({static_cast<int64_t>(period_s * 1e9 * i / steps), 0.3, omega});
    }
    CHECK(f.pose().x_m == doctest::Approx(1.0).epsilon(1e-6));
    CHECK(f.pose().y_m == doctest::Approx(-1.0).epsilon(1e-6));
    CHECK(std::abs(wrap_angle_rad(f.pose().yaw_rad - 0.5)) < 1e-6);
    CHECK(f.position_var_m2() > 0.0);
}

TEST_CASE("navigator: landmarks (frame A) and lines (frame B) pull a wrong pose back, obstacles every frame")
{
    StereoCamera cam;
    cam.width_px = 320;
    cam.height_px = 240;
    cam.f_px = 262.5;
    cam.cx_px = 159.5;
    cam.cy_px = 119.5;
    sim::Scene scene;
    scene.min_x_m = -3.0;
    scene.max_x_m = 3.0;
    scene.map.landmarks = {sim::wall_landmark(7, 3.0, -0.3, 0.5, std::numbers::pi)};
    scene.map.lines = {{{-2.5, -0.45}, {2.5, -0.45}, 0.05}, {{2.2, -2.5}, {2.2, 2.5}, 0.05}};
    scene.boxes = {{{1.5, 0.5}, {0.3, 0.4, 0.4}, 0.0, 150}};
    AgvParams params;
    params.camera = cam;
    params.landmarks.min_window_px = 16;
    AgvNavigator nav;
    std::string why;
    REQUIRE(nav.configure(params, scene.map, &why));
    const Pose2D truth{0.0, 0.0, 0.0};
    nav.reset_pose({0.05, 0.0, 0.02}, 0); // 5 cm and 1.1 degrees off
    sim::RenderedPair r;
    sim::render(scene, cam, truth, false, &r);
    AgvOutput out;
    std::vector<OdometrySample> odo = {{0, 0.0, 0.0}};
    double x_err = 0.05;
    double yaw_err = 0.02;
    for (int frame = 0; frame < 6; ++frame) {
        odo[0].t_ns = (frame + 1) * 100000000LL;
        test::reset_allocation_count();
        test::set_allocation_counting(frame > 1);
        REQUIRE(nav.process(odo[0].t_ns, r.left, r.disparity_q4, r.valid, odo, &out, &why));
        test::set_allocation_counting(false);
        if (frame > 1) {
            CHECK(test::allocation_count() == 0);
        }
        CHECK(out.kind == (frame % 2 == 0 ? FrameKind::A_Landmarks : FrameKind::B_Lines));
        REQUIRE(out.collision.has_obstacle);
        CHECK(out.collision.distance_m == doctest::Approx(1.35).epsilon(0.04));
        if (frame % 2 == 0) {
            REQUIRE(out.landmarks.size() == 1);
            CHECK(out.landmarks[0].id == 7);
            CHECK(out.position_corrected);
            CHECK(std::abs(out.pose.x_m - truth.x_m) < x_err);
            x_err = std::abs(out.pose.x_m - truth.x_m);
        } else {
            CHECK(out.lines.found);
            CHECK(out.yaw_corrected);
            CHECK(std::abs(out.pose.yaw_rad) < yaw_err);
            yaw_err = std::abs(out.pose.yaw_rad);
        }
    }
    CHECK(x_err < 0.04); // three blends, each with a gain of about 1/3 at 3 m
    CHECK(yaw_err < 0.01);
    cv::Mat small(10, 10, CV_8UC1);
    CHECK_FALSE(nav.process(0, small, r.disparity_q4, r.valid, odo, &out, &why));
    CHECK(why.find("320x240") != std::string::npos);
}
