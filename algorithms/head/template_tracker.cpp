#include "head/template_tracker.h"

#include <opencv2/imgproc.hpp>

#include <algorithm>
#include <cmath>

namespace ocellus::head {

namespace {
// Sub-pixel offset of a peak from three samples (parabola through them), in [-0.5, 0.5].
double parabola(double l, double c, double r)
{
    const double d = l - 2.0 * c + r;
    return d < 0.0 ? std::clamp(0.5 * (l - r) / d, -0.5, 0.5) : 0.0;
}
} // namespace

bool TemplateTrackerParams::valid(std::string* why) const
{
    if (template_px < 5 || template_px % 2 == 0) {
        *why = "the template size must be odd and at least 5 px";
        return false;
    }
    if (search_radius_px < 1) {
        *why = "the search radius must be at least 1 px";
        return false;
    }
    const int window = template_px + 2 * search_radius_px;
    if (image_width < window || image_height < window) {
        *why =
            "the image must be at least template + 2 x search radius (" + std::to_string(window) + " px) wide and high";
        return false;
    }
    if (!(min_score > -1.0 && min_score < 1.0)) {
        *why = "min_score must be in (-1, 1)";
        return false;
    }
    return true;
}

bool TemplateTracker::configure(const TemplateTrackerParams& params, std::string* why)
{
    if (!params.valid(why)) {
        return false;
    }
    params_ = params;
    template_.create(params.template_px, params.template_px, CV_8UC1);
    const int n = 2 * params.search_radius_px + 1;
    scores_.create(n, n, CV_32FC1);
    initialised_ = false;
    return true;
}

bool TemplateTracker::init(const ImageView& grey, double u_px, double v_px, std::string* why)
{
    if (grey.empty() || grey.format != PixelFormat::Grey8 || grey.width != params_.image_width ||
        grey.height != params_.image_height) {
        *why = "the tracker needs a grey frame of the configured size";
        return false;
    }
    if (!std::isfinite(u_px) || !std::isfinite(v_px)) {
        *why = "the tracker's start point is not finite";
        return false;
    }
    const int h = params_.template_px / 2;
    const int cu = std::clamp(static_cast<int>(std::lround(u_px)), h, grey.width - 1 - h);
    const int cv = std::clamp(static_cast<int>(std::lround(v_px)), h, grey.height - 1 - h);
    grey.mat()(cv::Rect(cu - h, cv - h, params_.template_px, params_.template_px)).copyTo(template_);
    u_ = cu;
    v_ = cv;
    initialised_ = true;
    return true;
}

TrackResult TemplateTracker::track(const ImageView& grey)
{
    TrackResult r;
    if (!initialised_ || grey.empty() || grey.format != PixelFormat::Grey8 || grey.width != params_.image_width ||
        grey.height != params_.image_height) {
        return r;
    }
    const int h = params_.template_px / 2;
    const int R = params_.search_radius_px;
    const int window = params_.template_px + 2 * R;
    const int x0 = std::clamp(static_cast<int>(std::lround(u_)) - h - R, 0, grey.width - window);
    const int y0 = std::clamp(static_cast<int>(std::lround(v_)) - h - R, 0, grey.height - window);
    cv::matchTemplate(grey.mat()(cv::Rect(x0, y0, window, window)), template_, scores_, cv::TM_CCOEFF_NORMED);
    double best = 0.0;
    cv::Point at;
    cv::minMaxLoc(scores_, nullptr, &best, nullptr, &at);
    r.score = best;
    if (!(best >= params_.min_score)) {
        return r;
    }
    double du = 0.0, dv = 0.0;
    if (at.x > 0 && at.x < scores_.cols - 1) {
        du = parabola(scores_.at<float>(at.y, at.x - 1), best, scores_.at<float>(at.y, at.x + 1));
    }
    if (at.y > 0 && at.y < scores_.rows - 1) {
        dv = parabola(scores_.at<float>(at.y - 1, at.x), best, scores_.at<float>(at.y + 1, at.x));
    }
    u_ = x0 + at.x + h + du;
    v_ = y0 + at.y + h + dv;
    r.found = true;
    r.u_px = u_;
    r.v_px = v_;
    return r;
}

} // namespace ocellus::head
