#pragma once
// A single-target image tracker for the head's gaze loop: a grey template cut from the first frame
// around a given point, searched in each new frame by normalised cross-correlation (OpenCV
// TM_CCOEFF_NORMED) within +-search_radius_px of the last position, with a parabolic sub-pixel peak.
// The target is lost when the best score is below min_score; the search then stays where it was. The
// search window is kept inside the image (near a border it is shifted, not cut), so every frame
// correlates a window of the same size into the score buffer sized at configure() (OpenCV's
// matchTemplate still takes scratch memory of its own). Limits: no
// scale or rotation search and no template update (drift-free, but appearance changes wear the score
// down); a stand-in for the SAR or multi-target trackers the issue names.

#include "core/image.h"

#include <opencv2/core/mat.hpp>

#include <string>

namespace ocellus::head {

struct TemplateTrackerParams {
    int image_width = 0;
    int image_height = 0;
    int template_px = 41; // odd
    int search_radius_px = 40;
    double min_score = 0.5;
    bool valid(std::string* why) const;
};

struct TrackResult {
    bool found = false;
    double u_px = 0.0, v_px = 0.0; // template centre
    double score = 0.0;
};

class TemplateTracker {
public:
    bool configure(const TemplateTrackerParams& params, std::string* why);
    // Cuts the template centred on (u, v) (moved inside the image if needed). False for a bad view.
    bool init(const ImageView& grey, double u_px, double v_px, std::string* why);
    TrackResult track(const ImageView& grey);
    bool initialised() const { return initialised_; }

private:
    TemplateTrackerParams params_;
    cv::Mat template_;
    cv::Mat scores_;
    double u_ = 0.0, v_ = 0.0;
    bool initialised_ = false;
};

} // namespace ocellus::head
