#pragma once
// A SORT-like baseline (after Bewley et al., "Simple Online and Realtime Tracking", ICIP 2016): each
// track is a constant-velocity Kalman filter on the image box (centre, width, height and the centre's
// velocity); detections are matched to the predicted boxes one-to-one by the Hungarian method on
// 1 - IoU, pairs below min_iou refused; unmatched detections start tracks, tracks unmatched for more
// than max_missed_frames end, and a track is reported once it has min_hits matches. It uses no image
// at all, which is what makes it the baseline for the colour-based tracker (tracker.h).
// Fixed-size matrices and buffers sized by configure(): process() allocates nothing.
// Limits: SORT's area/aspect parametrisation is replaced by width/height; no ground plane.

#include "mot/assignment.h"
#include "mot/tracker.h"

#include <opencv2/core/matx.hpp>

#include <string>
#include <vector>

namespace ocellus::mot {

struct SortParams {
    int max_targets = 64;
    int max_detections = 64;
    double min_iou = 0.3;
    int max_missed_frames = 3;
    int min_hits = 3;
    double position_noise_px = 1.0; // process noise of the centre per frame
    double size_noise_px = 1.0;
    double velocity_noise_px = 0.5;
    double measurement_noise_px = 2.0;
    bool valid(std::string* why) const;
};

class SortTracker {
public:
    bool configure(const SortParams& params, std::string* why);
    void process(const Detection* detections, int detection_count);
    const TrackOutput* tracks() const { return outputs_.data(); }
    int track_count() const { return output_count_; }

private:
    struct Track {
        bool alive = false;
        int id = 0;
        int hits = 0;
        int age = 0;
        int missed = 0;
        cv::Vec6d x; // cx, cy, w, h, vx, vy
        cv::Matx66d P;
    };
    SortParams p_;
    int next_id_ = 1;
    std::vector<Track> tracks_;
    std::vector<double> cost_;
    std::vector<int> row_to_col_;
    std::vector<char> det_used_;
    Assignment solver_;
    std::vector<TrackOutput> outputs_;
    int output_count_ = 0;
};

} // namespace ocellus::mot
