// Zoom/focus models, their look-up table, and the calibration files (OpenCV YAML, ROS camera_info,
// rotation lists) with their refusals.
#include "calib/calib_io.h"
#include "calib/zoom_focus_model.h"

#include <doctest/doctest.h>

#include <cmath>
#include <cstdio>
#include <fstream>
#include <sstream>
#include <unistd.h>

using namespace ocellus::calib;

namespace {

std::string temp_path(const char* name)
{
    return "/tmp/ocellus_calib_" + std::to_string(getpid()) + "_" + name;
}

// A lens whose focal length grows with zoom and shifts a little with focus: every field a cubic.
Intrinsics lens(double z, double f)
{
    return {400 + 2.0 * z + 0.01 * z * z - 3e-5 * z * z * z + 0.5 * f, 402 + 2.0 * z + 0.01 * z * z + 0.4 * f - 1e-3 * z * f,
        320 + 0.02 * z - 0.01 * f, 240 - 0.03 * z + 1e-4 * f * f, -0.1 + 1e-4 * z - 2e-6 * z * f};
}

std::string slurp(const std::string& path)
{
    std::ifstream f(path);
    std::stringstream s;
    s << f.rdbuf();
    return s.str();
}

} // namespace

TEST_CASE("bivariate cubic fit is exact on cubic data and the LUT interpolates it")
{
    std::vector<ZoomFocusSample> samples;
    for (int z = 0; z <= 100; z += 20) {
        for (int f = 0; f <= 50; f += 10) {
            samples.push_back({static_cast<double>(z), static_cast<double>(f), lens(z, f)});
        }
    }
    ZoomFocusModel m;
    std::string why;
    REQUIRE_MESSAGE(fit_zoom_focus(samples, &m, &why), why);
    CHECK(m.rms_fx_px < 1e-9);
    for (const auto& [z, f] : {std::pair{13.0, 7.0}, std::pair{55.5, 31.25}, std::pair{99.0, 49.0}}) {
        const Intrinsics e = m.evaluate(z, f);
        const Intrinsics t = lens(z, f);
        CHECK(e.fx_px == doctest::Approx(t.fx_px).epsilon(1e-10));
        CHECK(e.cy_px == doctest::Approx(t.cy_px).epsilon(1e-10));
        CHECK(e.k1 == doctest::Approx(t.k1).epsilon(1e-8));
    }
    ZoomFocusLut lut;
    REQUIRE(lut.configure(m, 101, 51, &why));
    // On the grid nodes exact, between them within the bilinear error of a smooth cubic.
    CHECK(lut.lookup(40, 20).fx_px == doctest::Approx(lens(40, 20).fx_px).epsilon(1e-10));
    CHECK(std::abs(lut.lookup(40.5, 20.5).fx_px - lens(40.5, 20.5).fx_px) < 0.01);
    CHECK(std::abs(lut.lookup(-10, 80).fx_px - lens(0, 50).fx_px) < 1e-9); // clamped to the range

    const std::string path = temp_path("zf.yml");
    REQUIRE(write_zoom_focus_yaml(path, m, &why));
    ZoomFocusModel back;
    REQUIRE_MESSAGE(read_zoom_focus_yaml(path, &back, &why), why);
    CHECK(back.evaluate(33, 17).fx_px == doctest::Approx(m.evaluate(33, 17).fx_px).epsilon(1e-12));
    std::remove(path.c_str());
}

TEST_CASE("zoom/focus fit refuses too few or degenerate settings")
{
    std::vector<ZoomFocusSample> few;
    for (int i = 0; i < 9; ++i) {
        few.push_back({static_cast<double>(i), static_cast<double>(i % 3), lens(i, i % 3)});
    }
    ZoomFocusModel m;
    std::string why;
    CHECK_FALSE(fit_zoom_focus(few, &m, &why));
    CHECK(why.find("at least 10") != std::string::npos);
    std::vector<ZoomFocusSample> line;
    for (int i = 0; i < 12; ++i) {
        line.push_back({static_cast<double>(i), static_cast<double>(i), lens(i, i)}); // zoom = focus
    }
    CHECK_FALSE(fit_zoom_focus(line, &m, &why));
    CHECK(why.find("rank") != std::string::npos);
    ZoomFocusLut lut;
    ZoomFocusModel bad;
    bad.zoom_max = bad.zoom_min;
    CHECK_FALSE(lut.configure(bad, 10, 10, &why));
}

TEST_CASE("calibration YAML round trip and ROS camera_info export")
{
    const Intrinsics in{536.07, 536.02, 342.37, 235.54, -0.265};
    const CameraCalibration c = to_calibration(in, 640, 480, 0.409);
    const std::string path = temp_path("cam.yml");
    std::string why;
    REQUIRE_MESSAGE(write_calibration_yaml(path, c, &why), why);
    CameraCalibration back;
    REQUIRE_MESSAGE(read_calibration_yaml(path, &back, &why), why);
    CHECK(back.image_width == 640);
    CHECK(back.image_height == 480);
    CHECK(back.camera_matrix(0, 0) == 536.07);
    CHECK(back.camera_matrix(1, 2) == 235.54);
    REQUIRE(back.distortion.size() == 5);
    CHECK(back.distortion[0] == -0.265);
    CHECK(back.rms_px == 0.409);
    const std::string text = slurp(path);
    CHECK(text.find("camera_matrix: !!opencv-matrix") != std::string::npos);
    CHECK(text.find("distortion_coefficients: !!opencv-matrix") != std::string::npos);

    const std::string ros = temp_path("ros.yaml");
    REQUIRE(write_ros_camera_info(ros, c, "head_left", &why));
    const std::string r = slurp(ros);
    CHECK(r.find("camera_name: head_left") != std::string::npos);
    CHECK(r.find("distortion_model: plumb_bob") != std::string::npos);
    CHECK(r.find("data: [536.07, 0, 342.37, 0, 536.02, 235.54, 0, 0, 1]") != std::string::npos);
    CHECK(r.find("data: [536.07, 0, 342.37, 0, 0, 536.02, 235.54, 0, 0, 0, 1, 0]") != std::string::npos);
    std::remove(path.c_str());
    std::remove(ros.c_str());

    std::ofstream(path) << "%YAML:1.0\nimage_width: 640\n";
    CHECK_FALSE(read_calibration_yaml(path, &back, &why));
    CHECK(why.find("camera_matrix missing") != std::string::npos);
    std::remove(path.c_str());
    CHECK_FALSE(read_calibration_yaml(temp_path("absent.yml"), &back, &why));
}

TEST_CASE("rotation files: round trip and malformed lines named")
{
    const std::string path = temp_path("rot.txt");
    std::vector<RotationEntry> entries = {{"a.png", Eigen::Quaterniond::Identity()},
        {"b.png", Eigen::Quaterniond(Eigen::AngleAxisd(0.2, Eigen::Vector3d::UnitY()))}};
    std::string why;
    REQUIRE(write_rotations(path, entries, &why));
    std::vector<RotationEntry> back;
    REQUIRE_MESSAGE(read_rotations(path, &back, &why), why);
    REQUIRE(back.size() == 2);
    CHECK(back[1].filename == "b.png");
    CHECK(back[1].q_world_from_camera.angularDistance(entries[1].q_world_from_camera) < 1e-9);
    struct Case {
        const char* text;
        const char* reason;
    };
    for (const Case c : {Case{"a.png 1 0 0 0\nb.png 1 0 0\n", ":2: expected"}, Case{"a.png 2 0 0 0\n", ":1: quaternion is not of unit"},
             Case{"a.png 1 0 0 0 7\n", ":1: expected"}, Case{"# only a comment\n\n", "no rotations"}}) {
        std::ofstream(path) << c.text;
        CHECK_FALSE(read_rotations(path, &back, &why));
        CHECK_MESSAGE(why.find(c.reason) != std::string::npos, why);
    }
    std::remove(path.c_str());
}
