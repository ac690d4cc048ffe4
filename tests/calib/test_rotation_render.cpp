// The rotation calibration end to end on rendered images: opencv-doc textures, KLT tracks, LM. Half
// size (320x240) and six views to stay quick under the sanitizers; ocellus-eval calib-rotation --synth
// runs the full 640x480 sets.
#include "calib/calib_io.h"
#include "calib/rotation_calib.h"
#include "calib/rotation_session.h"
#include "calib/rotation_set.h"

#include <doctest/doctest.h>

#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <unistd.h>

using namespace ocellus::calib;

TEST_CASE("rendered pure-rotation set: KLT tracks calibrate K within the goals")
{
    if (synth::texture_dir().empty()) {
        MESSAGE("skipped: opencv-doc textures not installed");
        std::exit(77);
    }
    synth::SynthParams p;
    p.width = 320;
    p.height = 240;
    p.K_true = {260.0, 258.0, 162.5, 118.5, -0.12};
    p.schedule.pan_max_deg = 10;
    p.schedule.pan_steps = 3;
    p.schedule.tilt_max_deg = 6;
    p.schedule.tilt_steps = 2;
    p.feature_noise_px = 0.25; // the 0.5 px of the full-size set, at half size
    synth::SynthSet s;
    std::string why;
    REQUIRE_MESSAGE(synth::render_rotation_set(p, &s, &why), why);
    REQUIRE(s.images.size() == 6);
    CHECK(s.set.tracks.size() > 150);
    for (const bool known : {true, false}) {
        CAPTURE(known);
        RotationSet set = s.set;
        if (!known) {
            set.q_world_from_camera.clear();
        }
        RotationCalibParams cp;
        cp.rotations_known = known;
        RotationCalibResult r;
        REQUIRE_MESSAGE(calibrate_rotation(set, cp, &r, &why), why);
        CHECK(std::abs(r.K.fx_px - p.K_true.fx_px) / p.K_true.fx_px < 0.01);
        CHECK(std::abs(r.K.fy_px - p.K_true.fy_px) / p.K_true.fy_px < 0.01);
        // Six views leave the principal point weaker without the encoder rotations.
        const double pp_px = known ? 1.5 : 3.0;
        CHECK(std::abs(r.K.cx_px - p.K_true.cx_px) < pp_px);
        CHECK(std::abs(r.K.cy_px - p.K_true.cy_px) < pp_px);
        CHECK(std::abs(r.K.k1 - p.K_true.k1) < 0.02);
    }

    // The same views through the session a head command drives: schedule -> capture -> YAML.
    std::size_t next = 0;
    const CaptureAt capture = [&](const Eigen::Quaterniond& target, CapturedView* v, std::string* w) {
        if (next >= s.images.size() || target.angularDistance(s.set.q_world_from_camera[next]) > 1e-9) {
            *w = "unexpected target";
            return false;
        }
        v->grey = s.images[next];
        v->q_world_from_camera = s.set.q_world_from_camera[next];
        ++next;
        return true;
    };
    RotationSessionParams sp;
    sp.yaml_path = "/tmp/ocellus_calib_session_" + std::to_string(getpid()) + ".yml";
    RotationSessionResult sr;
    REQUIRE_MESSAGE(run_rotation_session(s.set.q_world_from_camera, capture, sp, &sr, &why), why);
    CHECK(sr.views == 6);
    CHECK_FALSE(sr.parallax.flag);
    CameraCalibration written;
    REQUIRE_MESSAGE(read_calibration_yaml(sp.yaml_path, &written, &why), why);
    CHECK(std::abs(written.camera_matrix(0, 0) - p.K_true.fx_px) / p.K_true.fx_px < 0.01);
    CHECK(written.image_width == 320);
    std::remove(sp.yaml_path.c_str());
}
