// The template tracker of the head mode on a real frame of the bundled recording: known integer and
// sub-pixel shifts are recovered, a shift near the border keeps the window inside the image, and a
// flat frame loses the target.
#include "head/template_tracker.h"

#include <doctest/doctest.h>
#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>

#include <string>

using namespace ocellus;
using namespace ocellus::head;

namespace {
cv::Mat frame0()
{
    const std::string path = std::string(OCELLUS_TEST_DATA) + "/recordings/default/cam0/data/1700000000000000000.png";
    cv::Mat m = cv::imread(path, cv::IMREAD_GRAYSCALE);
    REQUIRE_MESSAGE(!m.empty(), path);
    return m;
}

cv::Mat shifted(const cv::Mat& src, double dx, double dy)
{
    cv::Mat out;
    const cv::Matx23d M(1, 0, dx, 0, 1, dy);
    cv::warpAffine(src, out, M, src.size(), cv::INTER_CUBIC, cv::BORDER_REFLECT);
    return out;
}
} // namespace

TEST_CASE("the template tracker recovers known shifts")
{
    const cv::Mat f0 = frame0();
    TemplateTrackerParams p;
    p.image_width = f0.cols;
    p.image_height = f0.rows;
    TemplateTracker t;
    std::string why;
    REQUIRE_MESSAGE(t.configure(p, &why), why);
    REQUIRE(t.init(view_of(f0, 0), 320, 240, &why));
    struct Case {
        double dx, dy, tol;
    };
    const Case cases[] = {{0, 0, 0.02}, {7, -4, 0.05}, {12.5, 3.25, 0.3}, {-20.3, 15.6, 0.3}};
    for (const Case& c : cases) {
        CAPTURE(c.dx);
        CAPTURE(c.dy);
        TemplateTracker tc = t; // from the start point each time
        const cv::Mat f = shifted(f0, c.dx, c.dy);
        const TrackResult r = tc.track(view_of(f, 1));
        REQUIRE(r.found);
        CHECK(r.score > 0.9);
        CHECK(std::abs(r.u_px - (320 + c.dx)) < c.tol);
        CHECK(std::abs(r.v_px - (240 + c.dy)) < c.tol);
    }
}

TEST_CASE("the tracker keeps its window inside the image and loses a flat frame")
{
    const cv::Mat f0 = frame0();
    TemplateTrackerParams p;
    p.image_width = f0.cols;
    p.image_height = f0.rows;
    TemplateTracker t;
    std::string why;
    REQUIRE(t.configure(p, &why));
    REQUIRE(t.init(view_of(f0, 0), 30, 25, &why)); // near the corner: the template is moved inside
    const TrackResult near_corner = t.track(view_of(f0, 1));
    REQUIRE(near_corner.found);
    CHECK(near_corner.u_px == doctest::Approx(30).epsilon(1e-3));
    CHECK(near_corner.v_px == doctest::Approx(25).epsilon(1e-3));
    const cv::Mat flat(f0.size(), CV_8UC1, cv::Scalar(128));
    CHECK_FALSE(t.track(view_of(flat, 2)).found);
    p.template_px = 40;
    CHECK_FALSE(t.configure(p, &why));
    CHECK(why.find("odd") != std::string::npos);
    p.template_px = 41;
    p.image_width = 100;
    CHECK_FALSE(t.configure(p, &why));
    CHECK(why.find("121 px") != std::string::npos);
}
