#pragma once
// Feature tracks for the rotation calibration (Batista et al., section 3.4: "corresponding features in
// each pair of images are found"): Shi-Tomasi corners (cv::goodFeaturesToTrack) followed image to image
// by pyramidal Lucas-Kanade (cv::calcOpticalFlowPyrLK), kept only when tracking back lands within
// max_fb_error_px of the start (forward-backward check), topped up with new corners away from the
// live ones after each image. The images must come in an order where neighbours overlap (a sweep of the
// head, not a random shuffle). Buffers are sized at configure(); OpenCV's pyramid and corner
// functions allocate internally, which is acceptable for this offline step.
// Limits: no drift correction, so a long track accumulates KLT error; corners are sub-pixel refined by
// LK only.

#include "calib/rotation_calib.h"

#include <opencv2/core/mat.hpp>

#include <string>
#include <vector>

namespace ocellus::calib {

struct KltParams {
    int max_corners = 300; // live tracks are topped up to this many
    double quality = 0.01; // goodFeaturesToTrack quality level
    double min_distance_px = 15;
    int window_px = 21;
    int pyramid_levels = 4;
    double max_fb_error_px = 0.3;
    int border_px = 8; // corners this close to the image edge are not started
    bool valid(std::string* why) const;
};

class KltTracker {
public:
    bool configure(const KltParams& params, int image_width, int image_height, std::string* why);
    // Adds the next image (8-bit grey, the configured size); false with a reason when it is not.
    bool add_image(const cv::Mat& grey, std::string* why);
    int images() const { return images_; }
    // All tracks with at least two observations.
    std::vector<PointTrack> tracks() const;

private:
    KltParams params_;
    int width_ = 0;
    int height_ = 0;
    int images_ = 0;
    cv::Mat prev_;
    std::vector<PointTrack> all_;
    std::vector<int> live_; // indices into all_
    std::vector<cv::Point2f> p0_;
    std::vector<cv::Point2f> p1_;
    std::vector<cv::Point2f> back_;
    std::vector<unsigned char> status_;
    std::vector<unsigned char> status_back_;
    std::vector<float> err_;
    std::vector<cv::Point2f> corners_;
    cv::Mat mask_;
};

} // namespace ocellus::calib
