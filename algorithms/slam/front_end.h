#pragma once
// The stereo front end of the `slam` mode (Herath, Kodagoda, Dissanayake, IROS 2006, sections III and
// IV.A): Shi-Tomasi corners tracked from frame to frame by pyramidal Lucas-Kanade (OpenCV), the number of
// features held constant by detecting new corners, away from the tracked ones, whenever tracks are lost;
// a forward-backward check drops tracks that do not return to where they started. Each feature gets the
// disparity of the dense map at its pixel (bilinear over valid pixels) from a pluggable DisparitySource
// (Ocellus's census SGM, stereo/stereo_matcher.h, or OpenCV's SGBM) and, for the noise filter of section
// IV.A, the standard deviation of the depths f B / d over the 3x3 disparity patch around it (infinite
// when any of the nine is invalid): a feature on a depth discontinuity (a corner formed by two far apart
// surfaces) shows a large spread and is not a fixed point in the world. Beyond the paper, the front end
// serves that filter (FrontEndParams::max_depth_std_m): new corners are taken first among those it passes,
// and a track it rejects for drop_rejected_frames frames in a row gives its slot to a new corner.
// Limits: grey 8-bit rectified pairs; track ids only grow; a lost track never comes back (the loop
// closure of section V re-associates it with its old landmark instead).

#include <opencv2/core/mat.hpp>

#include <cstdint>
#include <memory>
#include <string>
#include <vector>

namespace ocellus {
class StereoMatcher;
struct StereoParams;
} // namespace ocellus

namespace ocellus::slam {

struct StereoFeature {
    int64_t track_id = 0;
    float u_px = 0; // left image
    float v_px = 0;
    float d_px = 0; // disparity, <= 0 when there is none
    float depth_std_m = 0; // over the 3x3 disparity patch; +inf when a pixel of it is invalid
};

// Dense disparity of a rectified grey pair, in pixels (CV_32FC1, <= 0 where invalid).
class DisparitySource {
public:
    virtual ~DisparitySource() = default;
    virtual bool compute(
        const cv::Mat& left_grey, const cv::Mat& right_grey, cv::Mat* disparity_px, std::string* why) = 0;
    virtual const char* name() const = 0;
};

// Ocellus's census + SGM matcher (stereo/stereo_matcher.h).
std::unique_ptr<DisparitySource> make_census_disparity(
    const StereoParams& params, int width, int height, std::string* why);
// OpenCV's StereoSGBM (num_disparities a multiple of 16).
std::unique_ptr<DisparitySource> make_sgbm_disparity(int num_disparities, int block_size);

struct FrontEndParams {
    int features = 30; // held constant
    double quality = 0.01; // Shi-Tomasi quality level (of the strongest corner's eigenvalue)
    double min_distance_px = 12.0; // between features
    int lk_window_px = 15; // odd
    int lk_levels = 3; // pyramid levels above the base
    double max_fb_error_px = 1.0; // forward-backward tracking error
    int border_px = 8; // features nearer the image edge are dropped
    double f_px = 160.0; // for the depth of the noise filter
    double baseline_m = 0.088;
    // The noise filter's threshold (StereoSlamParams::max_depth_std_m). New corners are taken first among
    // those whose 3x3 depth spread is within it, and a track outside it (or without disparity) for
    // drop_rejected_frames frames in a row is dropped, so that far or unmatched corners, which track well
    // and would otherwise keep their slots for ever, give way to corners the filter can use. 0: neither.
    double max_depth_std_m = 0.1;
    int drop_rejected_frames = 5;

    bool valid(std::string* why) const;
};

class StereoFrontEnd {
public:
    bool configure(const FrontEndParams& params, int width, int height, std::string* why);
    void reset();
    // Tracks into the new left image, tops up the features, samples the disparity map. `out` is resized to
    // the number of features (capacity reserved in configure()).
    bool process(
        const cv::Mat& left_grey, const cv::Mat& disparity_px, std::vector<StereoFeature>* out, std::string* why);

private:
    // Whether the noise filter's depth spread at p is within max_depth_std_m.
    bool usable(const cv::Mat& disparity_px, const cv::Point2f& p) const;
    void add_track(const cv::Point2f& p, int rejected);

    FrontEndParams params_;
    int width_ = 0;
    int height_ = 0;
    int64_t next_id_ = 1;
    cv::Mat prev_;
    std::vector<cv::Mat> prev_pyr_;
    std::vector<cv::Mat> pyr_;
    std::vector<cv::Point2f> points_;
    std::vector<int64_t> ids_;
    std::vector<int> rejected_; // consecutive frames each track was outside max_depth_std_m
    std::vector<cv::Point2f> fallback_; // corners outside it, taken when too few are inside
    std::vector<cv::Point2f> next_;
    std::vector<cv::Point2f> back_;
    std::vector<uint8_t> status_;
    std::vector<uint8_t> status_back_;
    std::vector<float> err_;
    std::vector<cv::Point2f> corners_;
    cv::Mat mask_;
};

// Disparity at a sub-pixel location (bilinear over the valid of the four neighbours; <= 0 when none).
float sample_disparity(const cv::Mat& disparity_px, float u_px, float v_px);
// Standard deviation of f B / d over the 3x3 patch around (u, v); +inf when any pixel is invalid.
float patch_depth_std(const cv::Mat& disparity_px, float u_px, float v_px, double f_px, double baseline_m);

} // namespace ocellus::slam
