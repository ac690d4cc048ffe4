// CLEAR-MOT, IDF1 and the MOTChallenge parser against hand-computed small cases. Boxes are 50 x 100 px;
// two such boxes shifted horizontally by dx overlap with IoU (50 - dx) / (50 + dx), so dx = 12.5 gives
// IoU 0.6 and dx = 5 gives 45 / 55.

#include "mot/assignment.h"
#include "mot/metrics.h"

#include <doctest/doctest.h>

#include <vector>

using namespace ocellus::mot;

namespace {

MotBox box(int frame, int id, double x)
{
    MotBox b;
    b.frame = frame;
    b.id = id;
    b.left_px = x;
    b.top_px = 10;
    b.width_px = 50;
    b.height_px = 100;
    return b;
}

MotScores score(const std::vector<MotBox>& gt, const std::vector<MotBox>& res)
{
    return score_mot(gt, res, MotMetricsParams {});
}

} // namespace

TEST_CASE("IoU of shifted boxes")
{
    CHECK(box_iou(box(1, 1, 0), box(1, 1, 0)) == doctest::Approx(1.0));
    CHECK(box_iou(box(1, 1, 0), box(1, 1, 12.5)) == doctest::Approx(0.6));
    CHECK(box_iou(box(1, 1, 0), box(1, 1, 60)) == 0.0);
}

TEST_CASE("perfect tracking")
{
    std::vector<MotBox> gt;
    for (int f = 1; f <= 3; ++f) {
        gt.push_back(box(f, 1, 0));
        gt.push_back(box(f, 2, 200));
    }
    const MotScores s = score(gt, gt);
    CHECK(s.mota == doctest::Approx(1.0));
    CHECK(s.motp == doctest::Approx(1.0));
    CHECK(s.idf1 == doctest::Approx(1.0));
    CHECK(s.id_switches == 0);
    CHECK(s.fragmentations == 0);
    CHECK(s.mt == 2);
    CHECK(s.pt == 0);
    CHECK(s.ml == 0);
}

TEST_CASE("false positives and negatives")
{
    // One track over 4 frames; matched in frames 1-2 (IoU 0.6), missed in 3-4, one far box in frame 3.
    std::vector<MotBox> gt = {box(1, 1, 0), box(2, 1, 0), box(3, 1, 0), box(4, 1, 0)};
    std::vector<MotBox> res = {box(1, 7, 12.5), box(2, 7, 12.5), box(3, 8, 400)};
    const MotScores s = score(gt, res);
    CHECK(s.false_negatives == 2);
    CHECK(s.false_positives == 1);
    CHECK(s.matches == 2);
    CHECK(s.mota == doctest::Approx(1.0 - 3.0 / 4.0));
    CHECK(s.motp == doctest::Approx(0.6));
    CHECK(s.idtp == 2);
    CHECK(s.idf1 == doctest::Approx(4.0 / 7.0));
    CHECK(s.idp == doctest::Approx(2.0 / 3.0));
    CHECK(s.idr == doctest::Approx(0.5));
    CHECK(s.pt == 1); // matched in half of its frames
    CHECK(s.mt == 0);
    CHECK(s.ml == 0);
}

TEST_CASE("an identity switch")
{
    std::vector<MotBox> gt = {box(1, 1, 0), box(2, 1, 0), box(3, 1, 0), box(4, 1, 0)};
    std::vector<MotBox> res = {box(1, 1, 0), box(2, 1, 0), box(3, 2, 0), box(4, 2, 0)};
    const MotScores s = score(gt, res);
    CHECK(s.id_switches == 1);
    CHECK(s.fragmentations == 0);
    CHECK(s.mota == doctest::Approx(0.75));
    CHECK(s.idtp == 2);
    CHECK(s.idf1 == doctest::Approx(0.5));
    CHECK(s.idp == doctest::Approx(0.5));
    CHECK(s.idr == doctest::Approx(0.5));
    CHECK(s.mt == 1);

    // The per-box matches behind the timeline: frames 1-2 on result 1, the switch at frame 3.
    std::vector<MotMatch> matches;
    score_mot(gt, res, MotMetricsParams {}, &matches);
    REQUIRE(matches.size() == 4);
    const int expected_result[] = {1, 1, 2, 2};
    for (int i = 0; i < 4; ++i) {
        CAPTURE(i);
        CHECK(matches[i].frame == i + 1);
        CHECK(matches[i].gt_id == 1);
        CHECK(matches[i].result_id == expected_result[i]);
        CHECK(matches[i].id_switch == (i == 2));
    }
    // A miss is a match to -1.
    score_mot(gt, {box(1, 1, 0)}, MotMetricsParams {}, &matches);
    REQUIRE(matches.size() == 4);
    CHECK(matches[1].result_id == -1);
}

TEST_CASE("a fragmentation without a switch")
{
    std::vector<MotBox> gt;
    std::vector<MotBox> res;
    for (int f = 1; f <= 5; ++f) {
        gt.push_back(box(f, 1, 0));
        if (f != 3) {
            res.push_back(box(f, 4, 0));
        }
    }
    const MotScores s = score(gt, res);
    CHECK(s.fragmentations == 1);
    CHECK(s.id_switches == 0);
    CHECK(s.false_negatives == 1);
    CHECK(s.mota == doctest::Approx(0.8));
    CHECK(s.idf1 == doctest::Approx(8.0 / 9.0));
    CHECK(s.mt == 1); // 4 of 5 frames = 0.8
}

TEST_CASE("two identities swapped halfway")
{
    // A at x=0 and B at x=200 for 4 frames; result id 1 follows A then B, id 2 B then A.
    std::vector<MotBox> gt;
    std::vector<MotBox> res;
    for (int f = 1; f <= 4; ++f) {
        gt.push_back(box(f, 1, 0));
        gt.push_back(box(f, 2, 200));
        res.push_back(box(f, 1, f <= 2 ? 0 : 200));
        res.push_back(box(f, 2, f <= 2 ? 200 : 0));
    }
    const MotScores s = score(gt, res);
    CHECK(s.id_switches == 2);
    CHECK(s.mota == doctest::Approx(1.0 - 2.0 / 8.0));
    CHECK(s.idtp == 4);
    CHECK(s.idf1 == doctest::Approx(0.5));
}

TEST_CASE("a still valid previous match is kept over a better new one")
{
    // Frame 1: only result 1 (IoU 0.6). Frame 2: result 1 again (0.6) and result 2 exactly on the box.
    std::vector<MotBox> gt = {box(1, 1, 0), box(2, 1, 0)};
    std::vector<MotBox> res = {box(1, 1, 12.5), box(2, 1, 12.5), box(2, 2, 0)};
    const MotScores s = score(gt, res);
    CHECK(s.id_switches == 0);
    CHECK(s.false_positives == 1);
    CHECK(s.motp == doctest::Approx(0.6));
}

TEST_CASE("the per-frame matching maximises the number of matches")
{
    // A at 0, B at 20; r1 at 5 overlaps A (0.82) and B (0.54); r2 at -12.5 overlaps A only (0.6). A greedy
    // best-IoU-first matcher gives one match; the optimum is A-r2, B-r1.
    std::vector<MotBox> gt = {box(1, 1, 0), box(1, 2, 20)};
    std::vector<MotBox> res = {box(1, 1, 5), box(1, 2, -12.5)};
    const MotScores s = score(gt, res);
    CHECK(s.matches == 2);
    CHECK(s.false_positives == 0);
    CHECK(s.false_negatives == 0);
}

TEST_CASE("identity matching maximises overlapping frames, not the number of pairs")
{
    // gt 1 overlaps result 1 in 6 frames and result 2 in 1; gt 2 overlaps result 1 in 1 frame.
    // Max-cardinality would pair 1-2 and 2-1 (IDTP 2); the identity optimum pairs 1-1 (IDTP 6).
    std::vector<MotBox> gt;
    std::vector<MotBox> res;
    for (int f = 1; f <= 6; ++f) {
        gt.push_back(box(f, 1, 0));
        res.push_back(box(f, 1, 0));
    }
    gt.push_back(box(7, 1, 0));
    res.push_back(box(7, 2, 0));
    gt.push_back(box(8, 2, 300));
    res.push_back(box(8, 1, 300));
    const MotScores s = score(gt, res);
    CHECK(s.idtp == 6);
    CHECK(s.idf1 == doctest::Approx(12.0 / 16.0));
}

TEST_CASE("frames with results but no ground truth count as false positives")
{
    std::vector<MotBox> gt = {box(1, 1, 0)};
    std::vector<MotBox> res = {box(1, 1, 0), box(2, 1, 0)};
    const MotScores s = score(gt, res);
    CHECK(s.false_positives == 1);
    CHECK(s.mota == doctest::Approx(0.0));
}

TEST_CASE("assignment solver")
{
    Assignment a;
    a.reserve(3, 3);
    int r2c[3];
    SUBCASE("square")
    {
        const double c[9] = {4, 1, 3, 2, 0, 5, 3, 2, 2};
        CHECK(a.solve(c, 3, 3, r2c) == 3);
        CHECK(r2c[0] == 1);
        CHECK(r2c[1] == 0);
        CHECK(r2c[2] == 2);
    }
    SUBCASE("more rows than columns, forbidden entries")
    {
        const double F = Assignment::kForbidden;
        const double c[6] = {F, 1, 2, F, F, F};
        CHECK(a.solve(c, 3, 2, r2c) == 2);
        CHECK(r2c[0] == 1);
        CHECK(r2c[1] == 0);
        CHECK(r2c[2] == -1);
    }
}

TEST_CASE("parser")
{
    std::vector<MotBox> out;
    std::string why;
    SUBCASE("ground truth with ignored rows and blank lines")
    {
        REQUIRE(parse_mot_text("1,1,10,20,30,40,1,1,1\n\n1,2,0,0,5,5,0,7,1\r\n2,1,11,20,30,40,1,1,0.5\n", "gt.txt",
            MotFileKind::GroundTruth, &out, &why));
        REQUIRE(out.size() == 2);
        CHECK(out[1].frame == 2);
        CHECK(out[1].left_px == 11);
    }
    SUBCASE("results keep all rows")
    {
        REQUIRE(parse_mot_text("1, 3, 10.5, 20, 30, 40, -1, -1, -1, -1\n", "r.txt", MotFileKind::Result, &out, &why));
        REQUIRE(out.size() == 1);
        CHECK(out[0].id == 3);
        CHECK(out[0].left_px == 10.5);
    }
    struct Bad {
        const char* text;
        const char* message;
    };
    const Bad bad[] = {
        {"1,1,10,20,30,40\n1,2,3\n", "f.txt:2: expected at least 6"},
        {"1,1,10,x,30,40\n", "f.txt:1: column 4 is not a number: 'x'"},
        {"0,1,10,20,30,40\n", "f.txt:1: frame must be a positive integer"},
        {"1,1,10,20,-3,40\n", "f.txt:1: width and height must be >= 0"},
        {"1,1,10,20,3,40\n1,1,10,20,3,40\n", "f.txt:2: id 1 appears twice in frame 1 (first at line 1)"},
        {"1,-1,10,20,3,40\n", "f.txt:1: id must be >= 0"},
    };
    for (const Bad& b : bad) {
        CAPTURE(b.text);
        CHECK_FALSE(parse_mot_text(b.text, "f.txt", MotFileKind::Result, &out, &why));
        CHECK(why.find(b.message) == 0);
    }
    CHECK(parse_mot_text("1,-1,10,20,3,40,0.9\n1,-1,10,20,3,40,0.8\n", "det.txt", MotFileKind::Detections, &out, &why));
    CHECK(out.size() == 2);
    CHECK_FALSE(read_mot_file("/nonexistent/gt.txt", MotFileKind::GroundTruth, &out, &why));
    CHECK(why.find("/nonexistent/gt.txt: cannot open") == 0);
}
