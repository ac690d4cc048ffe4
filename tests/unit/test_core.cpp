#include "core/frame_stats.h"
#include "core/image.h"
#include "core/latency.h"

#include <doctest/doctest.h>
#include <opencv2/imgproc.hpp>

using namespace ocellus;

TEST_CASE("LatencyRecorder gives nearest-rank percentiles over the retained window")
{
    struct Case {
        std::vector<double> samples;
        std::size_t capacity;
        double p;
        double expected;
    };
    const Case cases[] = {
        {{}, 8, 50, 0.0}, {{5}, 8, 99, 5.0}, {{1, 2, 3, 4}, 8, 50, 2.0}, {{1, 2, 3, 4}, 8, 100, 4.0},
        {{4, 3, 2, 1}, 8, 25, 1.0}, {{10, 10, 1, 2, 3}, 3, 100, 3.0}, // only the last three are kept
    };
    for (const Case& c : cases) {
        LatencyRecorder r(c.capacity);
        for (double s : c.samples) {
            r.record(s);
        }
        CHECK(r.count() == c.samples.size());
        CHECK(r.percentile(c.p) == doctest::Approx(c.expected));
    }
    LatencyRecorder r(1000);
    for (int i = 1; i <= 1000; ++i) {
        r.record(i);
    }
    CHECK(r.percentile(50) == 500);
    CHECK(r.percentile(99) == 990);
    CHECK(r.max_ms() == 1000);
}

TEST_CASE("ImageView wraps a Mat without copying and converts formats")
{
    cv::Mat bgr(4, 6, CV_8UC3, cv::Scalar(10, 20, 30));
    const ImageView v = view_of(bgr, 42);
    CHECK(v.data == bgr.data);
    CHECK(v.format == PixelFormat::Bgr8);
    CHECK(v.t_ns == 42);
    CHECK(v.mat().data == bgr.data);
    cv::Mat grey;
    to_grey(v, grey);
    CHECK(grey.type() == CV_8UC1);
    CHECK(grey.at<uint8_t>(0, 0) == cv::saturate_cast<uint8_t>(0.114 * 10 + 0.587 * 20 + 0.299 * 30));
    CHECK(view_of(cv::Mat(2, 2, CV_32FC1), 0).empty());
}

TEST_CASE("FrameStats measures level, clipping and focus")
{
    FrameStats stats;
    std::string why;
    REQUIRE(stats.configure({}, &why));

    SUBCASE("flat image: no clipping, no focus energy")
    {
        cv::Mat flat(48, 64, CV_8UC1, cv::Scalar(100));
        const FrameStatsResult r = stats.process(view_of(flat, 7));
        CHECK(r.t_ns == 7);
        CHECK(r.mean_level == doctest::Approx(100));
        CHECK(r.dark_fraction == 0);
        CHECK(r.bright_fraction == 0);
        CHECK(r.focus == doctest::Approx(0));
    }
    SUBCASE("half black, half white")
    {
        cv::Mat img(48, 64, CV_8UC1, cv::Scalar(0));
        img(cv::Rect(32, 0, 32, 48)).setTo(255);
        const FrameStatsResult r = stats.process(view_of(img, 0));
        CHECK(r.mean_level == doctest::Approx(127.5));
        CHECK(r.dark_fraction == doctest::Approx(0.5));
        CHECK(r.bright_fraction == doctest::Approx(0.5));
        CHECK(r.focus > 0);
    }
    SUBCASE("blur lowers the focus measure")
    {
        cv::Mat noise(120, 160, CV_8UC1);
        cv::randu(noise, 0, 255);
        cv::Mat blurred;
        cv::GaussianBlur(noise, blurred, cv::Size(7, 7), 2.0);
        CHECK(stats.process(view_of(blurred, 0)).focus < 0.2 * stats.process(view_of(noise, 0)).focus);
    }
    SUBCASE("invalid parameters are refused with a reason")
    {
        FrameStatsParams p;
        p.dark_level = 200;
        p.bright_level = 100;
        CHECK_FALSE(stats.configure(p, &why));
        CHECK(why.find("dark_level") != std::string::npos);
    }
}

TEST_CASE("TextureTiles counts tiles with corner-like texture")
{
    TextureTiles tiles;
    std::string why;
    TextureTilesParams p;
    p.tile_px = 16;
    REQUIRE(tiles.configure(p, &why));

    cv::Mat img(66, 130, CV_8UC1, cv::Scalar(128)); // 4 x 8 tiles of 16 px plus the 1 px margins
    // A checkerboard in the left half: strong gradients in both directions.
    for (int y = 0; y < img.rows; ++y) {
        for (int x = 0; x < 65; ++x) {
            img.at<uint8_t>(y, x) = ((x / 4 + y / 4) % 2) ? 230 : 20;
        }
    }
    // Vertical stripes in the right quarter: an edge, not a corner (one eigenvalue only).
    for (int y = 0; y < img.rows; ++y) {
        for (int x = 97; x < img.cols; ++x) {
            img.at<uint8_t>(y, x) = ((x / 4) % 2) ? 230 : 20;
        }
    }
    const TextureTilesResult r = tiles.process(view_of(img, 0));
    CHECK(r.tiles == 32);
    CHECK(r.textured_tiles == 16);

    p.tile_px = 2;
    CHECK_FALSE(tiles.configure(p, &why));
}
