#pragma once
// Dense stereo matching for the `agv` mode: census costs (census.h), aggregated either over a box window
// with winner-takes-all or by semi-global matching (Hirschmueller, PAMI 2008) along 4 or 8 paths, then
// sub-pixel refinement, a uniqueness test and a left-right consistency check whose right-image
// disparities come from the same aggregated costs (no second matching pass).
// The AGV paper (Cucchiara, Perini, Pistoni, section 3.5) restricts the disparity search with the
// hypothesis that the maximum disparity falls from the bottom to the top of the image; RowDisparityRange
// derives that bound from the camera's height, tilt, focal length and baseline (see its comment), and the
// matcher searches only up to it on each row, so rows near the top cost less. The paper also runs the
// matcher at half resolution; `half_resolution` matches a 2x2-averaged pair and scales the result back up.
// Rectified Grey8 (or Bgr8) pairs in, disparity out as int16 in 1/16 pixel (OpenCV's fixed point) with
// a validity mask (255 valid, 0 invalid; invalid disparities are -16).
// All buffers are sized in configure(); compute() allocates nothing. Single-threaded; the SIMD kernels
// (stereo_simd.cpp, Google Highway) pick the widest instruction set of the CPU at run time.
// Limits: costs, path costs and their sums are 8-bit saturating; with large census windows and large P2
// the 8-path sum saturates far from the minimum (harmless for the winner, it flattens the uniqueness
// test). Disparities up to 256; the left-most `disparity` columns can only match inside the image.

#include "core/image.h"
#include "stereo/census.h"

#include <opencv2/core/mat.hpp>

#include <cstdint>
#include <memory>
#include <string>
#include <vector>

namespace ocellus {

enum class StereoAggregation : uint8_t {
    Box, // box window sum, winner-takes-all
    Sgm4, // semi-global matching, paths left, right, up, down
    Sgm8, // semi-global matching, plus the four diagonals
};

enum class SubpixelMethod : uint8_t {
    None,
    Parabola, // vertex of the parabola through the best cost and its neighbours
    Equiangular, // intersection of two lines of opposite slope (suits L1-like costs such as census)
};

// The paper's row-dependent disparity range. A camera at height `camera_height_m` above a flat floor,
// pitched down by `tilt_rad`, sees a horizontal plane at depth `drop` below it (in metres) at row v
// (pixels, down) with disparity
//     d(v) = B / drop * ((v - cy) cos(tilt) + f sin(tilt))
// (a point on the plane at camera coordinates (Y, Z) satisfies drop = Y cos(tilt) + Z sin(tilt), and
// v - cy = f Y / Z, d = f B / Z). It is linear in v and grows towards the bottom of the image. Everything
// the vehicle must see is assumed to lie between the floor and the plane `max_height_m` above it (the
// paper's "objects lie on the floor"): on the ray of row v the nearest such point lies on that top plane,
// so the top plane's disparity (with drop = camera_height_m - max_height_m) bounds row v's disparity.
// Rows whose ray does not reach the top plane (above its horizon) keep `min_row_disparities`, enough for
// distant walls. Plus a margin for calibration error and rolling terrain.
struct RowDisparityRange {
    bool enabled = false;
    double camera_height_m = 0.5; // above the floor
    double tilt_rad = 0.2; // pitch down from horizontal
    double focal_px = 500.0; // of the rectified pair
    double baseline_m = 0.12;
    double cy_px = -1.0; // principal point row; negative: the image centre
    double max_height_m = 0.3; // top of the tallest thing seen near the vehicle, below the camera
    int margin_px = 4;
    int min_row_disparities = 16;

    bool valid(std::string* why) const;
    // Maximum disparity (exclusive, at most num_disparities) of each of `height` rows, non-decreasing
    // from top to bottom.
    void fill(int height, int num_disparities, std::vector<int>* out) const;
};

struct StereoParams {
    int num_disparities = 64; // searched disparities 0..num_disparities-1, 2..256
    CensusParams census;
    StereoAggregation aggregation = StereoAggregation::Sgm4;
    int box_width = 7; // odd, box window (Box aggregation)
    int box_height = 7; // odd
    int p1 = 7; // SGM penalty for a disparity change of 1 between neighbours, in cost units (bits)
    int p2 = 40; // SGM penalty for larger changes, >= p1, in cost units
    SubpixelMethod subpixel = SubpixelMethod::Equiangular;
    int uniqueness_percent = 0; // the best cost must beat every other (beyond +-1) by this margin; 0 off
    bool lr_check = true;
    int lr_max_diff_px = 2; // left and right (integer) disparities may differ by this much
    bool half_resolution = false;
    RowDisparityRange row_range;
    // Speckle filter (cv::filterSpeckles): regions of fewer than speckle_window_px pixels (of the matched
    // image) whose neighbours differ by at most speckle_range_px are invalidated. Isolated mismatches
    // form such islands; on a floor they are false obstacles. 0 off.
    int speckle_window_px = 0;
    double speckle_range_px = 1.0;

    bool valid(std::string* why) const;
};

class StereoMatcher {
public:
    StereoMatcher();
    ~StereoMatcher();
    StereoMatcher(const StereoMatcher&) = delete;
    StereoMatcher& operator=(const StereoMatcher&) = delete;

    // Sizes every buffer for a width x height pair. False (with the reason) on bad parameters.
    bool configure(const StereoParams& params, int width, int height, std::string* why);
    // Matches one rectified pair of the configured size (Grey8 or Bgr8). Allocates nothing.
    // False (with the reason) when the views do not fit the configuration.
    bool compute(const ImageView& left, const ImageView& right, std::string* why);

    // Results of the last compute(), valid until the next: CV_16SC1 disparity in 1/16 px and the CV_8UC1
    // validity mask, both of the configured size.
    const cv::Mat& disparity_q4() const { return disparity_; }
    const cv::Mat& validity() const { return valid_; }
    // Maximum searched disparity of each row (of the matched resolution: halved in half-resolution mode).
    const std::vector<int>& row_disparities() const { return row_disp_; }
    // Disparity-pixel products the last compute() searched (the work the row range saves shows here).
    int64_t searched_cells() const { return searched_cells_; }

    const StereoParams& params() const { return params_; }

    // The SIMD instruction set the kernels run with on this CPU (e.g. "AVX2", "AVX3", "NEON").
    static const char* simd_target();

private:
    bool match(const uint8_t* left, int left_stride, const uint8_t* right, int right_stride);

    StereoParams params_;
    int width_ = 0;
    int height_ = 0;
    int work_width_ = 0;
    int work_height_ = 0;
    int work_disp_ = 0;
    int slot_ = 0; // bytes per pixel in the cost volumes (num_disparities rounded up to 64)
    std::vector<int> row_disp_;
    int64_t searched_cells_ = 0;

    cv::Mat grey_left_;
    cv::Mat grey_right_;
    cv::Mat half_left_;
    cv::Mat half_right_;
    cv::Mat padded_; // census input with replicated borders
    cv::Mat work_disp16_; // half-resolution results before upscaling
    cv::Mat work_valid_;
    cv::Mat disparity_;
    cv::Mat valid_;
    cv::Mat speckle_buf_; // cv::filterSpeckles' work space, sized in configure()

    struct Buffers;
    std::unique_ptr<Buffers> buffers_;
};

} // namespace ocellus
