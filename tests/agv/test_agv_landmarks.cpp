// Self-similar landmarks: the paint and its decoding, detection across range in rendered images, on
// walls and on the floor, with the ID and the triangulated position.

#include "agv/landmarks.h"
#include "scene_renderer.h"

#include <doctest/doctest.h>
#include <opencv2/imgcodecs.hpp>

#include <cmath>
#include <cstdlib>
#include <numbers>

using namespace ocellus::agv;

namespace {

sim::Scene wall_scene(double range_m, double lateral_m, int id)
{
    sim::Scene s;
    s.max_x_m = range_m;
    s.min_x_m = -2.0;
    s.min_y_m = -4.0;
    s.max_y_m = 4.0;
    s.seed = 7 + static_cast<uint32_t>(id);
    s.map.landmarks.push_back(sim::wall_landmark(id, range_m, lateral_m, 0.5, std::numbers::pi));
    return s;
}

void dump(const char* name, const cv::Mat& img)
{
    if (const char* dir = std::getenv("OCELLUS_AGV_DUMP")) {
        cv::imwrite(std::string(dir) + "/" + name + ".png", img);
    }
}

} // namespace

TEST_CASE("landmark paint: six bars widening by sqrt(2), dark first, and the bar code below")
{
    const LandmarkDesign d;
    // Bar edges at s = (2^(k/2) - 1) / 7.
    for (int k = 0; k < kLandmarkBars; ++k) {
        const double s0 = (std::exp2(0.5 * k) - 1.0) / 7.0;
        const double s1 = (std::exp2(0.5 * (k + 1)) - 1.0) / 7.0;
        CHECK(landmark_paint(d, 0, 0.5 * (s0 + s1), 0.0) == (k % 2 == 0 ? 0 : 1));
    }
    CHECK(landmark_paint(d, 0, -0.01, 0.0) == -1);
    CHECK(landmark_paint(d, 0, 0.5, -0.2) == -1);
    struct Case {
        int id;
        int cells[kLandmarkCodeCells];
    };
    const Case cases[] = {{0, {0, 1, 1, 1, 1, 1}}, {15, {0, 0, 0, 0, 0, 1}}, {9, {0, 0, 1, 1, 0, 1}},
        {6, {0, 1, 0, 0, 1, 1}}};
    for (const Case& c : cases) {
        for (int cell = 0; cell < kLandmarkCodeCells; ++cell) {
            CHECK(landmark_paint(d, c.id, (cell + 0.5) / kLandmarkCodeCells, 0.25) == c.cells[cell]);
        }
    }
}

TEST_CASE("wall landmarks are found and decoded from 0.8 to 6 m, with their position")
{
    const StereoCamera cam;
    LandmarkDetector det;
    std::string why;
    REQUIRE(det.configure(cam, LandmarkParams{}, &why));
    struct Case {
        double range_m;
        double lateral_m;
        int id;
    };
    const Case cases[] = {{0.8, 0.0, 5}, {1.2, 0.3, 10}, {2.0, -0.5, 3}, {3.0, 0.8, 12}, {4.0, -1.0, 9},
        {5.0, 0.5, 6}, {6.0, 0.0, 15}, {6.0, -1.2, 1}};
    for (const Case& c : cases) {
        CAPTURE(c.range_m);
        CAPTURE(c.id);
        const sim::Scene scene = wall_scene(c.range_m, c.lateral_m, c.id);
        sim::RenderedPair r;
        sim::render(scene, cam, Pose2D{}, false, &r);
        REQUIRE(sim::landmark_visible(scene, cam, Pose2D{}, scene.map.landmarks[0], r, nullptr));
        dump(("wall_" + std::to_string(c.id)).c_str(), r.left);
        const auto found = det.process(r.left, r.disparity_q4, r.valid);
        REQUIRE(found.size() == 1);
        CHECK(found[0].id == c.id);
        CHECK(found[0].p_vehicle_m[0] == doctest::Approx(c.range_m).epsilon(0.02));
        CHECK(std::abs(found[0].p_vehicle_m[1] - c.lateral_m) < 0.02 * c.range_m + 0.01);
        CHECK(found[0].width_m == doctest::Approx(scene.map.design.width_m).epsilon(0.1));
    }
}

TEST_CASE("floor landmarks are found and decoded at 1.2 to 2.5 m")
{
    const StereoCamera cam;
    LandmarkDetector det;
    std::string why;
    REQUIRE(det.configure(cam, LandmarkParams{}, &why));
    for (const double range_m : {1.2, 1.8, 2.5}) {
        CAPTURE(range_m);
        sim::Scene scene = wall_scene(8.0, 0.0, 0);
        scene.map.landmarks = {sim::floor_landmark(11, range_m, 0.2, std::numbers::pi)};
        sim::RenderedPair r;
        sim::render(scene, cam, Pose2D{}, false, &r);
        dump(("floor_" + std::to_string(static_cast<int>(range_m * 10))).c_str(), r.left);
        const auto found = det.process(r.left, r.disparity_q4, r.valid);
        REQUIRE(found.size() == 1);
        CHECK(found[0].id == 11);
        CHECK(found[0].range_m == doctest::Approx(range_m).epsilon(0.05));
    }
}

TEST_CASE("plain texture, edges and lines give no landmark")
{
    const StereoCamera cam;
    LandmarkDetector det;
    std::string why;
    REQUIRE(det.configure(cam, LandmarkParams{}, &why));
    sim::Scene scene = wall_scene(4.0, 0.0, 0);
    scene.map.landmarks.clear();
    scene.map.lines = {{{0.5, -0.3}, {4.0, -0.3}, 0.05}, {{1.5, -2.0}, {1.5, 2.0}, 0.05}};
    scene.boxes = {{{2.0, 0.4}, {0.3, 0.3, 0.4}, 0.3, 60}};
    sim::RenderedPair r;
    sim::render(scene, cam, Pose2D{}, false, &r);
    CHECK(det.process(r.left, r.disparity_q4, r.valid).empty());
}

TEST_CASE("landmark parameters are checked")
{
    LandmarkParams p;
    std::string why;
    CHECK(p.valid(&why));
    p.min_window_px = 8;
    CHECK_FALSE(p.valid(&why));
    CHECK(why.find("min_window_px") != std::string::npos);
}
