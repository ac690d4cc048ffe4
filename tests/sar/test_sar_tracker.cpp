// The planar tracker end to end on short generated sequences (tests/sar/planar_sequence.h) at
// 640 x 480: it locks on and follows a clean sequence to within a few pixels, its adaptive filter does
// better under a sweeping hand than no filter, and two runs are bit-identical. The detection step runs
// in the test's thread and is handed over a fixed number of frames later, as in replay.

#include "sar/planar_sequence.h"
#include "sar/planar_tracker.h"

#include <doctest/doctest.h>
#include <opencv2/imgproc.hpp>

#include <algorithm>
#include <cmath>
#include <filesystem>
#include <vector>

using namespace ocellus;
using namespace ocellus::sar;

namespace {

constexpr int kFrames = 60;
constexpr int kDelay = 3;

struct Run {
    std::vector<double> err_px; // per frame, holding the last outline; negative before the first
    std::vector<std::array<cv::Point2f, 4>> corners;
    std::vector<double> occluded;
};

Run run(const synth::PlanarSequenceSpec& spec, FilterMode filter)
{
    synth::PlanarSequenceRenderer r;
    std::string why;
    REQUIRE_MESSAGE(r.configure(spec, &why), why);
    DetectorParams dp;
    dp.verified_points = 600; // as the evaluation's trackers (planar_runner.h)
    ObjectModel model;
    REQUIRE_MESSAGE(build_object_model(r.object(), dp, &model, &why), why);
    Detector det;
    REQUIRE(det.configure(dp, &model, &why));
    PlanarTrackerParams tp;
    tp.image_width = spec.width;
    tp.image_height = spec.height;
    tp.max_new_features = dp.scene_features + dp.verified_points;
    tp.min_tracked = 60;
    tp.filter = filter;
    tp.pose.K_cam = r.K();
    tp.pose.world_per_object_px = r.world_per_object_px();
    PlanarTracker tracker;
    REQUIRE_MESSAGE(tracker.configure(tp, &model, &why), why);
    Run out;
    cv::Mat bgr;
    cv::Mat grey;
    synth::PlanarFrameTruth truth;
    DetectionResult pending;
    int deliver_at = -1;
    std::array<cv::Point2f, 4> last{};
    bool have = false;
    for (int i = 0; i < spec.frames; ++i) {
        r.render(i, bgr, &truth);
        cv::cvtColor(bgr, grey, cv::COLOR_BGR2GRAY);
        const TrackResult& res = tracker.track(view_of(grey, i), i == deliver_at ? &pending : nullptr);
        if (res.tracking) {
            last = res.corners_px;
            have = true;
        }
        double e = 0;
        for (std::size_t k = 0; k < 4; ++k) {
            e += std::pow(cv::norm(last[k] - truth.corners_px[k]), 2);
        }
        out.err_px.push_back(have ? std::sqrt(e / 4) : -1.0);
        out.corners.push_back(last);
        out.occluded.push_back(truth.occluded_fraction);
        if (tracker.detection_due()) {
            det.detect(tracker.grey(), i, tracker.detection_quad(), &pending);
            tracker.detection_started();
            deliver_at = i + kDelay;
        }
    }
    return out;
}

double rms_of(const std::vector<double>& v)
{
    double s = 0;
    int n = 0;
    for (double x : v) {
        if (x >= 0) {
            s += x * x;
            ++n;
        }
    }
    return n > 0 ? std::sqrt(s / n) : 1e9;
}

double median_of(std::vector<double> v)
{
    v.erase(std::remove_if(v.begin(), v.end(), [](double x) { return x < 0; }), v.end());
    if (v.empty()) {
        return 1e9;
    }
    std::nth_element(v.begin(), v.begin() + static_cast<std::ptrdiff_t>(v.size() / 2), v.end());
    return v[v.size() / 2];
}

synth::PlanarSequenceSpec spec_with(bool occluders)
{
    synth::PlanarSequenceSpec s = synth::default_specs(kFrames)[1];
    s.overlay = false;
    s.lighting = false;
    s.blur = false;
    s.occluders = occluders;
    return s;
}

bool have_textures()
{
    const synth::PlanarSequenceSpec s = spec_with(false);
    return std::filesystem::exists(s.object_path) && std::filesystem::exists(s.background_path);
}

} // namespace

TEST_CASE("the tracker locks on and follows a clean sequence")
{
    if (!have_textures()) {
        MESSAGE("skipped: opencv-doc textures absent");
        return;
    }
    const Run r = run(spec_with(false), FilterMode::Adaptive);
    // The first detection arrives kDelay frames after frame 0.
    CHECK(r.err_px[kDelay - 1] < 0);
    CHECK(r.err_px[kDelay + 1] >= 0);
    CHECK(median_of(r.err_px) < 4.0);
    CHECK(*std::max_element(r.err_px.begin() + kDelay + 1, r.err_px.end()) < 15.0);
}

TEST_CASE("under a sweeping hand the adaptive filter beats no filter; runs are bit-identical")
{
    if (!have_textures()) {
        MESSAGE("skipped: opencv-doc textures absent");
        return;
    }
    const Run a = run(spec_with(true), FilterMode::Adaptive);
    const Run b = run(spec_with(true), FilterMode::Adaptive);
    const Run none = run(spec_with(true), FilterMode::None);
    REQUIRE(a.corners.size() == b.corners.size());
    for (std::size_t i = 0; i < a.corners.size(); ++i) {
        for (std::size_t k = 0; k < 4; ++k) {
            CHECK(a.corners[i][k] == b.corners[i][k]);
        }
    }
    std::vector<double> ea;
    std::vector<double> en;
    for (std::size_t i = 0; i < a.err_px.size(); ++i) {
        if (a.occluded[i] >= 0.2) {
            ea.push_back(a.err_px[i]);
            en.push_back(none.err_px[i]);
        }
    }
    REQUIRE(ea.size() >= 10);
    MESSAGE("occluded frames " << ea.size() << ": median error adaptive " << median_of(ea) << " px, no filter "
                               << median_of(en) << " px; rms " << rms_of(ea) << " px, " << rms_of(en) << " px");
    CHECK(median_of(ea) < 10.0);
    CHECK(rms_of(ea) < rms_of(en));
}
