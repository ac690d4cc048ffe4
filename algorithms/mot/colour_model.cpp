// Two-part HSV histograms, Bhattacharyya coefficients and mean-shift steps; see colour_model.h.

#include "mot/colour_model.h"

#include "mot/colour_simd.h"

#include <algorithm>
#include <cmath>
#include <cstddef>

namespace ocellus::mot {

namespace {

constexpr int kHueRange = 180; // OpenCV's 8-bit hue
constexpr int kLevels = 256; // of an 8-bit channel
constexpr int kChunk = 256; // pixels per SIMD call (stack buffers, no allocation)
constexpr int kMaxSplitBins = 1024; // the second histogram, and the mean-shift weight table, on the stack

bool fail(std::string* why, const char* msg)
{
    if (why) {
        *why = msg;
    }
    return false;
}

// ceil and floor to int without a libm call (the baseline x86-64 target has no rounding instruction);
// the clamp keeps the conversion defined for a box far outside the image.
constexpr double kIntLimit = 1e9;

int ceil_int(double x)
{
    x = std::clamp(x, -kIntLimit, kIntLimit);
    const int i = static_cast<int>(x);
    return i < x ? i + 1 : i;
}

int floor_int(double x)
{
    x = std::clamp(x, -kIntLimit, kIntLimit);
    const int i = static_cast<int>(x);
    return i > x ? i - 1 : i;
}

// Pixel range of a box clipped to the image.
struct Span {
    int x0 = 0, x1 = -1, y0 = 0, y1 = -1;
};

Span clip(const Box2& b, int w, int h)
{
    Span s;
    s.x0 = std::max(0, ceil_int(b.cx_px - b.half_w_px));
    s.x1 = std::min(w - 1, floor_int(b.cx_px + b.half_w_px));
    s.y0 = std::max(0, ceil_int(b.cy_px - b.half_h_px));
    s.y1 = std::min(h - 1, floor_int(b.cy_px + b.half_h_px));
    return s;
}

// The sampled pixels of row offset ry (normalised squared vertical distance, < 1) where the kernel is
// positive: x = first, first + step, ..., count of them. The grid is the one the scalar loop walks
// (s.x0 + k step).
void kernel_span(const Box2& b, const Span& s, int step, double ry, int* first, int* count)
{
    const double ext = b.half_w_px * std::sqrt(1.0 - ry);
    int lo = std::max(s.x0, ceil_int(b.cx_px - ext));
    const int hi = std::min(s.x1, floor_int(b.cx_px + ext));
    // Non-negative quotients; every second pixel (the usual step) is a shift, not a division.
    const auto div = [step](int a) { return step == 2 ? a >> 1 : a / step; };
    lo = s.x0 + div(lo - s.x0 + step - 1) * step;
    *first = lo;
    *count = hi >= lo ? div(hi - lo) + 1 : 0;
}

// The kernel spans of up to kRowBatch sampled rows from y: computed together, before any row is
// scanned, so that their square roots overlap instead of each waiting behind the previous row's
// mispredicted loop exit. Rows where the kernel is zero are left out.
constexpr int kRowBatch = 64;

struct RowSpan {
    int y = 0;
    int first = 0;
    int count = 0;
    double ry = 0; // normalised squared vertical distance
};

int row_spans(const Box2& b, const Span& s, int step, int y, RowSpan* out)
{
    const double inv_h2 = 1.0 / (b.half_h_px * b.half_h_px);
    int n = 0;
    for (int r = 0; r < kRowBatch && y <= s.y1; ++r, y += step) {
        const double dy = y - b.cy_px;
        const double ry = dy * dy * inv_h2;
        if (ry >= 1.0) {
            continue;
        }
        RowSpan& o = out[n];
        o.y = y;
        o.ry = ry;
        kernel_span(b, s, step, ry, &o.first, &o.count);
        n += o.count > 0 ? 1 : 0;
    }
    return n;
}

// Scatter-adds the kernel weights of one row into two histograms, even pixels into a and odd ones into b:
// consecutive pixels of a uniform region fall into one bin, and a single histogram would chain each
// add on the store of the one before.
void scatter_row(const uint16_t* px, std::ptrdiff_t step, const float* k, int n, float* a, float* b)
{
    int i = 0;
    for (; i + 1 < n; i += 2) {
        a[px[i * step]] += k[i];
        b[px[(i + 1) * step]] += k[i + 1];
    }
    if (i < n) {
        a[px[i * step]] += k[i];
    }
}

bool histogram_simd(const cv::Mat& bins, const ColourModelParams& p, const Box2& box, const Span& s, float* hist,
    double* sum_top, double* sum_bottom)
{
    const int half = p.bins_per_half();
    // The odd pixels' histogram: on the stack up to kMaxSplitBins bins, else the even one takes all.
    alignas(64) float odd_store[kMaxSplitBins];
    const bool split = 2 * half <= kMaxSplitBins;
    float* odd = split ? odd_store : hist;
    if (split) {
        std::fill(odd, odd + static_cast<std::ptrdiff_t>(2) * half, 0.0f);
    }
    const int step = p.pixel_step;
    const auto inv_w2 = static_cast<float>(1.0 / (box.half_w_px * box.half_w_px));
    alignas(64) float k[kChunk];
    RowSpan rows[kRowBatch];
    for (int y0 = s.y0; y0 <= s.y1; y0 += kRowBatch * step) {
        const int nrows = row_spans(box, s, step, y0, rows);
        for (int r = 0; r < nrows; ++r) {
            const RowSpan& row = rows[r];
            const uint16_t* px = bins.ptr<uint16_t>(row.y);
            const int offset = row.y < box.cy_px ? 0 : half;
            double& sum = row.y < box.cy_px ? *sum_top : *sum_bottom;
            for (int c0 = 0; c0 < row.count; c0 += kChunk) {
                const int n = std::min(kChunk, row.count - c0);
                const int x0 = row.first + c0 * step;
                sum += colour_simd::epanechnikov_row(static_cast<float>(x0 - box.cx_px), static_cast<float>(step),
                    inv_w2, static_cast<float>(row.ry), n, k);
                scatter_row(px + x0, step, k, n, hist + offset, odd + offset);
            }
        }
    }
    if (split) {
        for (int i = 0; i < 2 * half; ++i) {
            hist[i] += odd[i];
        }
    }
    return true;
}

} // namespace

const char* colour_simd_target()
{
    return colour_simd::target_name();
}

bool ColourModelParams::valid(std::string* why) const
{
    if (hue_bins < 1 || sat_bins < 1 || value_bins < 1 || bins() > 65535) {
        return fail(why, "colour bins must be >= 1 (and at most 65535 in all)");
    }
    if (min_saturation < 0 || min_saturation > 255 || min_value < 0 || min_value > 255) {
        return fail(why, "min_saturation and min_value must be in 0..255");
    }
    if (pixel_step < 1) {
        return fail(why, "pixel_step must be >= 1");
    }
    return true;
}

void compute_bin_image(const cv::Mat& hsv, const ColourModelParams& p, cv::Mat& bins)
{
    // Per-channel tables: the hue-saturation bin is hue_part[h] + sat_part[s] when s and v are high
    // enough, else the value bin value_part[v].
    const int hs = p.hue_bins * p.sat_bins;
    uint16_t hue_part[kLevels];
    uint16_t sat_part[kLevels];
    uint16_t value_part[kLevels];
    bool chromatic_sat[kLevels];
    bool chromatic_val[kLevels];
    for (int i = 0; i < kLevels; ++i) {
        hue_part[i] = static_cast<uint16_t>(std::min(p.hue_bins - 1, i * p.hue_bins / kHueRange) * p.sat_bins);
        sat_part[i] = static_cast<uint16_t>(i >= p.min_saturation
                ? std::min(p.sat_bins - 1, (i - p.min_saturation) * p.sat_bins / (256 - p.min_saturation))
                : 0);
        value_part[i] = static_cast<uint16_t>(hs + std::min(p.value_bins - 1, i * p.value_bins / 256));
        chromatic_sat[i] = i >= p.min_saturation;
        chromatic_val[i] = i >= p.min_value;
    }
    for (int y = 0; y < hsv.rows; ++y) {
        const uint8_t* src = hsv.ptr<uint8_t>(y);
        uint16_t* dst = bins.ptr<uint16_t>(y);
        for (int x = 0; x < hsv.cols; ++x) {
            const uint8_t* px = src + static_cast<std::ptrdiff_t>(3) * x;
            dst[x] = chromatic_sat[px[1]] && chromatic_val[px[2]]
                ? static_cast<uint16_t>(hue_part[px[0]] + sat_part[px[1]])
                : value_part[px[2]];
        }
    }
}

bool region_histogram(const cv::Mat& bins, const ColourModelParams& p, const Box2& box, float* hist)
{
    const int half = p.bins_per_half();
    std::fill(hist, hist + static_cast<std::ptrdiff_t>(2) * half, 0.0f);
    if (!(box.half_w_px > 0.5 && box.half_h_px > 0.5)) {
        return false;
    }
    const Span s = clip(box, bins.cols, bins.rows);
    const double inv_w2 = 1.0 / (box.half_w_px * box.half_w_px);
    const double inv_h2 = 1.0 / (box.half_h_px * box.half_h_px);
    double sum_top = 0;
    double sum_bottom = 0;
    for (int y = s.y0; y <= s.y1 && !p.simd; y += p.pixel_step) {
        const uint16_t* row = bins.ptr<uint16_t>(y);
        const double dy = y - box.cy_px;
        const double ry = dy * dy * inv_h2;
        const int offset = dy < 0 ? 0 : half;
        float* h = hist + offset;
        double& sum = dy < 0 ? sum_top : sum_bottom;
        for (int x = s.x0; x <= s.x1; x += p.pixel_step) {
            const double dx = x - box.cx_px;
            const double r = dx * dx * inv_w2 + ry;
            if (r < 1.0) {
                const float k = static_cast<float>(1.0 - r);
                h[row[x]] += k;
                sum += k;
            }
        }
    }
    if (p.simd) {
        histogram_simd(bins, p, box, s, hist, &sum_top, &sum_bottom);
    }
    if (sum_top <= 0 || sum_bottom <= 0) {
        return false;
    }
    const float st = static_cast<float>(0.5 / sum_top);
    const float sb = static_cast<float>(0.5 / sum_bottom);
    for (int i = 0; i < half; ++i) {
        hist[i] *= st;
        hist[half + i] *= sb;
    }
    return true;
}

double bhattacharyya_coefficient(const float* a, const float* b, int n)
{
    double s = 0;
    for (int i = 0; i < n; ++i) {
        s += std::sqrt(static_cast<double>(a[i]) * b[i]);
    }
    return s;
}

double bhattacharyya_coefficient(const float* a, const float* b, int n, bool simd)
{
    return simd ? colour_simd::bhattacharyya(a, b, n) : bhattacharyya_coefficient(a, b, n);
}

bool mean_shift_step(const cv::Mat& bins, const ColourModelParams& p, const float* ref, const float* cur, Box2* box)
{
    const int half = p.bins_per_half();
    const Span s = clip(*box, bins.cols, bins.rows);
    const double inv_h2 = 1.0 / (box->half_h_px * box->half_h_px);
    double sw = 0;
    double sx = 0;
    double sy = 0;
    if (p.simd) {
        // Eq. 13's weight sqrt(ref / cur) is one per bin: a table of them (Highway), then a lookup per pixel.
        const int step = p.pixel_step;
        const int nb = 2 * half;
        alignas(64) float table_store[kMaxSplitBins];
        const bool table = nb <= kMaxSplitBins;
        if (table) {
            colour_simd::meanshift_weights(ref, cur, nb, table_store);
        }
        const auto weight_of = [&](int b) {
            if (table) {
                return static_cast<double>(table_store[b]);
            }
            const float c = cur[b];
            return c > 0 ? std::sqrt(static_cast<double>(ref[b]) / c) : 0.0;
        };
        RowSpan rows[kRowBatch];
        for (int y0 = s.y0; y0 <= s.y1; y0 += kRowBatch * step) {
            const int nrows = row_spans(*box, s, step, y0, rows);
            for (int r = 0; r < nrows; ++r) {
                const RowSpan& row = rows[r];
                const uint16_t* px = bins.ptr<uint16_t>(row.y) + row.first;
                const int offset = row.y < box->cy_px ? 0 : half;
                // Two sums each (even and odd pixels), so that the adds do not chain on one register.
                double w0 = 0;
                double w1 = 0;
                double i0 = 0;
                double i1 = 0;
                int i = 0;
                for (; i + 1 < row.count; i += 2) {
                    const double a = weight_of(offset + px[static_cast<std::ptrdiff_t>(i) * step]);
                    const double b = weight_of(offset + px[static_cast<std::ptrdiff_t>(i + 1) * step]);
                    w0 += a;
                    w1 += b;
                    i0 += a * i;
                    i1 += b * (i + 1);
                }
                if (i < row.count) {
                    const double a = weight_of(offset + px[static_cast<std::ptrdiff_t>(i) * step]);
                    w0 += a;
                    i0 += a * i;
                }
                const double row_w = w0 + w1;
                // sum w (x - cx) = sum w (first - cx) + step sum w i
                const double row_wdx = row_w * (row.first - box->cx_px) + step * (i0 + i1);
                sw += row_w;
                sx += row_w * box->cx_px + row_wdx;
                sy += row_w * row.y;
            }
        }
    }
    // The pixels inside the kernel are those of kernel_span() on both paths: at the rim the kernel's
    // derivative profile (Epanechnikov: uniform) weighs a pixel fully, so one pixel in or out by a
    // rounding (a fused multiply-add on arm) moved the mean by a tenth of a pixel on a wide box.
    for (int y = s.y0; y <= s.y1 && !p.simd; y += p.pixel_step) {
        const uint16_t* row = bins.ptr<uint16_t>(y);
        const double dy = y - box->cy_px;
        const double ry = dy * dy * inv_h2;
        if (ry >= 1.0) {
            continue;
        }
        const int offset = dy < 0 ? 0 : half;
        int first = 0;
        int count = 0;
        kernel_span(*box, s, p.pixel_step, ry, &first, &count);
        for (int j = 0; j < count; ++j) {
            const int x = first + j * p.pixel_step;
            const int b = offset + row[x];
            const float c = cur[b];
            if (c <= 0) {
                continue;
            }
            const double w = std::sqrt(static_cast<double>(ref[b]) / c); // eq. 13
            sw += w;
            sx += w * x;
            sy += w * y;
        }
    }
    if (!(sw > 0)) {
        return false;
    }
    box->cx_px = sx / sw;
    box->cy_px = sy / sw;
    return true;
}

} // namespace ocellus::mot
