// The Highway kernels of the colour model against the scalar reference: histograms, Bhattacharyya
// coefficients and mean-shift steps on boxes of many sizes and positions (inside, cut by the border), for
// several pixel steps.

#include "mot/colour_model.h"

#include <doctest/doctest.h>
#include <opencv2/imgproc.hpp>

#include <cmath>
#include <random>
#include <string>
#include <vector>

using namespace ocellus::mot;

namespace {

cv::Mat random_bins(const ColourModelParams& p, int w, int h, uint64_t seed)
{
    // Blobs of colour over noise, so that histograms are peaked like a person's and mean-shift moves.
    std::mt19937_64 rng(seed);
    std::uniform_int_distribution<int> u8(0, 255);
    cv::Mat bgr(h, w, CV_8UC3);
    for (int y = 0; y < h; ++y) {
        for (int x = 0; x < w; ++x) {
            bgr.at<cv::Vec3b>(y, x) = cv::Vec3b(static_cast<uint8_t>(u8(rng)), static_cast<uint8_t>(u8(rng)),
                static_cast<uint8_t>(u8(rng)));
        }
    }
    for (int i = 0; i < 25; ++i) {
        cv::ellipse(bgr, cv::Point(u8(rng) * w / 256, u8(rng) * h / 256), cv::Size(8 + u8(rng) / 8, 8 + u8(rng) / 6),
            0, 0, 360, cv::Scalar(u8(rng), u8(rng), u8(rng)), cv::FILLED);
    }
    cv::Mat hsv;
    cv::cvtColor(bgr, hsv, cv::COLOR_BGR2HSV);
    cv::Mat bins(h, w, CV_16UC1);
    compute_bin_image(hsv, p, bins);
    return bins;
}

} // namespace

TEST_CASE("colour model: the SIMD path agrees with the scalar reference")
{
    struct Case {
        const char* name;
        double cx, cy, hw, hh;
    };
    const Case boxes[] = {
        {"small, inside", 100.3, 80.7, 6.2, 14.9},
        {"person-sized", 160.5, 120.25, 14.0, 45.0},
        {"wide (more than one chunk per row)", 320.0, 200.0, 300.0, 30.0},
        {"cut by the left and top border", 5.5, 10.0, 20.0, 40.0},
        {"cut by the right and bottom border", 630.0, 470.0, 25.0, 50.0},
        {"barely one pixel", 50.5, 50.5, 0.9, 1.2},
    };
    double worst_shift = 0;
    for (int step : {1, 2, 3}) {
        ColourModelParams p;
        p.pixel_step = step;
        const cv::Mat bins = random_bins(p, 640, 480, 17 + step);
        const int nb = p.bins();
        std::vector<float> ref(nb), hs(nb), hv(nb), other(nb);
        Box2 rb;
        rb.cx_px = 300;
        rb.cy_px = 240;
        rb.half_w_px = 20;
        rb.half_h_px = 50;
        ColourModelParams scalar = p;
        scalar.simd = false;
        REQUIRE(region_histogram(bins, scalar, rb, ref.data()));
        for (const Case& c : boxes) {
            const std::string name = c.name;
            CAPTURE(name);
            CAPTURE(step);
            Box2 b;
            b.cx_px = c.cx;
            b.cy_px = c.cy;
            b.half_w_px = c.hw;
            b.half_h_px = c.hh;
            const bool ok_s = region_histogram(bins, scalar, b, hs.data());
            const bool ok_v = region_histogram(bins, p, b, hv.data());
            REQUIRE(ok_s == ok_v);
            if (!ok_s) {
                continue;
            }
            double worst = 0;
            for (int i = 0; i < nb; ++i) {
                worst = std::max(worst, static_cast<double>(std::abs(hs[i] - hv[i])));
            }
            CHECK(worst < 1e-5);
            const double rho_s = bhattacharyya_coefficient(hs.data(), ref.data(), nb, false);
            const double rho_v = bhattacharyya_coefficient(hv.data(), ref.data(), nb, true);
            CHECK(rho_s == doctest::Approx(rho_v).epsilon(1e-5));
            Box2 ms = b;
            Box2 mv = b;
            const bool step_s = mean_shift_step(bins, scalar, ref.data(), hs.data(), &ms);
            const bool step_v = mean_shift_step(bins, p, ref.data(), hs.data(), &mv);
            REQUIRE(step_s == step_v);
            // Both paths weigh the same pixels (kernel_span), so only float against double rounding of
            // the weights is left: measured at most 1.2e-6 px on these boxes (it was 0.05 px on x86 and
            // 0.3 px on arm while each path decided by itself which rim pixels were inside).
            CHECK(std::abs(ms.cx_px - mv.cx_px) < 1e-3);
            CHECK(std::abs(ms.cy_px - mv.cy_px) < 1e-3);
            worst_shift = std::max({worst_shift, std::abs(ms.cx_px - mv.cx_px), std::abs(ms.cy_px - mv.cy_px)});
        }
    }
    // Bhattacharyya on lengths that leave a tail after the last full vector.
    for (int n : {1, 7, 17, 144, 1000}) {
        std::vector<float> a(n), b(n);
        for (int i = 0; i < n; ++i) {
            a[i] = static_cast<float>((i * 37) % 11) / 11.0f;
            b[i] = static_cast<float>((i * 53) % 7) / 7.0f;
        }
        CAPTURE(n);
        CHECK(bhattacharyya_coefficient(a.data(), b.data(), n, true) ==
            doctest::Approx(bhattacharyya_coefficient(a.data(), b.data(), n, false)).epsilon(1e-5));
    }
    MESSAGE("SIMD target: ", std::string(colour_simd_target()), ", mean-shift step difference at most ", worst_shift, " px");
}
