#pragma once
// The colour observation model of Cai, de Freitas and Little (ECCV 2006, section 5.1, after Perez et al.
// ECCV 2002): an HSV histogram over a target's box, split into a top and a bottom half whose histograms
// are concatenated, so that a red shirt over blue trousers differs from the reverse. A pixel with enough
// saturation and value falls into one of hue_bins x sat_bins bins, a dark or grey one into one of
// value_bins bins. Each pixel is weighted by the Epanechnikov profile k(r) = 1 - r of its normalised
// squared distance r from the box centre (eq. 12), and each half is normalised to sum 0.5. Distance to
// the reference model is the Bhattacharyya distance d = sqrt(1 - sum sqrt(p q)); the likelihood is
// exp(-lambda d^2).
//
// The per-pixel bin lookup is done once per frame for the whole image (compute_bin_image), so the
// histogram of a candidate box only counts bin indices. Mean-shift (section 5.2) moves a box centre to
// the weighted mean of its pixel positions with the weights of eq. 13, w = sqrt(q_ref(b) / q(b)); with
// the Epanechnikov profile the shadow kernel is constant and drops out.
// With `simd` (the default) the kernel weights and the Bhattacharyya sums run on Highway vectors in single
// precision (colour_simd.h), as do the mean-shift weights, once per bin into a table that each pixel then
// looks up. Each row of a box is first cut to the span where the kernel is positive, the spans of a batch
// of rows computed together. The scalar double-precision loops stay as the reference (tests compare the two).
// Limits: the histogram's scatter-add is scalar on every path; `pixel_step` subsamples rows and columns.

#include <opencv2/core/mat.hpp>

#include <cstdint>
#include <string>

namespace ocellus::mot {

struct ColourModelParams {
    int hue_bins = 8;
    int sat_bins = 8;
    int value_bins = 8;
    int min_saturation = 26; // of 255: below it (or below min_value) a pixel goes to the value bins
    int min_value = 51; // of 255
    int pixel_step = 1; // sample every n-th row and column of a box
    bool simd = true; // Highway kernels (colour_simd.h); false: the scalar reference
    bool valid(std::string* why) const;
    int bins_per_half() const { return hue_bins * sat_bins + value_bins; }
    int bins() const { return 2 * bins_per_half(); }
};

// hsv: CV_8UC3 as from cv::COLOR_BGR2HSV (hue 0..179). bins: CV_16UC1 of the same size (pre-allocated).
void compute_bin_image(const cv::Mat& hsv, const ColourModelParams& p, cv::Mat& bins);

struct Box2 {
    double cx_px = 0;
    double cy_px = 0;
    double half_w_px = 0;
    double half_h_px = 0;
};

// Fills hist (p.bins() floats). Returns false when either half has no pixel inside the image.
bool region_histogram(const cv::Mat& bins, const ColourModelParams& p, const Box2& box, float* hist);

double bhattacharyya_coefficient(const float* a, const float* b, int n); // scalar reference
double bhattacharyya_coefficient(const float* a, const float* b, int n, bool simd);

// The instruction set of the SIMD path ("AVX2", "NEON", ...).
const char* colour_simd_target();

// One mean-shift step from `box` towards pixels whose colours are under-represented relative to `ref`,
// given the box's own histogram `cur`. Returns false when no pixel of the box is usable.
bool mean_shift_step(const cv::Mat& bins, const ColourModelParams& p, const float* ref, const float* cur, Box2* box);

} // namespace ocellus::mot
