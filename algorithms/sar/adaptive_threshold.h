#pragma once
// Adaptive RANSAC distance threshold of Lee and Jang 2018, Table 3. The threshold starts at
// t0 = s / 100, s being the diagonal of the object in the camera image. Over each interval of n frames
// every feature's distance d_i,j = |p_i,j - H p_w,j| (the outlier filter's) is collected; at the end
// of the interval each feature's mean d_j,mean is taken, features whose mean exceeds `impulse_factor`
// (the paper's 2) times the mean of the means are dropped as impulse errors, and the remaining means
// are thresholded by the selected histogram method (threshold.h) to give t1. The normalised threshold
// t_nor = t1 / s is kept, and the filter uses t_nor * s, so the threshold follows the object's distance.
// Features are identified by a slot index in 0..max_features-1 (the tracker's); a slot that is given a
// new feature is cleared with forget(). The means average over the frames a feature was present in.
// Deviation from the paper: t1 is clamped to [min_threshold_px, max_factor * t0] so that a very clean
// interval (all features sub-pixel) cannot drive the threshold below the tracker's noise floor, and a
// very noisy one cannot open it past the point where occluded features pass. No allocation after
// configure().

#include "sar/threshold.h"

#include <cstdint>
#include <string>
#include <vector>

namespace ocellus::sar {

struct AdaptiveThresholdParams {
    HistogramThresholdParams histogram;
    int interval_frames = 100; // n
    double impulse_factor = 2.0;
    double initial_fraction = 0.01; // t0 = s * initial_fraction (s / 100)
    double min_threshold_px = 2.0; // LK's error under blur and noise: a tighter one drops good features
    double max_factor = 3.0; // t1 <= max_factor * t0
    int min_features = 8; // fewer usable means at the end of an interval: keep the old threshold
    int max_features = 1024;
    bool valid(std::string* why) const;
};

class AdaptiveThreshold {
public:
    bool configure(const AdaptiveThresholdParams& params, std::string* why);
    void reset(); // back to t_nor = initial_fraction, all sums cleared
    void forget(int slot); // the slot now holds a different feature
    void add(int slot, double distance_px);
    // Ends a frame; at the end of every interval recomputes t_nor from the collected means using the
    // object diagonal `s_px` of this frame. Returns true when t_nor was updated.
    bool end_frame(double s_px);
    double threshold_px(double s_px) const { return t_nor_ * s_px; }
    // The object's diagonal changes by 1 / factor for another reason than distance (a grown mosaic):
    // t_nor follows so that the pixel threshold stays.
    void rescale(double factor) { t_nor_ *= factor; }
    double t_nor() const { return t_nor_; }
    int updates() const { return updates_; }
    double last_t1_px() const { return last_t1_px_; }

private:
    AdaptiveThresholdParams params_;
    std::vector<double> sum_;
    std::vector<int> count_;
    std::vector<double> means_;
    HistogramScratch scratch_;
    double t_nor_ = 0.01;
    double last_t1_px_ = 0;
    int frame_ = 0;
    int updates_ = 0;
};

} // namespace ocellus::sar
