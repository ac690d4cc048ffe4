#pragma once
// Histogram thresholds for the adaptive RANSAC distance threshold of Lee and Jang, "Robust
// Multithreaded Object Tracker through Occlusions for Spatial Augmented Reality" (ETRI Journal 40(2),
// 2018), Table 3 step 5 and Table 5: the per-feature mean distances d_j,mean are split in two classes
// (stable features, features hit by occlusions) and the split point is the filter threshold. The five
// methods of Table 5, as the image-thresholding literature defines them on a grey-level histogram:
//   Otsu (1979): the bin that maximises the between-class variance.
//   Intermodes (Prewitt and Mendelsohn 1966): smooth the histogram with a 3-bin running mean until it
//     has exactly two local maxima; the threshold is midway between them.
//   IsoData (Ridler and Calvard's iterative selection): start at the mean, move to the midpoint of the
//     two class means until it stops moving.
//   Moments (Tsai 1985): the threshold whose binary image keeps the first three moments.
//   Percentile (Doyle 1962): the value below which a fixed fraction of the samples lie.
// The histogram has `bins` equal bins from 0 to the largest value; the returned threshold is the upper
// edge of the last bin of the low class, in the units of the values. Intermodes can fail (a histogram
// that never becomes bimodal); then, and for an empty or constant input, the result is negative and the
// caller keeps its previous threshold. No allocation: the histogram lives in caller-owned scratch.

#include <cstdint>
#include <span>
#include <string>
#include <string_view>
#include <vector>

namespace ocellus::sar {

enum class ThresholdMethod : uint8_t { Otsu, Intermodes, IsoData, Moments, Percentile };

std::string_view to_string(ThresholdMethod method);
// Parses "otsu", "intermodes", "isodata", "moments", "percentile"; false for anything else.
bool parse_threshold_method(std::string_view name, ThresholdMethod* out);

struct HistogramThresholdParams {
    ThresholdMethod method = ThresholdMethod::Otsu;
    int bins = 64;
    double percentile_fraction = 0.5; // Percentile: fraction of samples in the low class (Doyle's 50 %)
    int max_smoothing_passes = 1000; // Intermodes gives up after this many 3-bin smoothings
    bool valid(std::string* why) const;
};

// Scratch for the histogram methods, sized once.
struct HistogramScratch {
    std::vector<double> counts;
    std::vector<double> smoothed;
    void reserve(int bins);
};

// The threshold of `values` by `params.method` (see the top of the file); negative when none exists.
double histogram_threshold(std::span<const double> values, const HistogramThresholdParams& params,
    HistogramScratch& scratch);

// The threshold bin index of an already built histogram (exposed for the tests; -1 when none exists).
// `smoothed` is scratch of the same size (Intermodes).
int threshold_bin(std::span<const double> counts, const HistogramThresholdParams& params,
    std::span<double> smoothed);

} // namespace ocellus::sar
