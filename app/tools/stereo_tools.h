#pragma once
// Shared by ocellus-eval and ocellus-bench: loading a Middlebury-style stereo pair with ground truth,
// the stereo methods compared (ours and OpenCV's, all single-threaded), and the error measures.

#include "stereo/stereo_matcher.h"

#include <opencv2/core/mat.hpp>

#include <memory>
#include <string>
#include <vector>

namespace ocellus::tools {

// The opencv-doc copy of Middlebury 2006 "Aloe" (full size, 1282x1110).
extern const char* const kAloeLeft;
extern const char* const kAloeRight;
extern const char* const kAloeGt;
// aloeGT.png stores the full-size disparity in pixels (checked against a matcher in the README).
constexpr double kAloeGtScale = 1.0;

struct StereoCase {
    cv::Mat left; // CV_8UC1
    cv::Mat right; // CV_8UC1
    cv::Mat gt_px; // CV_32FC1, disparity in pixels at this size, 0 where unknown
    cv::Mat mask; // CV_8UC1, nonzero where scored
    std::string size_name; // "640x480"
};

// Reads the pair (any image format OpenCV reads, converted to grey), the ground truth (PFM, or an
// image whose values are disparity * gt_scale; 0 and inf are unknown) and an optional mask, and
// resizes all of them to `size` (native when empty); the ground truth's values scale with the width.
bool load_stereo_case(const std::string& left, const std::string& right, const std::string& gt, double gt_scale,
    const std::string& mask, cv::Size size, StereoCase* out, std::string* why);

// One stereo method: run() matches, disparity_px() returns the last result in pixels (CV_32FC1, < 0 invalid).
class StereoMethod {
public:
    virtual ~StereoMethod() = default;
    virtual void run(const cv::Mat& left, const cv::Mat& right) = 0;
    virtual void disparity_px(cv::Mat& out) const = 0;
};

// Names: ocellus_wta, ocellus_sgm4, ocellus_sgm4_nolr, ocellus_sgm8, ocellus_sgm4_half, ocellus_sgm4_rowrange
// (the row-dependent range of the default AGV geometry), cv_bm, cv_sgbm,
// cv_sgbm_3way, cv_binary_sgbm. nullptr (with the reason) for an unknown name or bad size.
std::unique_ptr<StereoMethod> make_stereo_method(
    const std::string& name, int width, int height, int num_disparities, std::string* why);
// The matcher parameters behind the ocellus_* names.
StereoParams ocellus_method_params(const std::string& name, int num_disparities);

struct StereoScore {
    double bad1_all = 0;
    double bad2_all = 0;
    double bad4_all = 0;
    double bad2_valid = 0;
    double avg_err_px = 0;
    double density = 0;
    int64_t scored_px = 0;
};

// Percentages of ground-truth pixels wrong by more than 1, 2, 4 px (invalid counts as wrong), of valid
// outputs wrong by more than 2 px, the mean absolute error of valid outputs and the share of valid outputs.
StereoScore score_disparity(const cv::Mat& disparity_px, const StereoCase& c);

// Pictures of a result: a colour map of `disparity_px` (near warm, far cool, scaled to num_disparities;
// invalid black) and an error map against the ground truth (green within 1 px, yellow 1-2, orange 2-4,
// red > 4, blue where the method gave nothing, black where the truth is unknown or masked out), written
// as <prefix>_disparity.png and <prefix>_error.png. False with the path that could not be written.
bool write_disparity_plots(const cv::Mat& disparity_px, const StereoCase& c, int num_disparities,
    const std::string& prefix, std::string* why);
// The ground truth as a colour map, <prefix>_gt.png.
bool write_ground_truth_plot(const StereoCase& c, int num_disparities, const std::string& prefix, std::string* why);

struct MethodTimes {
    double median_ms = 0;
    double min_ms = 0; // the least disturbed run: on a shared machine the fairer comparison
    // The calling thread's CPU time (CLOCK_THREAD_CPUTIME_ID): leaves out the time the thread waited
    // for a core, which on a loaded machine dominates the wall-clock spread.
    double cpu_median_ms = 0;
    double cpu_min_ms = 0;
};

// Times of `repeat` runs after one warm-up run.
MethodTimes time_method_ms(StereoMethod& m, const cv::Mat& left, const cv::Mat& right, int repeat);

} // namespace ocellus::tools
