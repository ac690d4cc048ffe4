// Unit tests of the census stereo matcher: census bits and Hamming costs on known inputs, the SIMD
// kernels against scalar references on every instruction set compiled in, SGM on synthetic pairs with
// exact disparities (integer and fractional shifts, fronto-parallel layers with occlusions), the
// row-dependent range, half resolution, parameter checks and no allocation in compute().

#include "alloc_counter.h"
#include "stereo/census.h"
#include "stereo/stereo_matcher.h"
#include "stereo/stereo_simd.h"

#include <doctest/doctest.h>
#include <opencv2/core.hpp>
#include <opencv2/imgproc.hpp>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <functional>
#include <hwy/targets.h>
#include <random>
#include <vector>

using namespace ocellus;

namespace {

// Runs f once per instruction set compiled into the kernels that this CPU supports.
void for_each_target(const std::function<void(const char*)>& f)
{
    for (int64_t t : hwy::SupportedAndGeneratedTargets()) {
        hwy::SetSupportedTargetsForTest(t);
        f(hwy::TargetName(t));
    }
    hwy::SetSupportedTargetsForTest(0);
}

// A smooth random texture (random grey levels blurred with sigma 1), wide enough for shifts.
cv::Mat texture(int w, int h, uint32_t seed)
{
    cv::Mat t(h, w, CV_32FC1);
    std::mt19937 rng(seed);
    std::uniform_real_distribution<float> u(0.0f, 255.0f);
    for (int y = 0; y < h; ++y) {
        for (int x = 0; x < w; ++x) {
            t.at<float>(y, x) = u(rng);
        }
    }
    cv::GaussianBlur(t, t, cv::Size(0, 0), 1.0);
    cv::normalize(t, t, 0, 255, cv::NORM_MINMAX);
    return t;
}

// Linear interpolation of row y of t at column x.
uint8_t sample(const cv::Mat& t, int y, double x)
{
    const int x0 = std::clamp(static_cast<int>(std::floor(x)), 0, t.cols - 2);
    const double a = std::clamp(x - x0, 0.0, 1.0);
    const float* r = t.ptr<float>(y);
    return cv::saturate_cast<uint8_t>((1 - a) * r[x0] + a * r[x0 + 1]);
}

constexpr int kMargin = 64; // texture columns left of x = 0

// A pair with constant disparity d: left(x) = T(x), right(x) = T(x + d), so right(x - d) = left(x).
void constant_pair(int w, int h, double d, cv::Mat* left, cv::Mat* right, uint32_t seed = 1)
{
    const cv::Mat t = texture(w + 2 * kMargin, h, seed);
    left->create(h, w, CV_8UC1);
    right->create(h, w, CV_8UC1);
    for (int y = 0; y < h; ++y) {
        for (int x = 0; x < w; ++x) {
            left->at<uint8_t>(y, x) = sample(t, y, x + kMargin);
            right->at<uint8_t>(y, x) = sample(t, y, x + kMargin + d);
        }
    }
}

StereoParams plain_params(StereoAggregation a, int nd)
{
    StereoParams p;
    p.num_disparities = nd;
    p.aggregation = a;
    p.subpixel = SubpixelMethod::None;
    p.uniqueness_percent = 0;
    p.lr_check = false;
    return p;
}

uint8_t sat(int v)
{
    return static_cast<uint8_t>(std::min(255, v));
}

// Scalar reference of the matcher's integer disparities (no sub-pixel or uniqueness check): census
// Hamming costs (255 where x - d leaves the image), aggregated by box sums (zero outside the image) or
// by 8-bit saturating SGM paths summed in the kernels' order; first minimum wins, -16 if all saturate or
// (p.lr_check) the right image's disparity from the same sums differs by more than p.lr_max_diff_px.
cv::Mat reference_disparity(const cv::Mat& left, const cv::Mat& right, const StereoParams& p)
{
    const int w = left.cols;
    const int h = left.rows;
    const int nd = p.num_disparities;
    const ImageView lv = view_of(left, 0);
    const ImageView rv = view_of(right, 0);
    std::vector<uint64_t> sl(static_cast<size_t>(w * h));
    std::vector<uint64_t> sr(static_cast<size_t>(w * h));
    for (int y = 0; y < h; ++y) {
        for (int x = 0; x < w; ++x) {
            sl[y * w + x] = census_signature(lv, p.census, x, y);
            sr[y * w + x] = census_signature(rv, p.census, x, y);
        }
    }
    auto idx = [&](int x, int y, int d) { return (static_cast<size_t>(y) * w + x) * nd + d; };
    std::vector<int> cost(static_cast<size_t>(w * h * nd));
    for (int y = 0; y < h; ++y) {
        for (int x = 0; x < w; ++x) {
            for (int d = 0; d < nd; ++d) {
                cost[idx(x, y, d)] = d <= x ? hamming_cost(sl[y * w + x], sr[y * w + x - d]) : 255;
            }
        }
    }
    std::vector<int> total(cost.size(), 0);
    if (p.aggregation == StereoAggregation::Box) {
        const int rx = p.box_width / 2;
        const int ry = p.box_height / 2;
        for (int y = 0; y < h; ++y) {
            for (int x = 0; x < w; ++x) {
                for (int d = 0; d < nd; ++d) {
                    int s = 0;
                    for (int yy = std::max(0, y - ry); yy <= std::min(h - 1, y + ry); ++yy) {
                        for (int xx = std::max(0, x - rx); xx <= std::min(w - 1, x + rx); ++xx) {
                            s += cost[idx(xx, yy, d)];
                        }
                    }
                    total[idx(x, y, d)] = s;
                }
            }
        }
    } else {
        auto path = [&](int dx, int dy) {
            std::vector<uint8_t> l(cost.size());
            std::vector<int> mins(static_cast<size_t>(w * h));
            for (int i = 0; i < h; ++i) {
                const int y = dy >= 0 ? i : h - 1 - i;
                for (int k = 0; k < w; ++k) {
                    const int x = dx >= 0 ? k : w - 1 - k;
                    const int px = x - dx;
                    const int py = y - dy;
                    const bool start = px < 0 || px >= w || py < 0 || py >= h;
                    int m = 255;
                    for (int d = 0; d < nd; ++d) {
                        int v = cost[idx(x, y, d)];
                        if (!start) {
                            const int pm = mins[py * w + px];
                            auto prev = [&](int dd) {
                                return dd < 0 || dd >= nd ? 255 : static_cast<int>(l[idx(px, py, dd)]);
                            };
                            const int t =
                                std::min({prev(d), static_cast<int>(sat(std::min(prev(d - 1), prev(d + 1)) + p.p1)),
                                    static_cast<int>(sat(pm + p.p2))});
                            v = sat(v + t - pm);
                        }
                        l[idx(x, y, d)] = static_cast<uint8_t>(v);
                        m = std::min(m, v);
                    }
                    mins[y * w + x] = m;
                }
            }
            return l;
        };
        const bool eight = p.aggregation == StereoAggregation::Sgm8;
        const auto lr = path(1, 0);
        const auto tb = path(0, 1);
        const auto rl = path(-1, 0);
        const auto bt = path(0, -1);
        std::vector<uint8_t> tl;
        std::vector<uint8_t> tr;
        std::vector<uint8_t> br;
        std::vector<uint8_t> bl;
        if (eight) {
            tl = path(1, 1);
            tr = path(-1, 1);
            br = path(-1, -1);
            bl = path(1, -1);
        }
        for (size_t i = 0; i < cost.size(); ++i) {
            int f = sat(lr[i] + tb[i]);
            int b = sat(rl[i] + bt[i]);
            if (eight) {
                f = sat(f + sat(tl[i] + tr[i]));
                b = sat(b + sat(br[i] + bl[i]));
            }
            total[i] = sat(b + f);
        }
    }
    const int kMax = p.aggregation == StereoAggregation::Box ? 65535 : 255;
    cv::Mat out(h, w, CV_16SC1);
    for (int y = 0; y < h; ++y) {
        // With the LR check: each right pixel's disparity, the least sum over the left pixels xr + d; among
        // equal sums the one the kernels visit first: they visit x in phases of stride slot + 1 (the slot
        // is the disparity count rounded up to 64), so in the order (x mod (slot + 1), x). -1 where every
        // sum is kMax.
        const int stride = (nd + 63) / 64 * 64 + 1;
        std::vector<int> right_disp(static_cast<size_t>(w), -1);
        for (int xr = 0; xr < w; ++xr) {
            int best_sum = kMax;
            int best_key = 0;
            for (int d = 0; d < nd && xr + d < w; ++d) {
                const int x = xr + d;
                const int key = (x % stride) * w + x;
                const int sum = total[idx(x, y, d)];
                if (sum < best_sum || (sum == best_sum && sum < kMax && key < best_key)) {
                    best_sum = sum;
                    best_key = key;
                    right_disp[static_cast<size_t>(xr)] = d;
                }
            }
        }
        for (int x = 0; x < w; ++x) {
            int best = 0;
            for (int d = 1; d < nd; ++d) {
                if (total[idx(x, y, d)] < total[idx(x, y, best)]) {
                    best = d;
                }
            }
            bool ok = total[idx(x, y, best)] < kMax;
            if (ok && p.lr_check) {
                const int rd = x - best >= 0 ? right_disp[static_cast<size_t>(x - best)] : -1;
                ok = rd >= 0 && std::abs(rd - best) <= p.lr_max_diff_px;
            }
            out.at<int16_t>(y, x) = static_cast<int16_t>(ok ? best * 16 : -16);
        }
    }
    return out;
}

// Share of pixels of `roi` that are valid with |disparity - expected| <= tol_px.
double share_correct(const StereoMatcher& m, cv::Rect roi, double expected, double tol_px)
{
    int good = 0;
    for (int y = roi.y; y < roi.y + roi.height; ++y) {
        for (int x = roi.x; x < roi.x + roi.width; ++x) {
            const double d = m.disparity_q4().at<int16_t>(y, x) / 16.0;
            good += m.validity().at<uint8_t>(y, x) != 0 && std::abs(d - expected) <= tol_px;
        }
    }
    return static_cast<double>(good) / roi.area();
}

} // namespace

TEST_CASE("census signatures of a known 3x3 image, borders replicated")
{
    const uint8_t px[9] = {1, 2, 3, 4, 5, 6, 7, 8, 9};
    ImageView v {px, 3, 3, 3, PixelFormat::Grey8, 0};
    CensusParams p;
    p.window_width = 3;
    p.window_height = 3;
    struct Case {
        int x;
        int y;
        uint64_t expected;
    };
    const Case cases[] = {
        {1, 1, 0x0F}, // 1 2 3 4 are darker than 5; 6 7 8 9 are not
        {0, 0, 0x00}, // nothing is darker than 1
        {2, 2, 0x2F}, // 5 6 6 8 . 8 . . : the replicated 9s are not darker
        {2, 0, 0x09}, // 2 3 3 / 2 . 3 / 5 6 6 with replication: the two 2s (bits 0 and 3)
    };
    for (const Case& c : cases) {
        CAPTURE(c.x);
        CAPTURE(c.y);
        CHECK(census_signature(v, p, c.x, c.y) == c.expected);
    }
}

TEST_CASE("Hamming costs count differing signature bits")
{
    struct Case {
        uint64_t a;
        uint64_t b;
        int cost;
    };
    const Case cases[] = {{0, 0, 0}, {0b1011, 0b0110, 3}, {~uint64_t {0}, 0, 64}, {uint64_t {1} << 63, 1, 2}};
    for (const Case& c : cases) {
        CHECK(hamming_cost(c.a, c.b) == c.cost);
        CHECK(hamming_cost(c.b, c.a) == c.cost);
    }
}

TEST_CASE("SIMD census planes equal the scalar census on every instruction set")
{
    const cv::Mat t = texture(77, 23, 7);
    cv::Mat img;
    t.convertTo(img, CV_8UC1);
    // Flat patches give equal neighbours (the strict comparison's edge case).
    img(cv::Rect(10, 5, 8, 6)).setTo(100);
    const ImageView v = view_of(img, 0);
    const int windows[][2] = {{3, 3}, {5, 5}, {7, 5}, {9, 7}, {1, 3}, {9, 1}};
    for_each_target([&](const char* target) {
        for (const auto& wnd : windows) {
            CAPTURE(target);
            CAPTURE(wnd[0]);
            CAPTURE(wnd[1]);
            CensusParams p;
            p.window_width = wnd[0];
            p.window_height = wnd[1];
            REQUIRE(p.valid(nullptr));
            const int rx = p.window_width / 2;
            const int ry = p.window_height / 2;
            cv::Mat padded;
            cv::copyMakeBorder(img, padded, ry, ry, rx, rx + 128, cv::BORDER_REPLICATE);
            const size_t stride = 128;
            const size_t plane_size = stride * img.rows;
            std::vector<uint8_t> planes(plane_size * p.planes() + 64);
            stereo_simd::census_planes(padded.data, padded.step, img.cols, img.rows, p.window_width, p.window_height,
                planes.data(), stride, plane_size);
            int mismatches = 0;
            for (int y = 0; y < img.rows; ++y) {
                for (int x = 0; x < img.cols; ++x) {
                    uint64_t s = 0;
                    for (int b = 0; b < p.planes(); ++b) {
                        s |= static_cast<uint64_t>(planes[b * plane_size + y * stride + x]) << (8 * b);
                    }
                    mismatches += s != census_signature(v, p, x, y);
                }
            }
            CHECK(mismatches == 0);
        }
    });
}

TEST_CASE("the SIMD matcher equals the scalar reference on every instruction set")
{
    cv::Mat left;
    cv::Mat right;
    constant_pair(70, 24, 6.0, &left, &right, 3);
    // Some noise so that costs differ between paths and saturation and ties occur.
    std::mt19937 rng(5);
    for (int i = 0; i < 300; ++i) {
        right.at<uint8_t>(static_cast<int>(rng() % 24), static_cast<int>(rng() % 70)) = static_cast<uint8_t>(rng());
    }
    struct Case {
        StereoAggregation a;
        int nd;
        int cw;
        int ch;
        bool lr = false;
    };
    // With the LR check (the right image's disparities from the same sums), at 8 and 16 bits (SGM and
    // box sums), one to nine vectors per pixel depending on the target; box windows of 3, 5 and 8 census
    // byte planes (5x5, 7x5, 9x7: the box pass has straight-line code for 3 and 8).
    const Case cases[] = {{StereoAggregation::Box, 16, 5, 5}, {StereoAggregation::Sgm4, 16, 5, 5},
        {StereoAggregation::Sgm4, 20, 9, 7}, {StereoAggregation::Sgm8, 16, 5, 5},
        {StereoAggregation::Sgm8, 70 - 1, 3, 3}, {StereoAggregation::Box, 40, 7, 5},
        {StereoAggregation::Box, 16, 5, 5, true}, {StereoAggregation::Box, 40, 7, 5, true},
        {StereoAggregation::Box, 69, 5, 5, true}, {StereoAggregation::Sgm4, 20, 9, 7, true},
        {StereoAggregation::Sgm4, 69, 5, 5, true}, {StereoAggregation::Sgm8, 48, 3, 3, true},
        {StereoAggregation::Box, 24, 9, 7}, {StereoAggregation::Box, 24, 9, 7, true}};
    for (const Case& c : cases) {
        StereoParams p = plain_params(c.a, c.nd);
        p.census.window_width = c.cw;
        p.census.window_height = c.ch;
        p.lr_check = c.lr;
        p.lr_max_diff_px = 0; // the strictest check: any difference in the right disparities shows
        CAPTURE(c.lr);
        const cv::Mat ref = reference_disparity(left, right, p);
        for_each_target([&](const char* target) {
            CAPTURE(target);
            CAPTURE(static_cast<int>(c.a));
            CAPTURE(c.nd);
            StereoMatcher m;
            std::string why;
            REQUIRE_MESSAGE(m.configure(p, left.cols, left.rows, &why), why);
            REQUIRE_MESSAGE(m.compute(view_of(left, 0), view_of(right, 0), &why), why);
            CHECK(cv::countNonZero(m.disparity_q4() != ref) == 0);
        });
    }
}

TEST_CASE("SGM finds integer disparities of a textured fronto-parallel plane exactly")
{
    const int disparities[] = {0, 1, 5, 17, 40};
    const StereoAggregation aggregations[] = {StereoAggregation::Box, StereoAggregation::Sgm4, StereoAggregation::Sgm8};
    for (int d : disparities) {
        cv::Mat left;
        cv::Mat right;
        constant_pair(160, 60, d, &left, &right);
        for (StereoAggregation a : aggregations) {
            CAPTURE(d);
            CAPTURE(static_cast<int>(a));
            StereoParams p;
            p.num_disparities = 48;
            p.aggregation = a;
            p.subpixel = SubpixelMethod::None;
            StereoMatcher m;
            std::string why;
            REQUIRE(m.configure(p, left.cols, left.rows, &why));
            REQUIRE(m.compute(view_of(left, 0), view_of(right, 0), &why));
            // Columns left of d (plus the window) have no match inside the right image.
            const cv::Rect interior(d + 8, 4, 160 - d - 16, 52);
            CHECK(share_correct(m, interior, d, 0.0) > 0.97);
        }
    }
}

TEST_CASE("sub-pixel refinement recovers fractional disparities")
{
    const double disparities[] = {5.25, 7.5, 10.75, 12.4};
    const SubpixelMethod methods[] = {SubpixelMethod::Parabola, SubpixelMethod::Equiangular};
    for (double d : disparities) {
        cv::Mat left;
        cv::Mat right;
        constant_pair(160, 48, d, &left, &right, 11);
        for (SubpixelMethod s : methods) {
            CAPTURE(d);
            CAPTURE(static_cast<int>(s));
            StereoParams p;
            p.num_disparities = 32;
            p.subpixel = s;
            StereoMatcher m;
            std::string why;
            REQUIRE(m.configure(p, left.cols, left.rows, &why));
            REQUIRE(m.compute(view_of(left, 0), view_of(right, 0), &why));
            std::vector<double> err;
            for (int y = 4; y < 44; ++y) {
                for (int x = 24; x < 150; ++x) {
                    if (m.validity().at<uint8_t>(y, x) != 0) {
                        err.push_back(std::abs(m.disparity_q4().at<int16_t>(y, x) / 16.0 - d));
                    }
                }
            }
            REQUIRE(err.size() > 4000);
            std::nth_element(err.begin(), err.begin() + static_cast<std::ptrdiff_t>(err.size() / 2), err.end());
            // Census costs are L1-like: the equiangular fit suits them; the parabola locks towards whole
            // pixels more but still beats rounding (0.25 to 0.5 px here).
            CHECK(err[err.size() / 2] < (s == SubpixelMethod::Equiangular ? 0.2 : 0.3));
        }
    }
    // Without refinement every output is a whole pixel.
    cv::Mat left;
    cv::Mat right;
    constant_pair(120, 40, 7.5, &left, &right);
    StereoParams p;
    p.num_disparities = 32;
    p.subpixel = SubpixelMethod::None;
    StereoMatcher m;
    REQUIRE(m.configure(p, 120, 40, nullptr));
    REQUIRE(m.compute(view_of(left, 0), view_of(right, 0), nullptr));
    cv::Mat frac = m.disparity_q4() & 15;
    CHECK(cv::countNonZero(frac) == 0);
}

TEST_CASE("the left-right check invalidates the background occluded by a foreground plane")
{
    // Background at disparity 4, a foreground square at 20: in the left image the background strip just
    // left of the square (16 px wide) is hidden from the right camera.
    const int w = 200;
    const int h = 80;
    const int db = 4;
    const int df = 20;
    const cv::Rect square(100, 20, 60, 40);
    const cv::Mat tb = texture(w + 2 * kMargin, h, 21);
    const cv::Mat tf = texture(w + 2 * kMargin, h, 22);
    cv::Mat left(h, w, CV_8UC1);
    cv::Mat right(h, w, CV_8UC1);
    for (int y = 0; y < h; ++y) {
        for (int x = 0; x < w; ++x) {
            const bool in_left = square.contains(cv::Point(x, y));
            const bool in_right = square.contains(cv::Point(x + df, y));
            left.at<uint8_t>(y, x) = in_left ? sample(tf, y, x + kMargin) : sample(tb, y, x + kMargin);
            right.at<uint8_t>(y, x) = in_right ? sample(tf, y, x + kMargin + df) : sample(tb, y, x + kMargin + db);
        }
    }
    const cv::Rect occluded(square.x - (df - db) + 2, square.y + 4, df - db - 4, square.height - 8);
    for (bool lr : {false, true}) {
        StereoParams p;
        p.num_disparities = 32;
        p.lr_check = lr;
        p.lr_max_diff_px = 1;
        StereoMatcher m;
        std::string why;
        REQUIRE(m.configure(p, w, h, &why));
        REQUIRE(m.compute(view_of(left, 0), view_of(right, 0), &why));
        const double invalid_share =
            1.0 - cv::countNonZero(m.validity()(occluded)) / static_cast<double>(occluded.area());
        CAPTURE(lr);
        if (lr) {
            CHECK(invalid_share > 0.8);
        } else {
            CHECK(invalid_share == 0.0);
        }
        CHECK(
            share_correct(m, cv::Rect(square.x + 4, square.y + 4, square.width - 8, square.height - 8), df, 0.5) > 0.9);
        CHECK(share_correct(m, cv::Rect(10, 2, 70, 16), db, 0.5) > 0.9);
    }
}

TEST_CASE("the row-dependent range follows the top plane's disparity and cuts the searched cells")
{
    RowDisparityRange r;
    r.enabled = true;
    r.camera_height_m = 0.5;
    r.max_height_m = 0.2;
    r.tilt_rad = 0.15;
    r.focal_px = 300;
    r.baseline_m = 0.1;
    r.margin_px = 2;
    r.min_row_disparities = 8;
    REQUIRE(r.valid(nullptr));
    std::vector<int> rows;
    r.fill(240, 64, &rows);
    REQUIRE(rows.size() == 240);
    for (size_t v = 1; v < rows.size(); ++v) {
        CHECK(rows[v] >= rows[v - 1]);
    }
    // Bottom row: 0.1 / 0.3 * (119.5 cos 0.15 + 300 sin 0.15) = 24.3 -> ceil + margin 2 + 1 (exclusive).
    const double bottom = 0.1 / 0.3 * ((239 - 119.5) * std::cos(0.15) + 300 * std::sin(0.15));
    CHECK(rows.back() == static_cast<int>(std::ceil(bottom)) + 3);
    CHECK(rows.front() == 8);
    RowDisparityRange off = r;
    off.enabled = false;
    off.fill(240, 64, &rows);
    CHECK(std::all_of(rows.begin(), rows.end(), [](int d) { return d == 64; }));

    // A plane at disparity 12: rows whose range ends at or below 12 cannot report it, the others do.
    cv::Mat left;
    cv::Mat right;
    constant_pair(160, 240, 12, &left, &right);
    StereoParams p;
    p.num_disparities = 64;
    p.row_range = r;
    StereoMatcher limited;
    StereoMatcher full;
    StereoParams pf = p;
    pf.row_range.enabled = false;
    REQUIRE(limited.configure(p, 160, 240, nullptr));
    REQUIRE(full.configure(pf, 160, 240, nullptr));
    REQUIRE(limited.compute(view_of(left, 0), view_of(right, 0), nullptr));
    REQUIRE(full.compute(view_of(left, 0), view_of(right, 0), nullptr));
    CHECK(limited.searched_cells() < full.searched_cells() * 0.6);
    int checked = 0;
    int good = 0;
    for (int y = 4; y < 236; ++y) {
        const int range = limited.row_disparities()[static_cast<size_t>(y)];
        for (int x = 30; x < 150; ++x) {
            const int d16 = limited.disparity_q4().at<int16_t>(y, x);
            CHECK(d16 < range * 16);
            if (range > 16 && y > 8 && y < 232) {
                ++checked;
                good += std::abs(d16 - 12 * 16) <= 4;
            }
        }
    }
    CHECK(checked > 1000);
    CHECK(good > 0.98 * checked);
}

TEST_CASE("the speckle filter invalidates small islands of disparity and keeps larger surfaces")
{
    // A textured plane at disparity 8 with two squares of another texture in front at disparity 24:
    // 9 x 9 pixels (an island the size of a mismatch) and 25 x 25.
    const int w = 200;
    const int h = 100;
    cv::Mat left;
    cv::Mat right;
    constant_pair(w, h, 8, &left, &right);
    const cv::Mat front = texture(w, h, 2);
    const cv::Rect small(60, 40, 9, 9);
    const cv::Rect large(130, 30, 25, 25);
    for (const cv::Rect& r : {small, large}) {
        for (int y = r.y; y < r.y + r.height; ++y) {
            for (int x = r.x; x < r.x + r.width; ++x) {
                left.at<uint8_t>(y, x) = cv::saturate_cast<uint8_t>(front.at<float>(y, x));
                right.at<uint8_t>(y, x - 24) = left.at<uint8_t>(y, x);
            }
        }
    }
    auto run = [&](int window, cv::Mat* disp, cv::Mat* valid) {
        StereoParams p;
        p.num_disparities = 48;
        p.speckle_window_px = window;
        StereoMatcher m;
        std::string why;
        REQUIRE_MESSAGE(m.configure(p, w, h, &why), why);
        REQUIRE_MESSAGE(m.compute(view_of(left, 0), view_of(right, 0), &why), why);
        m.disparity_q4().copyTo(*disp);
        m.validity().copyTo(*valid);
    };
    // Share of a square's inner pixels (a pixel in from its edge) found valid at disparity 24 +- 1.
    auto found = [](const cv::Mat& disp, const cv::Mat& valid, const cv::Rect& r) {
        const cv::Rect inner(r.x + 1, r.y + 1, r.width - 2, r.height - 2);
        int n = 0;
        for (int y = inner.y; y < inner.y + inner.height; ++y) {
            for (int x = inner.x; x < inner.x + inner.width; ++x) {
                const bool ok = valid.at<uint8_t>(y, x) != 0 && std::abs(disp.at<int16_t>(y, x) - 24 * 16) <= 16;
                n += ok ? 1 : 0;
            }
        }
        return static_cast<double>(n) / inner.area();
    };
    cv::Mat disp_off;
    cv::Mat valid_off;
    run(0, &disp_off, &valid_off);
    cv::Mat disp_on;
    cv::Mat valid_on;
    run(100, &disp_on, &valid_on);
    // Without the filter both squares are found; with it the small one is gone and the large one stays.
    CHECK(found(disp_off, valid_off, small) > 0.5);
    CHECK(found(disp_off, valid_off, large) > 0.9);
    CHECK(found(disp_on, valid_on, small) == 0.0);
    CHECK(found(disp_on, valid_on, large) > 0.9);
    // The filter only takes pixels away, and its invalid pixels are -16 in the disparity too.
    CHECK(cv::countNonZero(valid_on > valid_off) == 0);
    CHECK(cv::countNonZero((valid_on == 0) & (disp_on != -16)) == 0);
    // The plane around them keeps its disparity.
    const cv::Rect plane(100, 70, 60, 20);
    CHECK(cv::countNonZero(valid_on(plane)) > 0.95 * plane.area());
}

TEST_CASE("half resolution matches a 2x2-reduced pair and scales the disparities back up")
{
    cv::Mat left;
    cv::Mat right;
    constant_pair(240, 120, 16, &left, &right, 9);
    StereoParams p;
    p.num_disparities = 48;
    p.half_resolution = true;
    StereoMatcher m;
    std::string why;
    REQUIRE_MESSAGE(m.configure(p, 240, 120, &why), why);
    CHECK(m.row_disparities().size() == 60);
    CHECK(m.row_disparities()[0] == 24);
    REQUIRE(m.compute(view_of(left, 0), view_of(right, 0), &why));
    CHECK(m.disparity_q4().size() == cv::Size(240, 120));
    CHECK(share_correct(m, cv::Rect(40, 8, 190, 104), 16, 0.5) > 0.95);
}

TEST_CASE("bad parameters and inputs are refused with the reason")
{
    struct Case {
        std::function<void(StereoParams&)> change;
        const char* says;
    };
    const Case cases[] = {
        {[](StereoParams& p) { p.num_disparities = 1; }, "num_disparities"},
        {[](StereoParams& p) { p.num_disparities = 300; }, "num_disparities"},
        {[](StereoParams& p) { p.census.window_width = 4; }, "window_width"},
        {[](StereoParams& p) { p.census.window_height = 11; }, "window_height"},
        {[](StereoParams& p) { p.box_width = 17; }, "box_width"},
        {[](StereoParams& p) { p.p2 = 3; }, "p1 <= p2"},
        {[](StereoParams& p) { p.uniqueness_percent = 100; }, "uniqueness_percent"},
        {[](StereoParams& p) { p.lr_max_diff_px = -1; }, "lr_max_diff_px"},
        {[](StereoParams& p) { p.speckle_window_px = -1; }, "speckle_window_px"},
        {[](StereoParams& p) { p.speckle_range_px = 0.0; }, "speckle_range_px"},
        {[](StereoParams& p) {
             p.row_range.enabled = true;
             p.row_range.max_height_m = 0.6;
         },
            "max_height_m"},
        {[](StereoParams& p) {
             p.row_range.enabled = true;
             p.row_range.baseline_m = 0;
         },
            "baseline_m"},
    };
    for (const Case& c : cases) {
        StereoParams p;
        c.change(p);
        std::string why;
        StereoMatcher m;
        CHECK_FALSE(m.configure(p, 320, 240, &why));
        CHECK_MESSAGE(why.find(c.says) != std::string::npos, why);
    }
    StereoMatcher m;
    std::string why;
    StereoParams p;
    CHECK_FALSE(m.configure(p, 40, 30, &why)); // 64 disparities do not fit 40 columns
    REQUIRE(m.configure(p, 160, 120, &why));
    cv::Mat a(120, 160, CV_8UC1, cv::Scalar(0));
    cv::Mat small(100, 160, CV_8UC1, cv::Scalar(0));
    cv::Mat grey16(120, 160, CV_16UC1, cv::Scalar(0));
    CHECK_FALSE(m.compute(view_of(a, 0), view_of(small, 0), &why));
    CHECK(why.find("right image is not 160x120") != std::string::npos);
    CHECK_FALSE(m.compute(view_of(grey16, 0), view_of(a, 0), &why));
    CHECK(why.find("Grey8 or Bgr8") != std::string::npos);
}

TEST_CASE("compute() allocates nothing after configure()")
{
    cv::Mat left;
    cv::Mat right;
    constant_pair(200, 100, 9, &left, &right);
    cv::Mat left_bgr;
    cv::cvtColor(left, left_bgr, cv::COLOR_GRAY2BGR);
    const StereoAggregation aggregations[] = {StereoAggregation::Box, StereoAggregation::Sgm4, StereoAggregation::Sgm8};
    for (StereoAggregation a : aggregations) {
        for (bool half : {false, true}) {
            StereoParams p;
            p.num_disparities = 32;
            p.aggregation = a;
            p.half_resolution = half;
            p.uniqueness_percent = 5;
            p.speckle_window_px = half ? 0 : 50;
            StereoMatcher m;
            REQUIRE(m.configure(p, 200, 100, nullptr));
            const ImageView lv = view_of(left_bgr, 0);
            const ImageView rv = view_of(right, 0);
            test::reset_allocation_count();
            test::set_allocation_counting(true);
            const bool ok = m.compute(lv, rv, nullptr) && m.compute(lv, rv, nullptr);
            test::set_allocation_counting(false);
            CHECK(ok);
            CHECK(test::allocation_count() == 0);
        }
    }
    // The counter does see allocations.
    test::reset_allocation_count();
    test::set_allocation_counting(true);
    std::vector<int>* v = new std::vector<int>(100);
    test::set_allocation_counting(false);
    delete v;
    CHECK(test::allocation_count() >= 1);
}

TEST_CASE("the kernels report the instruction set they run with")
{
    const std::string target = StereoMatcher::simd_target();
    std::printf("stereo SIMD target: %s; tested:", target.c_str());
    for (int64_t t : hwy::SupportedAndGeneratedTargets()) {
        std::printf(" %s", hwy::TargetName(t));
    }
    std::printf("\n");
    CHECK_FALSE(target.empty());
#if defined(__aarch64__)
    CHECK(target == "NEON");
#endif
}
