// The head mode's camera model follows the motorised lens: head.lens_model names a zoom/focus model
// (calib/zoom_focus_model.h) whose look-up table is read at the left zoom and focus joints.
#include "calib/zoom_focus_model.h"
#include "modes/head.h"

#include <doctest/doctest.h>

#include <cmath>
#include <cstdio>
#include <string>

using namespace ocellus;
using head::Axis;

namespace {

calib::Intrinsics lens_truth(double z, double f)
{
    return {500 + 400 * z + 30 * f, 495 + 396 * z + 30 * f, 320 + 5 * z, 240 - 3 * f, -0.1 - 0.05 * z};
}

std::string write_model(calib::ZoomFocusModel* m)
{
    std::vector<calib::ZoomFocusSample> samples;
    for (int i = 0; i <= 4; ++i) {
        for (int j = 0; j <= 4; ++j) {
            const double z = i / 4.0;
            const double f = j / 4.0;
            samples.push_back({z, f, lens_truth(z, f)});
        }
    }
    std::string why;
    REQUIRE_MESSAGE(calib::fit_zoom_focus(samples, m, &why), why);
    const std::string path = "test_head_lens_model.yml";
    REQUIRE_MESSAGE(calib::write_zoom_focus_yaml(path, *m, &why), why);
    return path;
}

Config head_config()
{
    Config c;
    c.general.mode = "head";
    c.head.joints = "neck_swing:off; right_pan:off; right_tilt:off; baseline:off; right_oca:off; right_zoom:off; "
                    "right_focus:off; right_iris:off";
    return c;
}

} // namespace

TEST_CASE("the camera model follows the zoom joint through the look-up table")
{
    calib::ZoomFocusModel model;
    Config config = head_config();
    config.head.lens_model = write_model(&model);
    CameraInfo cam;
    cam.width = 640;
    cam.height = 480;
    ProcessorContext ctx;
    ctx.deterministic = true;
    HeadProcessor p;
    std::string why;
    REQUIRE_MESSAGE(p.configure(config, cam, ctx, &why), why);

    HeadDrives& d = p.drives();
    const auto check_at_joints = [&] {
        const double z = d.motion().axis(Axis::LeftZoom).position();
        const double f = d.motion().axis(Axis::LeftFocus).position();
        const calib::Intrinsics want = lens_truth(z, f);
        CAPTURE(z);
        CAPTURE(f);
        CHECK(std::abs(p.camera_model().fx_px - want.fx_px) < 0.5);
        CHECK(std::abs(p.camera_model().fy_px - want.fy_px) < 0.5);
        CHECK(std::abs(p.camera_model().cx_px - want.cx_px) < 0.1);
        CHECK(std::abs(p.camera_model().cy_px - want.cy_px) < 0.1);
    };
    check_at_joints(); // after homing

    const head::JointTarget t[] = {{Axis::LeftZoom, 0.8}, {Axis::LeftFocus, 0.3}};
    int64_t now = p.head_time_ns();
    REQUIRE(d.motion().move(t, now) == head::CommandResult::Ok);
    for (int i = 0; i < 10000 && !(d.motion().axis(Axis::LeftZoom).settled(1e-3) &&
                                   d.motion().axis(Axis::LeftFocus).settled(1e-3));
         ++i) {
        now += 1'000'000;
        d.step(now);
    }
    REQUIRE(std::abs(d.motion().axis(Axis::LeftZoom).position() - 0.8) < 2e-3);
    p.refresh_camera_model();
    check_at_joints();
    CHECK(p.camera_model().fx_px > 800); // zoomed in: 500 + 400 * 0.8 + 30 * 0.3
    std::remove(config.head.lens_model.c_str());
}

TEST_CASE("head.lens_model errors name the key")
{
    CameraInfo cam;
    cam.width = 640;
    cam.height = 480;
    ProcessorContext ctx;
    ctx.deterministic = true;
    struct Case {
        const char* name;
        const char* extra_joints;
        bool missing_file;
        const char* reason;
    };
    calib::ZoomFocusModel model;
    const std::string path = write_model(&model);
    for (const Case c : {Case {"missing file", "", true, "head.lens_model:"},
             Case {"no zoom joint", "; left_zoom:off", false, "left_zoom and left_focus"}}) {
        CAPTURE(c.name);
        Config config = head_config();
        config.head.joints += c.extra_joints;
        config.head.lens_model = c.missing_file ? "/nonexistent/lens.yml" : path;
        HeadProcessor p;
        std::string why;
        CHECK_FALSE(p.configure(config, cam, ctx, &why));
        CHECK(why.find(c.reason) != std::string::npos);
    }
    std::remove(path.c_str());
}
