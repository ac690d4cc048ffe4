// Pure-rotation self-calibration on projected tracks of the synthetic scene (tests/calib/rotation_set.h):
// exact recovery without noise, Hartley's linear start, the unknown-rotation mode, the parallax check
// and the optical-centre search, and the refusals of bad input.
#include "calib/rotation_calib.h"
#include "calib/rotation_set.h"

#include <doctest/doctest.h>

#include <cmath>

using namespace ocellus::calib;

namespace {

double pct(double est, double truth)
{
    return 100.0 * std::abs(est - truth) / truth;
}

void check_close(const Intrinsics& e, const Intrinsics& t, double f_pct, double pp_px, double k1_abs)
{
    CHECK(pct(e.fx_px, t.fx_px) <= f_pct);
    CHECK(pct(e.fy_px, t.fy_px) <= f_pct);
    CHECK(std::abs(e.cx_px - t.cx_px) <= pp_px);
    CHECK(std::abs(e.cy_px - t.cy_px) <= pp_px);
    CHECK(std::abs(e.k1 - t.k1) <= k1_abs);
}

} // namespace

TEST_CASE("undistortion inverts distortion")
{
    const Intrinsics in{500, 505, 320, 240, -0.2};
    for (const cv::Point2d xy : {cv::Point2d(0, 0), cv::Point2d(0.3, -0.2), cv::Point2d(-0.6, 0.45)}) {
        const cv::Point2d back = normalise_undistort(in, distort_project(in, xy));
        CHECK(std::abs(back.x - xy.x) < 1e-12);
        CHECK(std::abs(back.y - xy.y) < 1e-12);
    }
}

TEST_CASE("known rotations, no noise: eq. (8) minimum is the true K")
{
    synth::SynthParams p;
    p.feature_noise_px = 0;
    const RotationSet set = synth::project_rotation_set(p, 400);
    REQUIRE(set.tracks.size() > 200);
    RotationCalibParams cp;
    RotationCalibResult r;
    std::string why;
    REQUIRE_MESSAGE(calibrate_rotation(set, cp, &r, &why), why);
    check_close(r.K, p.K_true, 1e-6, 1e-5, 1e-8);
    CHECK(r.rms_px < 1e-6);
    CHECK(r.outliers == 0);
}

TEST_CASE("Hartley's linear method")
{
    synth::SynthParams p;
    p.feature_noise_px = 0;
    SUBCASE("exact without distortion")
    {
        p.K_true.k1 = 0;
        const RotationSet set = synth::project_rotation_set(p, 400);
        const std::vector<PairHomography> hs = pair_homographies(set, 12, 1.0);
        REQUIRE(hs.size() >= 5);
        Intrinsics k;
        std::string why;
        REQUIRE_MESSAGE(hartley_linear(hs, p.width, p.height, &k, &why), why);
        check_close(k, p.K_true, 1e-3, 1e-2, 0);
    }
    SUBCASE("a start within 20 % with k1 = -0.12 and noise")
    {
        p.feature_noise_px = 0.5;
        const RotationSet set = synth::project_rotation_set(p, 400);
        Intrinsics k;
        std::string why;
        // Radial distortion bends the homographies; central tracks bend them least. The LM starts from
        // here (the noise test below).
        REQUIRE_MESSAGE(hartley_linear(pair_homographies(set, 12, 3.0, 0.7), p.width, p.height, &k, &why), why);
        check_close(k, p.K_true, 20.0, 5.0, 0.2);
    }
    SUBCASE("refused with a single homography")
    {
        const RotationSet set = synth::project_rotation_set(p, 300);
        std::vector<PairHomography> hs = pair_homographies(set, 12, 1.0);
        hs.resize(1);
        Intrinsics k;
        std::string why;
        CHECK_FALSE(hartley_linear(hs, p.width, p.height, &k, &why));
        CHECK(why.find("at least 2") != std::string::npos);
    }
}

TEST_CASE("0.5 px noise: known and unknown rotations meet the goals")
{
    synth::SynthParams p;
    const RotationSet set = synth::project_rotation_set(p, 400);
    struct Case {
        const char* name;
        bool known;
    };
    for (const Case c : {Case{"known", true}, Case{"unknown", false}}) {
        CAPTURE(c.name);
        RotationSet s = set;
        if (!c.known) {
            s.q_world_from_camera.clear();
        }
        RotationCalibParams cp;
        cp.rotations_known = c.known;
        RotationCalibResult r;
        std::string why;
        REQUIRE_MESSAGE(calibrate_rotation(s, cp, &r, &why), why);
        check_close(r.K, p.K_true, 0.5, 2.0, 0.01);
        // 0.5 px on both ends of a pair, two components: sqrt(2 * 2 * 0.25) = 1.0 px expected; over
        // thousands of observations the rms lies within a few per cent of it.
        CHECK(r.rms_px > 0.9);
        CHECK(r.rms_px < 1.1);
        REQUIRE(r.q_world_from_camera.size() == set.q_world_from_camera.size());
        // Estimated rotations relative to image 0 agree with the truth to a small fraction of a degree.
        const Eigen::Quaterniond q0 = set.q_world_from_camera[0];
        for (std::size_t i = 1; i < set.q_world_from_camera.size(); ++i) {
            const Eigen::Quaterniond truth = q0.conjugate() * set.q_world_from_camera[i];
            const Eigen::Quaterniond est = r.q_world_from_camera[0].conjugate() * r.q_world_from_camera[i];
            CHECK(truth.angularDistance(est) * 180 / M_PI < 0.1);
        }
    }
}

TEST_CASE("parallax check: pure rotation passes, an axis offset is flagged")
{
    struct Case {
        double offset_m;
        bool flag;
    };
    for (const Case c : {Case{0.0, false}, Case{0.005, true}, Case{0.02, true}}) {
        CAPTURE(c.offset_m);
        synth::SynthParams p;
        p.axis_offset_m = c.offset_m;
        const RotationSet set = synth::project_rotation_set(p, 800);
        RotationCalibResult r;
        std::string why;
        REQUIRE_MESSAGE(calibrate_rotation(set, RotationCalibParams{}, &r, &why), why);
        ParallaxResult pr;
        REQUIRE_MESSAGE(check_parallax(set, r.K, r.q_world_from_camera, ParallaxParams{}, &pr, &why), why);
        CAPTURE(pr.z);
        CAPTURE(pr.parallax_rms_px);
        CHECK(pr.flag == c.flag);
        CHECK(pr.pairs > pr.points); // every observation of a track, not only its two ends
        // With margin on both sides of the threshold (z > 5): N(0, 1) under pure rotation.
        if (c.flag) {
            CHECK(pr.z > 10);
        } else {
            CHECK(pr.z < 2.5);
        }
    }
}

TEST_CASE("optical-centre adjustment finds the lens position of least parallax")
{
    // The lens sits 12 mm ahead of the rotation axis at position 0; moving it back by x mm leaves an
    // offset of 12 - x mm. The score is measured as the head would: rotate, track, check.
    const double true_mm = 12.0;
    int calls = 0;
    const auto score = [&](double x_mm) {
        ++calls;
        synth::SynthParams p;
        p.axis_offset_m = (true_mm - x_mm) / 1000.0;
        p.seed = static_cast<std::uint64_t>(calls);
        const RotationSet set = synth::project_rotation_set(p, 250);
        ParallaxResult pr;
        std::string why;
        REQUIRE(check_parallax(set, p.K_true, set.q_world_from_camera, ParallaxParams{}, &pr, &why));
        return pr.ms_along_px2 - pr.ms_across_px2;
    };
    OcaSearchResult r;
    std::string why;
    REQUIRE(adjust_optical_centre(score, 0.0, 40.0, 1.0, 30, &r, &why));
    CHECK(std::abs(r.position_mm - true_mm) < 3.0);
    CHECK(r.evaluations == calls);
    CHECK_FALSE(adjust_optical_centre(score, 5.0, 5.0, 0.5, 30, &r, &why));
}

TEST_CASE("bad input is refused with a reason")
{
    synth::SynthParams p;
    RotationSet good = synth::project_rotation_set(p, 200);
    struct Case {
        const char* name;
        void (*spoil)(RotationSet*);
        const char* reason;
    };
    const Case cases[] = {
        {"one image", [](RotationSet* s) { s->images = 1; }, "at least 2 images"},
        {"rotation count", [](RotationSet* s) { s->q_world_from_camera.pop_back(); }, "rotations given for"},
        {"non-unit quaternion", [](RotationSet* s) { s->q_world_from_camera[1].coeffs() *= 2; }, "unit quaternion"},
        {"image index", [](RotationSet* s) { s->tracks[0].obs.back().image = 99; }, "ascending image indices"},
        {"no tracks", [](RotationSet* s) { s->tracks.clear(); }, "no tracks"},
    };
    for (const Case& c : cases) {
        CAPTURE(c.name);
        RotationSet s = good;
        c.spoil(&s);
        RotationCalibResult r;
        std::string why;
        CHECK_FALSE(calibrate_rotation(s, RotationCalibParams{}, &r, &why));
        CHECK(why.find(c.reason) != std::string::npos);
    }
    RotationSet none = good;
    none.q_world_from_camera.clear();
    RotationCalibResult r;
    std::string why;
    CHECK_FALSE(calibrate_rotation(none, RotationCalibParams{}, &r, &why));
    CHECK(why.find("no rotations") != std::string::npos);
}
