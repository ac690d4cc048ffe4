// Camera-motion compensation: the frame-to-frame homography recovered from known warps of a textured
// image (with a moving foreground object masked out), its failure on a blank image, and the tracker's
// ground mapping following a panning camera on a generated sequence.

#include "mot/camera_motion.h"
#include "mot/metrics.h"
#include "mot/tracker.h"
#include "synth_sequence.h"

#include <doctest/doctest.h>
#include <opencv2/imgproc.hpp>

#include <cmath>
#include <random>
#include <string>
#include <vector>

using namespace ocellus;
using namespace ocellus::mot;

namespace {

constexpr int kW = 320;
constexpr int kH = 240;

// Blurred noise with a few rectangles: corners everywhere, as a cluttered background.
cv::Mat textured(uint64_t seed)
{
    std::mt19937_64 rng(seed);
    std::uniform_int_distribution<int> level(0, 255);
    cv::Mat img(kH + 80, kW + 80, CV_8UC1);
    for (int y = 0; y < img.rows; ++y) {
        for (int x = 0; x < img.cols; ++x) {
            img.at<uint8_t>(y, x) = static_cast<uint8_t>(level(rng));
        }
    }
    cv::GaussianBlur(img, img, cv::Size(5, 5), 1.5);
    for (int i = 0; i < 15; ++i) {
        const int x = level(rng) * (img.cols - 40) / 255;
        const int y = level(rng) * (img.rows - 40) / 255;
        cv::rectangle(img, cv::Rect(x, y, 10 + level(rng) % 30, 10 + level(rng) % 30), cv::Scalar(level(rng)),
            cv::FILLED);
    }
    return img;
}

// The image seen through H_view (view pixel -> scene pixel, applied as the inverse map of warpPerspective).
cv::Mat view(const cv::Mat& scene, const cv::Matx33d& H_scene_from_view)
{
    cv::Mat out;
    cv::warpPerspective(scene, out, H_scene_from_view, cv::Size(kW, kH), cv::INTER_LINEAR | cv::WARP_INVERSE_MAP,
        cv::BORDER_REFLECT);
    return out;
}

double max_corner_error(const cv::Matx33d& A, const cv::Matx33d& B)
{
    double worst = 0;
    for (const cv::Vec3d& c : {cv::Vec3d(0, 0, 1), cv::Vec3d(kW, 0, 1), cv::Vec3d(0, kH, 1), cv::Vec3d(kW, kH, 1),
             cv::Vec3d(kW / 2.0, kH / 2.0, 1)}) {
        const cv::Vec3d a = A * c;
        const cv::Vec3d b = B * c;
        worst = std::max(worst, std::hypot(a[0] / a[2] - b[0] / b[2], a[1] / a[2] - b[1] / b[2]));
    }
    return worst;
}

ImageView view_of(const cv::Mat& m)
{
    ImageView v;
    v.data = m.data;
    v.stride_bytes = static_cast<int>(m.step);
    v.width = m.cols;
    v.height = m.rows;
    v.format = PixelFormat::Bgr8;
    return v;
}

} // namespace

TEST_CASE("camera motion: known warps are recovered")
{
    struct Case {
        const char* name;
        cv::Matx33d H_cur_from_prev;
    };
    const double c = std::cos(0.02);
    const double s = std::sin(0.02);
    const Case cases[] = {
        {"still", cv::Matx33d::eye()},
        {"pan 2.5 px", cv::Matx33d(1, 0, -2.5, 0, 1, 0, 0, 0, 1)},
        {"pan and tilt -3.25, 1.5 px", cv::Matx33d(1, 0, 3.25, 0, 1, -1.5, 0, 0, 1)},
        {"roll 1.1 deg and zoom 2 %", cv::Matx33d(1.02 * c, -1.02 * s, 4, 1.02 * s, 1.02 * c, -3, 0, 0, 1)},
        {"perspective (a rotation about the vertical axis)", cv::Matx33d(1, 0, 3, 0, 1, 0, 2e-5, 0, 1)},
    };
    const cv::Mat scene = textured(5);
    const cv::Matx33d H_scene_from_prev(1, 0, 40, 0, 1, 40, 0, 0, 1);
    for (const Case& k : cases) {
        CAPTURE(k.name);
        CameraMotionEstimator est;
        std::string why;
        REQUIRE_MESSAGE(est.configure(kW, kH, CameraMotionParams {}, &why), why);
        const cv::Mat prev = view(scene, H_scene_from_prev);
        const cv::Mat cur = view(scene, H_scene_from_prev * k.H_cur_from_prev.inv());
        CHECK_FALSE(est.estimate(prev, nullptr, 0)); // the first frame only primes
        REQUIRE(est.estimate(cur, nullptr, 0));
        const double err = max_corner_error(est.H_cur_from_prev(), k.H_cur_from_prev);
        MESSAGE(std::string(k.name), ": ", est.inliers(), " inliers of ", est.tracked(), ", worst corner error ", err, " px");
        CHECK(est.inliers() >= 50);
        CHECK(err < 0.25);
    }
}

TEST_CASE("camera motion: a moving foreground object is masked out")
{
    // A large object moves 12 px right while the background pans 2 px left; its corners would pull an
    // unmasked fit.
    const cv::Mat scene = textured(9);
    const cv::Matx33d H_scene_from_prev(1, 0, 40, 0, 1, 40, 0, 0, 1);
    const cv::Matx33d motion(1, 0, -2, 0, 1, 0, 0, 0, 1);
    cv::Mat prev = view(scene, H_scene_from_prev);
    cv::Mat cur = view(scene, H_scene_from_prev * motion.inv());
    const cv::Mat object = textured(11)(cv::Rect(0, 0, 140, 170)).clone();
    object.copyTo(prev(cv::Rect(60, 30, 140, 170)));
    object.copyTo(cur(cv::Rect(72, 30, 140, 170)));
    Box2 box;
    box.cx_px = 60 + 70;
    box.cy_px = 30 + 85;
    box.half_w_px = 70;
    box.half_h_px = 85;
    CameraMotionEstimator est;
    std::string why;
    REQUIRE(est.configure(kW, kH, CameraMotionParams {}, &why));
    est.estimate(prev, nullptr, 0);
    REQUIRE(est.estimate(cur, &box, 1));
    CHECK(max_corner_error(est.H_cur_from_prev(), motion) < 0.25);
}

TEST_CASE("camera motion: bad input and a blank scene")
{
    struct Case {
        const char* name;
        CameraMotionParams p;
    };
    std::vector<Case> bad(4, Case {"", CameraMotionParams {}});
    bad[0].name = "too few features";
    bad[0].p.max_features = 3;
    bad[1].name = "quality out of range";
    bad[1].p.feature_quality = 1.5;
    bad[2].name = "fewer inliers than a homography needs";
    bad[2].p.min_inliers = 3;
    bad[3].name = "no RANSAC threshold";
    bad[3].p.ransac_threshold_px = 0;
    for (const Case& k : bad) {
        CAPTURE(k.name);
        std::string why;
        CameraMotionEstimator est;
        CHECK_FALSE(est.configure(kW, kH, k.p, &why));
        CHECK(why.find("camera motion") != std::string::npos);
    }
    CameraMotionEstimator est;
    std::string why;
    REQUIRE(est.configure(kW, kH, CameraMotionParams {}, &why));
    const cv::Mat blank(kH, kW, CV_8UC1, cv::Scalar(128));
    est.estimate(blank, nullptr, 0);
    CHECK_FALSE(est.estimate(blank, nullptr, 0));
    CHECK(est.failures() == 1);
    CHECK(est.H_cur_from_prev() == cv::Matx33d::eye());
    const cv::Mat wrong(kH / 2, kW, CV_8UC1, cv::Scalar(0));
    CHECK_FALSE(est.estimate(wrong, nullptr, 0));
}

TEST_CASE("the tracker's ground mapping follows a panning camera")
{
    // The fast-pan sequence (up to 2.4 px per frame): with compensation, the ground point under any image
    // pixel stays where the true pan puts it, and so do the tracks' ground states (across the view, the
    // depth being the detections' noise); without, both are off by the pan. (Identities over whole
    // panning scenes are scored by `ocellus-eval mot --scenes pan`.)
    synth::SynthParams sp = synth::panning_scene(2);
    sp.frames = 120; // a full period of the pan, fast enough for a unit test
    const synth::SynthSequence s = synth::make_sequence(sp);
    double state_error_dm[2] = {0, 0};
    for (int mc = 0; mc < 2; ++mc) {
        TrackerParams p;
        p.image_width = sp.width;
        p.image_height = sp.height;
        p.H_ground_from_image = s.H_ground_from_image;
        p.particles = 60;
        p.colour.pixel_step = 2;
        p.dynamics_sigma = 0.5;
        p.damping = 0.5;
        p.detection_sigma = 2.0;
        p.gate = 12;
        p.max_spread = 8;
        p.motion_compensation = mc == 1;
        MultiTargetTracker tracker;
        std::string why;
        REQUIRE_MESSAGE(tracker.configure(p, &why), why);
        std::vector<MotBox> out;
        double worst_dm = 0;
        double error_sum = 0;
        int matched = 0;
        for (std::size_t f = 0; f < s.frames.size(); ++f) {
            const std::vector<Detection>& d = s.detections[f];
            REQUIRE(tracker.process(view_of(s.frames[f]), d.data(), static_cast<int>(d.size()), &why));
            for (int i = 0; i < tracker.track_count(); ++i) {
                const TrackOutput& t = tracker.tracks()[i];
                const MotBox tb {static_cast<int>(f) + 1, t.id, t.left_px, t.top_px, t.width_px, t.height_px, 1};
                out.push_back(tb);
                // The walker this track covers (IoU >= 0.5) and its true ground point.
                for (const MotBox& g : s.gt) {
                    if (g.frame == tb.frame && box_iou(g, tb) >= 0.5) {
                        const cv::Vec3d w = s.H_ground_from_image *
                            cv::Vec3d(g.left_px + 0.5 * g.width_px + s.pan_px[f], g.top_px + g.height_px, 1);
                        error_sum += std::abs(t.x_ground - w[0] / w[2]); // across: where the pan moves it
                        ++matched;
                        break;
                    }
                }
            }
            // A foot point in the lower image, to ground by the tracker's map and by the true pan.
            const cv::Vec3d u(0.5 * sp.width, 0.8 * sp.height, 1);
            const cv::Vec3d a = tracker.H_ground_from_image() * u;
            const cv::Vec3d b = s.H_ground_from_image * cv::Vec3d(u[0] + s.pan_px[f], u[1], 1);
            worst_dm = std::max(worst_dm, std::hypot(a[0] / a[2] - b[0] / b[2], a[1] / a[2] - b[1] / b[2]));
        }
        REQUIRE(matched > 0);
        state_error_dm[mc] = error_sum / matched;
        const MotScores sc = score_mot(s.gt, out, MotMetricsParams {});
        const std::string label = mc == 1 ? "motion compensation on" : "motion compensation off";
        MESSAGE(label, ": MOTA ", sc.mota, " IDF1 ", sc.idf1, " switches ", sc.id_switches, ", worst ground error ",
            worst_dm, " dm, mean track state error across ", state_error_dm[mc], " dm over ", matched,
            " matches, failed frames ", tracker.camera_motion().failures());
        CHECK(sc.mota > 0.3);
        if (mc == 1) {
            CHECK(worst_dm < 1.0); // 1 dm at 6 m is 5 px: a few tenths of a pixel per frame over 300 frames
            CHECK(tracker.camera_motion().failures() == 0);
        } else {
            CHECK(worst_dm > 5.0); // the uncompensated map is off by the whole pan (45 px)
        }
    }
    CHECK(state_error_dm[1] < 0.3 * state_error_dm[0]);
}
