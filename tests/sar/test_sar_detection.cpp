// The detection step's verified model corners (detection.h) and the tracker's guards against wrong
// fits and its search after a loss (planar_tracker.h): verified corners land on the object's true
// positions and none on a part of it that is covered; the corner-jump test rejects fits that moved
// too far; detection_quad() grows the last outline after a loss and gives up after search_frames.

#include "sar/detection.h"
#include "sar/outlier_filter.h"
#include "sar/planar_sequence.h"
#include "sar/planar_tracker.h"

#include <doctest/doctest.h>
#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>

#include <cmath>
#include <filesystem>
#include <vector>

using namespace ocellus;
using namespace ocellus::sar;

namespace {

constexpr const char* kObject = "/usr/share/doc/opencv-doc/examples/data/graf1.png";
constexpr const char* kBackground = "/usr/share/doc/opencv-doc/examples/data/home.jpg";

struct Scene {
    cv::Mat object; // grey, 320 px wide
    cv::Mat frame; // grey 640 x 480 with the object warped by H
    cv::Matx33d H_cam_from_obj; // p_w (origin at the object's centre) to the frame
};

Scene make_scene(double angle, double scale, cv::Point2d centre)
{
    Scene s;
    cv::Mat obj = cv::imread(kObject, cv::IMREAD_GRAYSCALE);
    REQUIRE(!obj.empty());
    cv::resize(obj, s.object, cv::Size(320, 320 * obj.rows / obj.cols), 0, 0, cv::INTER_AREA);
    cv::Mat bg = cv::imread(kBackground, cv::IMREAD_GRAYSCALE);
    REQUIRE(!bg.empty());
    cv::resize(bg, s.frame, cv::Size(640, 480), 0, 0, cv::INTER_AREA);
    const double c = scale * std::cos(angle);
    const double n = scale * std::sin(angle);
    s.H_cam_from_obj = cv::Matx33d(c, -n, centre.x, n, c, centre.y, 0.0002, -0.0001, 1);
    const cv::Matx33d from_img = s.H_cam_from_obj *
        cv::Matx33d(1, 0, -0.5 * s.object.cols, 0, 1, -0.5 * s.object.rows, 0, 0, 1);
    cv::Mat warped;
    cv::Mat mask;
    cv::warpPerspective(s.object, warped, cv::Mat(from_img), s.frame.size());
    cv::warpPerspective(cv::Mat(s.object.size(), CV_8UC1, cv::Scalar(255)), mask, cv::Mat(from_img), s.frame.size(),
        cv::INTER_NEAREST);
    warped.copyTo(s.frame, mask);
    return s;
}

bool have_textures()
{
    return std::filesystem::exists(kObject) && std::filesystem::exists(kBackground);
}

} // namespace

TEST_CASE("verified corners: on the object's true positions, none where it is covered, none when off")
{
    if (!have_textures()) {
        MESSAGE("skipped: opencv-doc textures absent");
        return;
    }
    struct Case {
        const char* name;
        double angle;
        double scale;
        bool cover_right_half;
    };
    const Case cases[] = {
        {"upright", 0.0, 0.9, false},
        {"turned and smaller", 0.4, 0.7, false},
        {"right half covered", 0.2, 0.9, true},
    };
    for (const Case& c : cases) {
        CAPTURE(c.name);
        Scene s = make_scene(c.angle, c.scale, {320, 240});
        const cv::Point2f centre = apply_homography(s.H_cam_from_obj, {0, 0});
        if (c.cover_right_half) {
            // A flat, lightly textured patch (a palm) over the object's right half in the image.
            cv::Mat patch(s.frame.rows, s.frame.cols - static_cast<int>(centre.x), CV_8UC1);
            cv::randu(patch, cv::Scalar(150), cv::Scalar(160));
            cv::GaussianBlur(patch, patch, cv::Size(9, 9), 3);
            patch.copyTo(s.frame(cv::Rect(static_cast<int>(centre.x), 0, patch.cols, patch.rows)));
        }
        DetectorParams dp;
        dp.verified_points = 600;
        ObjectModel model;
        std::string why;
        REQUIRE_MESSAGE(build_object_model(s.object, dp, &model, &why), why);
        REQUIRE(model.orb_features > 0);
        REQUIRE(static_cast<int>(model.p_w.size()) > model.orb_features);
        Detector det;
        REQUIRE_MESSAGE(det.configure(dp, &model, &why), why);
        DetectionResult r;
        det.detect(s.frame, 7, {}, &r);
        REQUIRE(r.ok());
        int verified = 0;
        int misplaced = 0;
        int on_cover = 0;
        for (std::size_t i = 0; i < r.points_px.size(); ++i) {
            if (r.object_index[i] < model.orb_features) {
                continue;
            }
            ++verified;
            const cv::Point2f truth = apply_homography(s.H_cam_from_obj, model.p_w[static_cast<std::size_t>(r.object_index[i])]);
            misplaced += cv::norm(r.points_px[i] - truth) > 1.0;
            on_cover += c.cover_right_half && r.points_px[i].x > centre.x + 8.0f;
        }
        MESSAGE(c.name << ": " << r.points_px.size() << " points, " << verified << " verified corners");
        CHECK(verified >= 100);
        CHECK(misplaced <= verified / 50);
        CHECK(on_cover == 0);

        // verified_points = 0: the paper's detector, ORB features only.
        DetectorParams plain = dp;
        plain.verified_points = 0;
        Detector orb_only;
        REQUIRE(orb_only.configure(plain, &model, &why));
        DetectionResult o;
        orb_only.detect(s.frame, 7, {}, &o);
        REQUIRE(o.ok());
        for (int j : o.object_index) {
            CHECK(j < model.orb_features);
        }
        CHECK(o.points_px.size() < r.points_px.size());
    }
}

TEST_CASE("detector parameters and a model without its image are refused with a reason")
{
    DetectorParams dp;
    std::string why;
    dp.verified_points = -1;
    CHECK_FALSE(dp.valid(&why));
    CHECK(why.find("verified_points") != std::string::npos);
    dp.verified_points = 10;
    dp.min_ncc = 1.5;
    CHECK_FALSE(dp.valid(&why));
    dp.min_ncc = 0.7;
    REQUIRE(dp.valid(&why));
    ObjectModel m;
    m.p_w = {{0, 0}, {1, 0}, {0, 1}, {1, 1}};
    m.descriptors = cv::Mat::zeros(4, 32, CV_8UC1);
    m.size_px = cv::Size(10, 10);
    Detector d;
    CHECK_FALSE(d.configure(dp, &m, &why));
    CHECK(why.find("object image") != std::string::npos);
    dp.verified_points = 0; // ORB only: a model of descriptors alone is enough
    CHECK(d.configure(dp, &m, &why));
}

namespace {

struct TrackerRun {
    int tracked_frames = 0;
    std::vector<std::array<cv::Point2f, 4>> quads; // detection_quad() per frame (zeros: empty)
    std::vector<bool> quad_empty;
    std::array<cv::Point2f, 4> last{};
};

// A short clean generated sequence, then `blank` uniform frames (the object gone).
TrackerRun run_tracker(double max_corner_jump, int blank)
{
    synth::PlanarSequenceSpec spec = synth::default_specs(30)[1];
    spec.occluders = spec.overlay = spec.lighting = spec.blur = false;
    synth::PlanarSequenceRenderer r;
    std::string why;
    REQUIRE_MESSAGE(r.configure(spec, &why), why);
    DetectorParams dp;
    dp.verified_points = 300;
    ObjectModel model;
    REQUIRE_MESSAGE(build_object_model(r.object(), dp, &model, &why), why);
    Detector det;
    REQUIRE(det.configure(dp, &model, &why));
    PlanarTrackerParams tp;
    tp.image_width = spec.width;
    tp.image_height = spec.height;
    tp.max_new_features = dp.scene_features + dp.verified_points;
    tp.max_corner_jump = max_corner_jump;
    tp.search_frames = 5;
    tp.pose.K_cam = r.K();
    tp.pose.world_per_object_px = r.world_per_object_px();
    PlanarTracker tracker;
    REQUIRE_MESSAGE(tracker.configure(tp, &model, &why), why);
    TrackerRun out;
    cv::Mat bgr;
    cv::Mat grey;
    synth::PlanarFrameTruth truth;
    DetectionResult pending;
    int deliver_at = -1;
    for (int i = 0; i < spec.frames + blank; ++i) {
        if (i < spec.frames) {
            r.render(i, bgr, &truth);
            cv::cvtColor(bgr, grey, cv::COLOR_BGR2GRAY);
        } else {
            grey.setTo(cv::Scalar::all(90));
        }
        const TrackResult& res = tracker.track(view_of(grey, i), i == deliver_at ? &pending : nullptr);
        if (res.tracking) {
            ++out.tracked_frames;
            out.last = res.corners_px;
        }
        const std::span<const cv::Point2f> q = tracker.detection_quad();
        std::array<cv::Point2f, 4> a{};
        std::copy(q.begin(), q.end(), a.begin());
        out.quads.push_back(a);
        out.quad_empty.push_back(q.empty());
        if (tracker.detection_due()) {
            det.detect(tracker.grey(), i, tracker.detection_quad(), &pending);
            tracker.detection_started();
            deliver_at = i + 2;
        }
    }
    return out;
}

double quad_area(const std::array<cv::Point2f, 4>& q)
{
    return std::abs(cv::contourArea(std::vector<cv::Point2f>(q.begin(), q.end())));
}

} // namespace

TEST_CASE("the corner-jump test: a moving object tracks with the default, not with a tiny limit")
{
    if (!have_textures()) {
        MESSAGE("skipped: opencv-doc textures absent");
        return;
    }
    const TrackerRun normal = run_tracker(PlanarTrackerParams{}.max_corner_jump, 0);
    const TrackerRun off = run_tracker(0.0, 0);
    const TrackerRun tiny = run_tracker(1e-5, 0);
    MESSAGE("tracked frames of 30: default " << normal.tracked_frames << ", off " << off.tracked_frames << ", tiny "
                                             << tiny.tracked_frames);
    CHECK(normal.tracked_frames >= 25);
    CHECK(off.tracked_frames == normal.tracked_frames);
    CHECK(tiny.tracked_frames < normal.tracked_frames / 2);
}

TEST_CASE("after a loss the detection looks in the grown last outline, then in the whole frame")
{
    if (!have_textures()) {
        MESSAGE("skipped: opencv-doc textures absent");
        return;
    }
    const TrackerRun r = run_tracker(PlanarTrackerParams{}.max_corner_jump, 12);
    REQUIRE(r.tracked_frames >= 25);
    const std::size_t last_clean = 29;
    REQUIRE_FALSE(r.quad_empty[last_clean]);
    // Lost on the first blank frames: the outline grown by search_grow (area by its square).
    const double grow = PlanarTrackerParams{}.search_grow;
    bool saw_grown = false;
    for (std::size_t i = last_clean + 1; i < last_clean + 4; ++i) {
        if (!r.quad_empty[i] && std::abs(quad_area(r.quads[i]) / quad_area(r.last) - grow * grow) < 0.05) {
            saw_grown = true;
        }
    }
    CHECK(saw_grown);
    // search_frames = 5 after the last tracked frame: the whole frame again.
    CHECK(r.quad_empty.back());
}
