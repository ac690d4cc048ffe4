// The five histogram thresholds of Lee and Jang's Table 5 on histograms whose answer is known by hand,
// and the adaptive threshold of Table 3 (interval, impulse rejection, t_nor = t1 / s).

#include "sar/adaptive_threshold.h"
#include "sar/threshold.h"

#include <doctest/doctest.h>

#include <string>
#include <vector>

using namespace ocellus::sar;

namespace {

std::vector<double> histogram(int bins, std::initializer_list<std::pair<int, double>> entries)
{
    std::vector<double> h(static_cast<std::size_t>(bins), 0.0);
    for (const auto& [bin, count] : entries) {
        h[static_cast<std::size_t>(bin)] = count;
    }
    return h;
}

int bin_of(const std::vector<double>& h, ThresholdMethod m, double fraction = 0.5)
{
    HistogramThresholdParams p;
    p.method = m;
    p.bins = static_cast<int>(h.size());
    p.percentile_fraction = fraction;
    std::vector<double> smoothed(h.size() + 2);
    return threshold_bin(h, p, smoothed);
}

} // namespace

TEST_CASE("each method on two spikes and on two spread clusters")
{
    // Spikes of equal weight at bins 2 and 12 of 16; clusters (5, 10, 5) at 1..3 and (2, 4, 2) at 11..13.
    const std::vector<double> spikes = histogram(16, {{2, 10}, {12, 10}});
    const std::vector<double> clusters = histogram(16, {{1, 5}, {2, 10}, {3, 5}, {11, 2}, {12, 4}, {13, 2}});
    struct Case {
        ThresholdMethod method;
        int spikes_bin; // by hand
        int clusters_lo; // the clusters' answer lies in [lo, hi]
        int clusters_hi;
    };
    const Case cases[] = {
        // Otsu: the between-class variance is the same for every split in the gap; the first wins.
        {ThresholdMethod::Otsu, 2, 3, 3},
        // Intermodes: already bimodal, midway between the peaks (2 + 12) / 2.
        {ThresholdMethod::Intermodes, 7, 7, 7},
        // IsoData: starts at the mean 7, the class means 2 and 12 give 7 again.
        {ThresholdMethod::IsoData, 7, 3, 10},
        // Moments: a two-spike histogram is its own binary image, p0 = 0.5, so the first spike's bin.
        {ThresholdMethod::Moments, 2, 3, 10},
        // Percentile 50 %: half the samples are in the first spike.
        {ThresholdMethod::Percentile, 2, 2, 2},
    };
    for (const Case& c : cases) {
        CAPTURE(std::string(to_string(c.method)));
        CHECK(bin_of(spikes, c.method) == c.spikes_bin);
        const int b = bin_of(clusters, c.method);
        CHECK(b >= c.clusters_lo);
        CHECK(b <= c.clusters_hi);
    }
}

TEST_CASE("Moments keeps the fraction of a 3:1 two-level image; Percentile follows its fraction")
{
    const std::vector<double> h = histogram(16, {{4, 30}, {9, 10}});
    CHECK(bin_of(h, ThresholdMethod::Moments) == 4);
    const std::vector<double> flat(10, 1.0);
    CHECK(bin_of(flat, ThresholdMethod::Percentile, 0.5) == 4);
    CHECK(bin_of(flat, ThresholdMethod::Percentile, 0.9) == 8);
    CHECK(bin_of(flat, ThresholdMethod::Percentile, 0.05) == 0);
}

TEST_CASE("no threshold: unimodal for Intermodes, empty and one-valued inputs for all")
{
    const std::vector<double> one_peak = histogram(16, {{5, 1}, {6, 4}, {7, 9}, {8, 4}, {9, 1}});
    CHECK(bin_of(one_peak, ThresholdMethod::Intermodes) == -1);
    const std::vector<double> empty(16, 0.0);
    for (ThresholdMethod m : {ThresholdMethod::Otsu, ThresholdMethod::IsoData, ThresholdMethod::Moments,
             ThresholdMethod::Percentile, ThresholdMethod::Intermodes}) {
        CAPTURE(std::string(to_string(m)));
        CHECK(bin_of(empty, m) == -1);
        HistogramThresholdParams p;
        p.method = m;
        HistogramScratch scratch;
        scratch.reserve(p.bins);
        CHECK(histogram_threshold({}, p, scratch) < 0);
        const std::vector<double> same(5, 3.0);
        CHECK(histogram_threshold(same, p, scratch) < 0);
    }
}

TEST_CASE("histogram_threshold returns the upper edge of the low class's last bin")
{
    HistogramThresholdParams p;
    p.bins = 10;
    HistogramScratch scratch;
    scratch.reserve(p.bins);
    const std::vector<double> values = {1, 1, 1, 1, 10, 10}; // bin width 1: bins 1 and 9
    CHECK(histogram_threshold(values, p, scratch) == doctest::Approx(2.0));
}

TEST_CASE("method names parse and parameters are checked")
{
    ThresholdMethod m = ThresholdMethod::Otsu;
    CHECK(parse_threshold_method("isodata", &m));
    CHECK(m == ThresholdMethod::IsoData);
    CHECK_FALSE(parse_threshold_method("triangle", &m));
    std::string why;
    HistogramThresholdParams p;
    p.bins = 2;
    CHECK_FALSE(p.valid(&why));
    CHECK(why.find("bins") != std::string::npos);
    AdaptiveThresholdParams a;
    a.impulse_factor = 0.5;
    CHECK_FALSE(a.valid(&why));
    CHECK(why.find("impulse") != std::string::npos);
}

TEST_CASE("adaptive threshold: t0 = s / 100, impulse errors out, t_nor = t1 / s after n frames")
{
    AdaptiveThresholdParams p;
    p.interval_frames = 10;
    p.min_threshold_px = 0.1;
    p.max_features = 32;
    AdaptiveThreshold t;
    std::string why;
    REQUIRE(t.configure(p, &why));
    const double s = 400.0;
    CHECK(t.threshold_px(s) == doctest::Approx(4.0));
    for (int frame = 0; frame < 10; ++frame) {
        for (int j = 0; j < 16; ++j) {
            t.add(j, 0.5); // stable features
        }
        for (int j = 16; j < 20; ++j) {
            t.add(j, 5.0); // features under an occluder
        }
        t.add(20, 100.0); // an impulse error: above 2 x the mean of means (128 / 21)
        const bool updated = t.end_frame(s);
        CHECK(updated == (frame == 9));
    }
    // Otsu on {0.5 x 16, 5 x 4} in 64 bins of 5 / 64: the split is after 0.5's bin 6, t1 = 7 x 5 / 64.
    const double t1 = 7.0 * 5.0 / 64.0;
    CHECK(t.last_t1_px() == doctest::Approx(t1));
    CHECK(t.t_nor() == doctest::Approx(t1 / s));
    CHECK(t.threshold_px(2 * s) == doctest::Approx(2 * t1)); // follows the object's scale
    CHECK(t.updates() == 1);
    // Without the impulse rejection the 100 px feature would dominate the histogram (all 20 others in
    // the first bins) and Otsu would split between them and it.
    t.reset();
    CHECK(t.threshold_px(s) == doctest::Approx(4.0));
}

TEST_CASE("adaptive threshold keeps the old value when too few features, and clamps t1")
{
    AdaptiveThresholdParams p;
    p.interval_frames = 2;
    p.max_features = 64;
    p.min_features = 8;
    p.min_threshold_px = 1.0;
    AdaptiveThreshold t;
    std::string why;
    REQUIRE(t.configure(p, &why));
    for (int frame = 0; frame < 2; ++frame) {
        for (int j = 0; j < 4; ++j) {
            t.add(j, 0.2);
        }
        CHECK_FALSE(t.end_frame(100.0));
    }
    CHECK(t.threshold_px(100.0) == doctest::Approx(1.0));
    // Very clean features: t1 below the noise floor is raised to min_threshold_px (1 px).
    for (int frame = 0; frame < 2; ++frame) {
        for (int j = 0; j < 30; ++j) {
            t.add(j, j < 20 ? 0.05 : 0.12);
        }
        t.end_frame(200.0);
    }
    CHECK(t.updates() == 1);
    CHECK(t.threshold_px(200.0) == doctest::Approx(1.0));
}
