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
    const Intrinsics in {500, 505, 320, 240, -0.2};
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
    for (const Case c : {Case {"known", true}, Case {"unknown", false}}) {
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
    for (const Case c : {Case {0.0, false}, Case {0.005, true}, Case {0.02, true}}) {
        CAPTURE(c.offset_m);
        synth::SynthParams p;
        p.axis_offset_m = c.offset_m;
        const RotationSet set = synth::project_rotation_set(p, 800);
        RotationCalibResult r;
        std::string why;
        REQUIRE_MESSAGE(calibrate_rotation(set, RotationCalibParams {}, &r, &why), why);
        ParallaxResult pr;
        REQUIRE_MESSAGE(check_parallax(set, r.K, r.q_world_from_camera, ParallaxParams {}, &pr, &why), why);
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

namespace {

// The lens sits true_mm behind the position where the centre of projection is on the rotation axis:
// at lens position x the offset is x - true_mm. Measured as the head would: rotate (9 views, +-10
// degrees), calibrate, check.
struct LensBench {
    double true_mm = 23.0;
    bool near_panels = true;
    int calls = 0;
    bool measure(double x_mm, OcaSample* out, std::string* why)
    {
        ++calls;
        synth::SynthParams p;
        p.schedule.pan_max_deg = 10;
        p.schedule.tilt_max_deg = 10;
        p.schedule.pan_steps = 3;
        p.schedule.tilt_steps = 3;
        p.schedule.roll_deg = 0;
        p.near_panels = near_panels;
        p.axis_offset_m = (x_mm - true_mm) / 1000.0;
        p.seed = static_cast<std::uint64_t>(calls);
        const RotationSet set = synth::project_rotation_set(p, 300);
        RotationCalibParams cp;
        cp.rotations_known = true;
        RotationCalibResult r;
        ParallaxResult pr;
        if (!calibrate_rotation(set, cp, &r, why) ||
            !check_parallax(set, r.K, set.q_world_from_camera, ParallaxParams {}, &pr, why)) {
            return false;
        }
        *out = oca_sample(pr);
        return true;
    }
};

} // namespace

TEST_CASE("optical-centre adjustment finds the lens position of least parallax")
{
    for (const double true_mm : {23.0, 4.0, 61.0}) {
        CAPTURE(true_mm);
        LensBench bench;
        bench.true_mm = true_mm;
        OcaSearchParams sp;
        sp.lo_mm = 0;
        sp.hi_mm = 80;
        sp.start_mm = 10;
        sp.max_sweeps = 10; // 61 mm is 51 mm from the start: up to four steps of two probes before the vertex
        OcaSearchResult r;
        std::string why;
        REQUIRE_MESSAGE(
            adjust_optical_centre(
                [&](double x, OcaSample* m, std::string* w) { return bench.measure(x, m, w); }, sp, &r, &why),
            why);
        MESSAGE("true " << true_mm << " mm: found " << r.position_mm << " mm in " << r.samples.size()
                        << " sweeps, curvature z " << r.curvature_z);
        CHECK(r.converged);
        CHECK_FALSE(r.beyond_range);
        CHECK(std::abs(r.position_mm - true_mm) < 1.0);
        CHECK(static_cast<int>(r.samples.size()) == bench.calls);
        CHECK(r.samples.size() <= 10);
        // The search started where the parallax check flags the offset.
        CHECK(r.samples.front().flag == (std::abs(sp.start_mm - true_mm) > 5.0));
    }
}

TEST_CASE("optical-centre adjustment: the range's end, too few sweeps, a scene without depth, bad parameters")
{
    OcaSearchParams sp;
    sp.lo_mm = 0;
    sp.hi_mm = 40;
    sp.start_mm = 20;
    std::string why;
    const auto with = [](LensBench& b) {
        return [&b](double x, OcaSample* m, std::string* w) { return b.measure(x, m, w); };
    };
    SUBCASE("the centre of projection beyond the range: the nearer end, not converged")
    {
        LensBench bench;
        bench.true_mm = 55;
        OcaSearchResult r;
        REQUIRE_MESSAGE(adjust_optical_centre(with(bench), sp, &r, &why), why);
        CHECK(r.beyond_range);
        CHECK_FALSE(r.converged);
        CHECK(r.position_mm == 40.0);
    }
    SUBCASE("out of sweeps: not converged")
    {
        LensBench bench;
        sp.max_sweeps = 4;
        sp.tolerance_mm = 1e-6;
        OcaSearchResult r;
        REQUIRE_MESSAGE(adjust_optical_centre(with(bench), sp, &r, &why), why);
        CHECK_FALSE(r.converged);
        CHECK(r.samples.size() == 4);
    }
    SUBCASE("only the distant scene: no depth variation, refused")
    {
        LensBench bench;
        bench.near_panels = false;
        OcaSearchResult r;
        CHECK_FALSE(adjust_optical_centre(with(bench), sp, &r, &why));
        CHECK(why.find("objects near and far") != std::string::npos);
    }
    SUBCASE("a failed measurement names the lens position")
    {
        OcaSearchResult r;
        const OcaMeasure fails = [](double x, OcaSample* m, std::string* w) {
            *w = "the head stopped";
            m->score_px2 = 0.1;
            m->score_se_px2 = 0.01;
            return x < 25;
        };
        CHECK_FALSE(adjust_optical_centre(fails, sp, &r, &why));
        CHECK(why.find("lens at 28.000000 mm: the head stopped") != std::string::npos);
    }
    SUBCASE("bad parameters")
    {
        LensBench bench;
        OcaSearchResult r;
        for (auto spoil : {+[](OcaSearchParams* q) { q->hi_mm = q->lo_mm; },
                 +[](OcaSearchParams* q) { q->start_mm = -1; }, +[](OcaSearchParams* q) { q->probe_mm = 30; },
                 +[](OcaSearchParams* q) { q->max_sweeps = 3; }, +[](OcaSearchParams* q) { q->tolerance_mm = 0; }}) {
            OcaSearchParams bad = sp;
            spoil(&bad);
            CHECK_FALSE(adjust_optical_centre(with(bench), bad, &r, &why));
            CHECK(why.find("optical-centre search") != std::string::npos);
        }
        CHECK(bench.calls == 0);
        CHECK_FALSE(adjust_optical_centre(OcaMeasure {}, sp, &r, &why));
    }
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
        CHECK_FALSE(calibrate_rotation(s, RotationCalibParams {}, &r, &why));
        CHECK(why.find(c.reason) != std::string::npos);
    }
    RotationSet none = good;
    none.q_world_from_camera.clear();
    RotationCalibResult r;
    std::string why;
    CHECK_FALSE(calibrate_rotation(none, RotationCalibParams {}, &r, &why));
    CHECK(why.find("no rotations") != std::string::npos);
}
