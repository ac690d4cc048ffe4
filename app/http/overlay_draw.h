#pragma once
// Drawing helpers the modes' overlays share (encoder thread): the darkened text band at the top of a
// preview and its two lines of text.

#include <opencv2/core/mat.hpp>

namespace ocellus::overlay {

constexpr int kBandHeightPx = 44;
constexpr double kBandAlpha = 0.55;
constexpr double kFontScale = 0.5;
constexpr int kTextX = 8;
constexpr int kTextY1 = 17;
constexpr int kTextY2 = 36;
const cv::Scalar kTextColour(255, 255, 255);

// Darkens the top band of the preview for text.
void draw_band(cv::Mat& bgr);

// Smaller text on small previews (320x240), so a band line fits.
double font_scale(const cv::Mat& bgr);

// One line of text at the band's left edge, baseline `y`.
void put_line(cv::Mat& bgr, const char* text, int y, const cv::Scalar& colour = kTextColour);

// Text at `at` (baseline left) in the preview's font size.
void put_text(cv::Mat& bgr, const char* text, cv::Point at, const cv::Scalar& colour);

// `src` (BGR) subsampled to the nearest pixel into `dst`'s size (frame thread: no allocation).
void subsample_into(const cv::Mat& src, cv::Mat& dst);

// `inset` in the lower right corner of the preview with a border and a label; nothing when it does not
// fit below the band.
void draw_inset(cv::Mat& bgr, const cv::Mat& inset, const char* label);

} // namespace ocellus::overlay
