// Histogram thresholds (Otsu, Intermodes, IsoData, Moments, Percentile) for the adaptive RANSAC
// distance threshold of Lee and Jang 2018, Table 3 step 5; see threshold.h.

#include "sar/threshold.h"

#include <algorithm>
#include <cmath>

namespace ocellus::sar {

namespace {

constexpr int kMinBins = 4;
constexpr int kMaxBins = 4096;
constexpr int kMaxIsoDataIterations = 256;
constexpr double kFractionEps = 1e-9; // cumulative fractions compare with this slack

double total(std::span<const double> h, int from, int to_inclusive)
{
    double s = 0;
    for (int i = from; i <= to_inclusive; ++i) {
        s += h[static_cast<std::size_t>(i)];
    }
    return s;
}

int otsu(std::span<const double> h)
{
    const int n = static_cast<int>(h.size());
    double sum_all = 0;
    double count_all = 0;
    for (int i = 0; i < n; ++i) {
        sum_all += i * h[static_cast<std::size_t>(i)];
        count_all += h[static_cast<std::size_t>(i)];
    }
    double w0 = 0;
    double sum0 = 0;
    double best = -1;
    int best_bin = -1;
    for (int t = 0; t < n - 1; ++t) {
        w0 += h[static_cast<std::size_t>(t)];
        sum0 += t * h[static_cast<std::size_t>(t)];
        const double w1 = count_all - w0;
        if (w0 <= 0 || w1 <= 0) {
            continue;
        }
        const double m0 = sum0 / w0;
        const double m1 = (sum_all - sum0) / w1;
        const double between = w0 * w1 * (m0 - m1) * (m0 - m1);
        if (between > best) {
            best = between;
            best_bin = t;
        }
    }
    return best_bin;
}

int count_maxima(std::span<const double> h, int* first, int* second)
{
    const int n = static_cast<int>(h.size());
    int found = 0;
    for (int i = 1; i < n - 1; ++i) {
        const double v = h[static_cast<std::size_t>(i)];
        if (v > h[static_cast<std::size_t>(i) - 1] && v >= h[static_cast<std::size_t>(i) + 1]) {
            if (found == 0) {
                *first = i;
            } else if (found == 1) {
                *second = i;
            }
            ++found;
        }
    }
    return found;
}

int intermodes(std::span<const double> h, std::span<double> s, int max_passes)
{
    // Pad with a zero bin at each end so that a peak in the first or last bin counts as a maximum.
    const int n = static_cast<int>(h.size());
    std::fill(s.begin(), s.end(), 0.0);
    std::copy(h.begin(), h.end(), s.begin() + 1);
    const std::span<double> padded = s.subspan(0, static_cast<std::size_t>(n) + 2);
    for (int pass = 0; pass <= max_passes; ++pass) {
        int a = -1;
        int b = -1;
        const int maxima = count_maxima(padded, &a, &b);
        if (maxima == 2) {
            return (a - 1 + b - 1) / 2; // back to unpadded bins
        }
        if (maxima < 2) {
            return -1; // smoothing merged the modes (or there were never two)
        }
        double prev = padded[0];
        for (int i = 1; i <= n; ++i) {
            const double cur = padded[static_cast<std::size_t>(i)];
            padded[static_cast<std::size_t>(i)] = (prev + cur + padded[static_cast<std::size_t>(i) + 1]) / 3.0;
            prev = cur;
        }
    }
    return -1;
}

int isodata(std::span<const double> h)
{
    const int n = static_cast<int>(h.size());
    double sum = 0;
    double count = 0;
    for (int i = 0; i < n; ++i) {
        sum += i * h[static_cast<std::size_t>(i)];
        count += h[static_cast<std::size_t>(i)];
    }
    if (count <= 0) {
        return -1;
    }
    int t = static_cast<int>(sum / count);
    for (int it = 0; it < kMaxIsoDataIterations; ++it) {
        double s0 = 0;
        double c0 = 0;
        for (int i = 0; i <= t; ++i) {
            s0 += i * h[static_cast<std::size_t>(i)];
            c0 += h[static_cast<std::size_t>(i)];
        }
        const double c1 = count - c0;
        if (c0 <= 0 || c1 <= 0) {
            return c0 <= 0 ? -1 : t;
        }
        const double m0 = s0 / c0;
        const double m1 = (sum - s0) / c1;
        const int next = static_cast<int>(std::floor(0.5 * (m0 + m1)));
        if (next == t) {
            return t;
        }
        t = next;
    }
    return t;
}

int moments(std::span<const double> h)
{
    const int n = static_cast<int>(h.size());
    const double count = total(h, 0, n - 1);
    if (count <= 0) {
        return -1;
    }
    double m1 = 0;
    double m2 = 0;
    double m3 = 0;
    for (int i = 0; i < n; ++i) {
        const double p = h[static_cast<std::size_t>(i)] / count;
        m1 += i * p;
        m2 += static_cast<double>(i) * i * p;
        m3 += static_cast<double>(i) * i * i * p;
    }
    // Tsai: the two grey levels z0 < z1 and fraction p0 of a binary image with moments 1, m1, m2, m3.
    const double cd = m2 - m1 * m1;
    if (cd <= 0) {
        return -1;
    }
    const double c0 = (-m2 * m2 + m1 * m3) / cd;
    const double c1 = (m1 * m2 - m3) / cd;
    const double disc = c1 * c1 - 4.0 * c0;
    if (disc < 0) {
        return -1;
    }
    const double z0 = 0.5 * (-c1 - std::sqrt(disc));
    const double z1 = 0.5 * (-c1 + std::sqrt(disc));
    if (z1 - z0 <= 0) {
        return -1;
    }
    const double p0 = (z1 - m1) / (z1 - z0);
    double cum = 0;
    for (int i = 0; i < n; ++i) {
        cum += h[static_cast<std::size_t>(i)] / count;
        if (cum >= p0 - kFractionEps) {
            return i;
        }
    }
    return n - 1;
}

int percentile(std::span<const double> h, double fraction)
{
    const int n = static_cast<int>(h.size());
    const double count = total(h, 0, n - 1);
    if (count <= 0) {
        return -1;
    }
    double cum = 0;
    for (int i = 0; i < n; ++i) {
        cum += h[static_cast<std::size_t>(i)];
        if (cum >= (fraction - kFractionEps) * count) {
            return i;
        }
    }
    return n - 1;
}

} // namespace

std::string_view to_string(ThresholdMethod method)
{
    switch (method) {
    case ThresholdMethod::Otsu:
        return "otsu";
    case ThresholdMethod::Intermodes:
        return "intermodes";
    case ThresholdMethod::IsoData:
        return "isodata";
    case ThresholdMethod::Moments:
        return "moments";
    case ThresholdMethod::Percentile:
        return "percentile";
    }
    return "unknown";
}

bool parse_threshold_method(std::string_view name, ThresholdMethod* out)
{
    constexpr ThresholdMethod all[] = {ThresholdMethod::Otsu, ThresholdMethod::Intermodes,
        ThresholdMethod::IsoData, ThresholdMethod::Moments, ThresholdMethod::Percentile};
    for (ThresholdMethod m : all) {
        if (to_string(m) == name) {
            *out = m;
            return true;
        }
    }
    return false;
}

bool HistogramThresholdParams::valid(std::string* why) const
{
    if (bins < kMinBins || bins > kMaxBins) {
        *why = "threshold bins must be in 4..4096, not " + std::to_string(bins);
        return false;
    }
    if (!(percentile_fraction > 0.0 && percentile_fraction < 1.0)) {
        *why = "percentile fraction must be in (0, 1), not " + std::to_string(percentile_fraction);
        return false;
    }
    if (max_smoothing_passes < 0) {
        *why = "intermodes smoothing passes must not be negative";
        return false;
    }
    return true;
}

void HistogramScratch::reserve(int bins)
{
    counts.assign(static_cast<std::size_t>(bins), 0.0);
    smoothed.assign(static_cast<std::size_t>(bins) + 2, 0.0);
}

int threshold_bin(std::span<const double> counts, const HistogramThresholdParams& params, std::span<double> smoothed)
{
    switch (params.method) {
    case ThresholdMethod::Otsu:
        return otsu(counts);
    case ThresholdMethod::Intermodes:
        return smoothed.size() >= counts.size() + 2 ? intermodes(counts, smoothed, params.max_smoothing_passes) : -1;
    case ThresholdMethod::IsoData:
        return isodata(counts);
    case ThresholdMethod::Moments:
        return moments(counts);
    case ThresholdMethod::Percentile:
        return percentile(counts, params.percentile_fraction);
    }
    return -1;
}

double histogram_threshold(std::span<const double> values, const HistogramThresholdParams& params,
    HistogramScratch& scratch)
{
    if (values.empty() || static_cast<int>(scratch.counts.size()) != params.bins ||
        scratch.smoothed.size() != scratch.counts.size() + 2) {
        return -1.0;
    }
    const auto [lo, hi] = std::minmax_element(values.begin(), values.end());
    const double top = *hi;
    if (!(top > 0.0) || !std::isfinite(top) || *lo == top) { // one value: nothing to split
        return -1.0;
    }
    const double width = top / params.bins;
    std::fill(scratch.counts.begin(), scratch.counts.end(), 0.0);
    for (double v : values) {
        const int b = std::clamp(static_cast<int>(v / width), 0, params.bins - 1);
        scratch.counts[static_cast<std::size_t>(b)] += 1.0;
    }
    const int bin = threshold_bin(scratch.counts, params, scratch.smoothed);
    return bin < 0 ? -1.0 : (bin + 1) * width;
}

} // namespace ocellus::sar
