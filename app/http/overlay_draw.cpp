#include "http/overlay_draw.h"

#include <opencv2/imgproc.hpp>

namespace ocellus::overlay {

void draw_band(cv::Mat& bgr)
{
    cv::Mat band = bgr(cv::Rect(0, 0, bgr.cols, std::min(kBandHeightPx, bgr.rows)));
    band.convertTo(band, -1, 1.0 - kBandAlpha, 0.0);
}

double font_scale(const cv::Mat& bgr)
{
    constexpr int kSmallWidthPx = 480;
    constexpr double kSmallFontScale = 0.36;
    return bgr.cols < kSmallWidthPx ? kSmallFontScale : kFontScale;
}

void put_line(cv::Mat& bgr, const char* text, int y, const cv::Scalar& colour)
{
    put_text(bgr, text, {kTextX, y}, colour);
}

void put_text(cv::Mat& bgr, const char* text, cv::Point at, const cv::Scalar& colour)
{
    cv::putText(bgr, text, at, cv::FONT_HERSHEY_SIMPLEX, font_scale(bgr), colour, 1, cv::LINE_AA);
}

} // namespace ocellus::overlay
