// The colour model, and the tracker on generated sequences: identities kept through a crossing,
// determinism for a seed, and no heap allocation per frame after configure().

#include "alloc_counter.h"
#include "mot/colour_model.h"
#include "mot/metrics.h"
#include "mot/sort_tracker.h"
#include "mot/tracker.h"
#include "synth_sequence.h"

#include <doctest/doctest.h>
#include <opencv2/imgproc.hpp>

#include <algorithm>
#include <cmath>
#include <limits>
#include <numeric>
#include <string>
#include <vector>

using namespace ocellus;
using namespace ocellus::mot;

namespace {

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

TrackerParams params_for(const synth::SynthSequence& s, const synth::SynthParams& sp)
{
    TrackerParams p;
    p.image_width = sp.width;
    p.image_height = sp.height;
    p.H_ground_from_image = s.H_ground_from_image;
    p.particles = 60;
    p.colour.pixel_step = 2;
    p.dynamics_sigma = 0.5; // the evaluation's ground-plane settings (decimetres)
    p.damping = 0.5;
    p.detection_sigma = 2.0;
    p.gate = 12;
    p.max_spread = 8;
    p.seed = 3;
    return p;
}

// The ground-truth rows of frame index f (0-based), and a ground-truth box as an exact detection.
std::vector<MotBox> gt_at(const synth::SynthSequence& s, int f)
{
    std::vector<MotBox> boxes;
    for (const MotBox& g : s.gt) {
        if (g.frame == f + 1) {
            boxes.push_back(g);
        }
    }
    return boxes;
}

Detection exact_detection(const MotBox& g)
{
    return Detection {g.left_px, g.top_px, g.width_px, g.height_px, 1};
}

// Runs the tracker over the sequence and returns its output as MOTChallenge result rows.
std::vector<MotBox> run(const synth::SynthSequence& s, const TrackerParams& p)
{
    MultiTargetTracker tracker;
    std::string why;
    REQUIRE_MESSAGE(tracker.configure(p, &why), why);
    std::vector<MotBox> out;
    for (std::size_t f = 0; f < s.frames.size(); ++f) {
        const std::vector<Detection>& d = s.detections[f];
        REQUIRE_MESSAGE(tracker.process(view_of(s.frames[f]), d.data(), static_cast<int>(d.size()), &why), why);
        for (int i = 0; i < tracker.track_count(); ++i) {
            const TrackOutput& t = tracker.tracks()[i];
            MotBox b;
            b.frame = static_cast<int>(f) + 1;
            b.id = t.id;
            b.left_px = t.left_px;
            b.top_px = t.top_px;
            b.width_px = t.width_px;
            b.height_px = t.height_px;
            out.push_back(b);
        }
    }
    return out;
}

} // namespace

TEST_CASE("colour model: histogram, Bhattacharyya and a mean-shift step")
{
    ColourModelParams cp;
    cv::Mat img(120, 160, CV_8UC3, cv::Scalar(90, 90, 90));
    cv::rectangle(img, cv::Rect(60, 30, 20, 25), cv::Scalar(30, 30, 220), cv::FILLED); // red top
    cv::rectangle(img, cv::Rect(60, 55, 20, 25), cv::Scalar(220, 60, 30), cv::FILLED); // blue bottom
    cv::Mat hsv;
    cv::cvtColor(img, hsv, cv::COLOR_BGR2HSV);
    cv::Mat bins(img.rows, img.cols, CV_16UC1);
    compute_bin_image(hsv, cp, bins);
    std::vector<float> ref(cp.bins());
    std::vector<float> cur(cp.bins());
    const Box2 truth {70, 55, 10, 25};
    REQUIRE(region_histogram(bins, cp, truth, ref.data()));
    CHECK(std::accumulate(ref.begin(), ref.end(), 0.0) == doctest::Approx(1.0));
    CHECK(bhattacharyya_coefficient(ref.data(), ref.data(), cp.bins()) == doctest::Approx(1.0));
    // The top and bottom halves differ: the flipped object is a poor match.
    cv::Mat flipped;
    cv::flip(img(cv::Rect(60, 30, 20, 50)), flipped, 0);
    cv::Mat img2 = img.clone();
    flipped.copyTo(img2(cv::Rect(60, 30, 20, 50)));
    cv::cvtColor(img2, hsv, cv::COLOR_BGR2HSV);
    cv::Mat bins2(img.rows, img.cols, CV_16UC1);
    compute_bin_image(hsv, cp, bins2);
    REQUIRE(region_histogram(bins2, cp, truth, cur.data()));
    CHECK(bhattacharyya_coefficient(ref.data(), cur.data(), cp.bins()) < 0.3);
    // Mean-shift from an offset start moves towards the object.
    Box2 b {78, 60, 10, 25};
    for (int i = 0; i < 10; ++i) {
        REQUIRE(region_histogram(bins, cp, b, cur.data()));
        REQUIRE(mean_shift_step(bins, cp, ref.data(), cur.data(), &b));
    }
    CHECK(std::abs(b.cx_px - 70) < 2.0);
    CHECK(std::abs(b.cy_px - 55) < 3.0);
    // Outside the image there is no histogram.
    CHECK_FALSE(region_histogram(bins, cp, Box2 {-50, -50, 10, 10}, cur.data()));
}

TEST_CASE("tracker parameters are validated")
{
    TrackerParams p;
    std::string why;
    CHECK_FALSE(p.valid(&why)); // no image size
    p.image_width = 64;
    p.image_height = 48;
    CHECK(p.valid(&why));
    p.alpha_max = 1.5;
    CHECK_FALSE(p.valid(&why));
    CHECK(why.find("alpha_max") != std::string::npos);
    p.alpha_max = 0.5;
    p.confirm_frames = 0;
    CHECK_FALSE(p.valid(&why));
    CHECK(why.find("confirm_frames") != std::string::npos);
    p.confirm_frames = 3;
    p.meanshift_max_occlusion = 1.5;
    CHECK_FALSE(p.valid(&why));
    CHECK(why.find("meanshift_max_occlusion") != std::string::npos);
    p.meanshift_max_occlusion = 0.1;
    p.detection_likelihood_px = -1;
    CHECK_FALSE(p.valid(&why));
    CHECK(why.find("detection_likelihood_px") != std::string::npos);
    p.detection_likelihood_px = std::numeric_limits<double>::quiet_NaN();
    CHECK_FALSE(p.valid(&why));
    p.detection_likelihood_px = 0;
    CHECK(p.valid(&why));
    p.birth_max_iou = 1.5;
    CHECK_FALSE(p.valid(&why));
    CHECK(why.find("birth_max_iou") != std::string::npos);
    p.birth_max_iou = 0.3;
    p.max_occluded_frames = -1;
    CHECK_FALSE(p.valid(&why));
    CHECK(why.find("max_occluded_frames") != std::string::npos);
    p.max_occluded_frames = 60;
    p.occluded_min_fraction = 0;
    CHECK_FALSE(p.valid(&why));
    CHECK(why.find("occluded_min_fraction") != std::string::npos);
    p.occluded_min_fraction = 0.3;
    p.H_ground_from_image = cv::Matx33d::zeros();
    CHECK_FALSE(p.valid(&why));
    CHECK(why.find("singular") != std::string::npos);
}

TEST_CASE("identities are kept through a crossing")
{
    // Two people cross, the nearer one fully occluding the other for a few frames, on four seeds of
    // the sequence (noise, detection jitter, misses). Figures at the time of writing (mean MOTA, mean
    // IDF1, switches in all): mean-shift + nearest gated 0.94, 0.97, 0; mean-shift + Hungarian 0.93,
    // 0.96, 0; without mean-shift 0.91, 0.95, 0.
    struct Case {
        const char* name;
        bool meanshift;
        Association association;
    };
    const Case cases[] = {
        {"mean-shift, nearest gated", true, Association::NearestGated},
        {"mean-shift, Hungarian", true, Association::Hungarian},
        {"no mean-shift, nearest gated", false, Association::NearestGated},
    };
    constexpr int kSeeds = 4;
    std::vector<synth::SynthSequence> seqs;
    const synth::SynthParams sp = synth::crossing_pair();
    for (uint64_t seed = 1; seed <= kSeeds; ++seed) {
        synth::SynthParams q = sp;
        q.seed = seed;
        seqs.push_back(synth::make_sequence(q));
    }
    for (const Case& c : cases) {
        CAPTURE(c.name);
        int switches = 0;
        int extra_tracks = 0;
        double idf1 = 0;
        double mota = 0;
        for (uint64_t seed = 1; seed <= kSeeds; ++seed) {
            const synth::SynthSequence& s = seqs[seed - 1];
            TrackerParams p = params_for(s, sp);
            p.use_meanshift = c.meanshift;
            p.association = c.association;
            p.seed = seed;
            const MotScores sc = score_mot(s.gt, run(s, p), MotMetricsParams {});
            switches += sc.id_switches;
            extra_tracks += sc.result_tracks - 2;
            idf1 += sc.idf1 / kSeeds;
            mota += sc.mota / kSeeds;
        }
        MESSAGE(std::string(c.name), ": mean MOTA ", mota, " mean IDF1 ", idf1, " switches ", switches,
            " extra tracks ", extra_tracks);
        CHECK(switches <= 1);
        CHECK(idf1 > 0.9);
        CHECK(mota > 0.85);
    }
}

TEST_CASE("the associated detection as an observation tightens the boxes")
{
    // On the crossing seeds, the boxes matched to the ground truth overlap it more (MOTP, mean IoU) when the
    // detection's foot point also weights the particles than when it only draws them. Figures at the time
    // of writing: mean MOTP 0.76 without, 0.84 (mean-shift) and 0.85 (without) with.
    constexpr int kSeeds = 4;
    const synth::SynthParams sp = synth::crossing_pair();
    for (const bool meanshift : {true, false}) {
        CAPTURE(meanshift);
        double motp[2] = {0, 0};
        for (uint64_t seed = 1; seed <= kSeeds; ++seed) {
            synth::SynthParams q = sp;
            q.seed = seed;
            const synth::SynthSequence s = synth::make_sequence(q);
            for (int k = 0; k < 2; ++k) {
                TrackerParams p = params_for(s, sp);
                p.use_meanshift = meanshift;
                p.detection_likelihood_px = k == 0 ? 0.0 : 3.0;
                p.seed = seed;
                motp[k] += score_mot(s.gt, run(s, p), MotMetricsParams {}).motp / kSeeds;
            }
        }
        MESSAGE("mean MOTP without the detection likelihood ", motp[0], ", with ", motp[1]);
        CHECK(motp[1] > motp[0] + 0.03);
    }
}

TEST_CASE("the tracker is deterministic for a seed")
{
    const synth::SynthParams sp = synth::crossing_pair();
    const synth::SynthSequence s = synth::make_sequence(sp);
    const TrackerParams p = params_for(s, sp);
    const std::vector<MotBox> a = run(s, p);
    const std::vector<MotBox> b = run(s, p);
    REQUIRE(a.size() == b.size());
    for (std::size_t i = 0; i < a.size(); ++i) {
        CHECK(a[i].id == b[i].id);
        CHECK(a[i].left_px == b[i].left_px);
        CHECK(a[i].top_px == b[i].top_px);
    }
}

TEST_CASE("no heap allocation per frame after configure")
{
    const synth::SynthParams sp = synth::crossing_pair();
    const synth::SynthSequence s = synth::make_sequence(sp);
    for (Association a : {Association::NearestGated, Association::Hungarian}) {
        TrackerParams p = params_for(s, sp);
        p.association = a;
        p.motion_compensation = false; // OpenCV's corner detector, LK and RANSAC allocate (camera_motion.h)
        MultiTargetTracker tracker;
        std::string why;
        REQUIRE(tracker.configure(p, &why));
        ocellus::test::reset_allocation_count();
        ocellus::test::set_allocation_counting(true);
        bool ok = true;
        for (std::size_t f = 0; f < s.frames.size(); ++f) {
            const std::vector<Detection>& d = s.detections[f];
            ok = tracker.process(view_of(s.frames[f]), d.data(), static_cast<int>(d.size()), &why) && ok;
        }
        ocellus::test::set_allocation_counting(false);
        CHECK(ok);
        CHECK(ocellus::test::allocation_count() == 0);
        CHECK(tracker.track_count() == 2);
    }
}

TEST_CASE("a new track is reported once confirmed; a false detection never is")
{
    // The crossing's first frames, with its walkers' exact boxes as detections and one false detection on
    // frame 2 only.
    const synth::SynthParams sp = synth::crossing_pair();
    const synth::SynthSequence s = synth::make_sequence(sp);
    for (int confirm : {1, 3}) {
        CAPTURE(confirm);
        TrackerParams p = params_for(s, sp);
        p.confirm_frames = confirm;
        MultiTargetTracker tracker;
        std::string why;
        REQUIRE(tracker.configure(p, &why));
        for (int f = 0; f < 8; ++f) {
            std::vector<Detection> d;
            for (const MotBox& g : gt_at(s, f)) {
                d.push_back(exact_detection(g));
            }
            const std::size_t walkers = d.size();
            if (f == 1) {
                d.push_back(Detection {150, 20, 20, 60, 1}); // far from both walkers
            }
            REQUIRE(tracker.process(view_of(s.frames[f]), d.data(), static_cast<int>(d.size()), &why));
            CAPTURE(f);
            if (f + 1 < confirm) {
                CHECK(tracker.track_count() == 0); // tentative: not reported
                continue;
            }
            // From the confirm_frames-th frame the walkers are reported with ids 1 and 2; the false
            // detection only when tracks are reported at birth. No id is spent on a tentative track.
            REQUIRE(walkers == 2);
            if (confirm == 1) {
                CHECK(tracker.track_count() >= (f == 0 ? 2 : 3));
                continue;
            }
            CHECK(tracker.track_count() == 2);
            int max_id = 0;
            for (int i = 0; i < tracker.track_count(); ++i) {
                max_id = std::max(max_id, tracker.tracks()[i].id);
            }
            CHECK(max_id == 2);
        }
    }
}

TEST_CASE("a person inside another's gate gets a track of their own")
{
    // Walker 1's exact box every frame; from frame 3 a second person's box beside it (1.2 box widths to the
    // right: no overlap, about 6 dm away on the ground, inside the 12 dm gate of walker 1's track). Walker 1's
    // track takes its own detection; the other, taken by no track, starts one unless births are limited to
    // detections outside every gate (the paper's rule, birth_max_iou 0).
    const synth::SynthParams sp = synth::crossing_pair();
    const synth::SynthSequence s = synth::make_sequence(sp);
    for (const double birth_max_iou : {0.0, 0.3}) {
        CAPTURE(birth_max_iou);
        TrackerParams p = params_for(s, sp);
        p.birth_max_iou = birth_max_iou;
        MultiTargetTracker tracker;
        std::string why;
        REQUIRE(tracker.configure(p, &why));
        constexpr int kFrames = 10;
        for (int f = 0; f < kFrames; ++f) {
            std::vector<Detection> d;
            for (const MotBox& g : gt_at(s, f)) {
                if (g.id == 1) {
                    d.push_back(exact_detection(g));
                    if (f >= 3) {
                        Detection beside = exact_detection(g);
                        beside.left_px += 1.2 * g.width_px;
                        d.push_back(beside);
                    }
                }
            }
            REQUIRE(tracker.process(view_of(s.frames[f]), d.data(), static_cast<int>(d.size()), &why));
        }
        REQUIRE(tracker.track_count() >= 1);
        CHECK(tracker.track_count() == (birth_max_iou > 0 ? 2 : 1));
    }
}

TEST_CASE("a track hidden behind a nearer one waits for its person")
{
    // The crossing with exact boxes, the walker behind undetected while the boxes overlap, and
    // max_missed_frames 2, shorter than the overlap. Those frames do not count while the nearer track covers
    // it (max_occluded_frames 60): the track waits and the walker keeps their identity. Without the hold it is
    // removed and the walker comes out under a new one.
    const synth::SynthParams sp = synth::crossing_pair();
    const synth::SynthSequence s = synth::make_sequence(sp);
    for (const int max_occluded : {0, 60}) {
        CAPTURE(max_occluded);
        TrackerParams p = params_for(s, sp);
        p.max_missed_frames = 2;
        p.max_occluded_frames = max_occluded;
        MultiTargetTracker tracker;
        std::string why;
        REQUIRE(tracker.configure(p, &why));
        std::vector<int> ids;
        int hidden_frames = 0;
        for (int f = 0; f < sp.frames; ++f) {
            const std::vector<MotBox> boxes = gt_at(s, f);
            REQUIRE(boxes.size() == 2);
            std::vector<Detection> d;
            const bool overlap = box_iou(boxes[0], boxes[1]) > 0;
            hidden_frames += overlap ? 1 : 0;
            for (const MotBox& g : boxes) {
                if (!(overlap && g.id == 2)) { // walker 2 is the farther one
                    d.push_back(exact_detection(g));
                }
            }
            REQUIRE(tracker.process(view_of(s.frames[f]), d.data(), static_cast<int>(d.size()), &why));
            for (int i = 0; i < tracker.track_count(); ++i) {
                ids.push_back(tracker.tracks()[i].id);
            }
        }
        CHECK(hidden_frames > p.max_missed_frames + 1);
        std::sort(ids.begin(), ids.end());
        const auto identities = std::unique(ids.begin(), ids.end()) - ids.begin();
        CHECK(identities == (max_occluded > 0 ? 2 : 3));
    }
}

TEST_CASE("a wrong image is refused")
{
    TrackerParams p;
    p.image_width = 64;
    p.image_height = 48;
    MultiTargetTracker tracker;
    std::string why;
    REQUIRE(tracker.configure(p, &why));
    cv::Mat small(20, 20, CV_8UC3, cv::Scalar(0, 0, 0));
    CHECK_FALSE(tracker.process(view_of(small), nullptr, 0, &why));
    CHECK(why.find("configured size") != std::string::npos);
}

TEST_CASE("SORT-like baseline")
{
    SortTracker sort;
    SortParams sp;
    std::string why;
    REQUIRE(sort.configure(sp, &why));
    SUBCASE("two still detections are reported from the min_hits-th frame, ids kept")
    {
        const Detection d[2] = {{10, 10, 20, 50, 1}, {100, 10, 20, 50, 1}};
        for (int f = 1; f <= 5; ++f) {
            sort.process(d, 2);
            CHECK(sort.track_count() == (f >= sp.min_hits ? 2 : 0));
        }
        REQUIRE(sort.track_count() == 2);
        CHECK(sort.tracks()[0].id == 1);
        CHECK(sort.tracks()[1].id == 2);
        CHECK(sort.tracks()[0].left_px == doctest::Approx(10).epsilon(0.01));
        // Detections stop: nothing is reported, the tracks end after max_missed_frames.
        for (int f = 0; f <= sp.max_missed_frames; ++f) {
            sort.process(nullptr, 0);
            CHECK(sort.track_count() == 0);
        }
        sort.process(d, 2);
        sort.process(d, 2);
        sort.process(d, 2);
        REQUIRE(sort.track_count() == 2);
        CHECK(sort.tracks()[0].id == 3);
    }
    SUBCASE("the crossing sequence, without allocation")
    {
        const synth::SynthParams p = synth::crossing_pair();
        const synth::SynthSequence s = synth::make_sequence(p);
        std::vector<MotBox> out;
        out.reserve(4 * s.frames.size());
        ocellus::test::reset_allocation_count();
        ocellus::test::set_allocation_counting(true);
        for (std::size_t f = 0; f < s.frames.size(); ++f) {
            sort.process(s.detections[f].data(), static_cast<int>(s.detections[f].size()));
            for (int i = 0; i < sort.track_count(); ++i) {
                const TrackOutput& t = sort.tracks()[i];
                MotBox b;
                b.frame = static_cast<int>(f) + 1;
                b.id = t.id;
                b.left_px = t.left_px;
                b.top_px = t.top_px;
                b.width_px = t.width_px;
                b.height_px = t.height_px;
                out.push_back(b);
            }
        }
        ocellus::test::set_allocation_counting(false);
        CHECK(ocellus::test::allocation_count() == 0);
        const MotScores sc = score_mot(s.gt, out, MotMetricsParams {});
        MESSAGE("sort_like: MOTA ", sc.mota, " IDF1 ", sc.idf1, " switches ", sc.id_switches);
        CHECK(sc.mota > 0.5);
    }
}
