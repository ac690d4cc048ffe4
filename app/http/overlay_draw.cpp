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

void subsample_into(const cv::Mat& src, cv::Mat& dst)
{
    for (int y = 0; y < dst.rows; ++y) {
        const auto* from = src.ptr<cv::Vec3b>(y * src.rows / dst.rows);
        auto* to = dst.ptr<cv::Vec3b>(y);
        for (int x = 0; x < dst.cols; ++x) {
            to[x] = from[x * src.cols / dst.cols];
        }
    }
}

void draw_inset(cv::Mat& bgr, const cv::Mat& inset, const char* label)
{
    constexpr int kMarginPx = 6;
    const cv::Scalar border(200, 200, 200);
    if (inset.empty() || inset.cols + 2 * kMarginPx > bgr.cols || inset.rows + kBandHeightPx + 2 * kMarginPx > bgr.rows) {
        return;
    }
    const cv::Rect at(bgr.cols - inset.cols - kMarginPx, bgr.rows - inset.rows - kMarginPx, inset.cols, inset.rows);
    inset.copyTo(bgr(at));
    cv::rectangle(bgr, at, border, 1);
    put_text(bgr, label, {at.x + 3, at.y + 12}, border);
}

} // namespace ocellus::overlay
