#include "sar/panorama.h"

#include "core/latency.h"
#include "sar/outlier_filter.h"

#include <opencv2/core.hpp>
#include <opencv2/imgproc.hpp>
#include <opencv2/stitching/detail/blenders.hpp>
#include <opencv2/stitching/detail/seam_finders.hpp>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <vector>

namespace ocellus::sar {

namespace {

constexpr int kMaxBands = 10;
constexpr double kMinDepth = 1e-9; // the homography's denominator at a frame corner must exceed this
constexpr int kModelRimPx = 20; // ORB's patch (31 px) plus a margin, kept clear of the mosaic's rim
constexpr double kMaxFeatureGrowth = 4.0;
constexpr double kEmptyLevel = 0.25; // empty canvas in the preview: this fraction of grey
constexpr int kMinOverlapPixels = 100; // overlap needed to estimate the frame's gain and residual
constexpr double kMinGain = 0.5;
constexpr double kMaxGain = 2.0;

cv::Point2f apply(const cv::Matx33d& H, cv::Point2d p, double* depth)
{
    const cv::Vec3d q = H * cv::Vec3d(p.x, p.y, 1.0);
    *depth = q[2];
    return {static_cast<float>(q[0] / q[2]), static_cast<float>(q[1] / q[2])};
}

cv::Rect2f bounds(const std::array<cv::Point2f, 4>& c)
{
    float x0 = c[0].x;
    float y0 = c[0].y;
    float x1 = c[0].x;
    float y1 = c[0].y;
    for (const cv::Point2f& p : c) {
        x0 = std::min(x0, p.x);
        y0 = std::min(y0, p.y);
        x1 = std::max(x1, p.x);
        y1 = std::max(y1, p.y);
    }
    return {x0, y0, x1 - x0, y1 - y0};
}

cv::Matx33d translation(double x, double y)
{
    return {1, 0, x, 0, 1, y, 0, 0, 1};
}

cv::Ptr<cv::detail::SeamFinder> make_seam_finder(SeamMethod m)
{
    switch (m) {
    case SeamMethod::Voronoi: return cv::makePtr<cv::detail::VoronoiSeamFinder>();
    case SeamMethod::DynamicProgramming:
        return cv::makePtr<cv::detail::DpSeamFinder>(cv::detail::DpSeamFinder::COLOR_GRAD);
    case SeamMethod::GraphCut:
        return cv::makePtr<cv::detail::GraphCutSeamFinder>(cv::detail::GraphCutSeamFinderBase::COST_COLOR_GRAD);
    }
    return cv::makePtr<cv::detail::VoronoiSeamFinder>();
}

} // namespace

bool parse_seam_method(std::string_view name, SeamMethod* out)
{
    for (SeamMethod m : {SeamMethod::Voronoi, SeamMethod::DynamicProgramming, SeamMethod::GraphCut}) {
        if (name == seam_method_name(m)) {
            *out = m;
            return true;
        }
    }
    return false;
}

const char* seam_method_name(SeamMethod m)
{
    switch (m) {
    case SeamMethod::Voronoi: return "voronoi";
    case SeamMethod::DynamicProgramming: return "dp";
    case SeamMethod::GraphCut: return "graphcut";
    }
    return "?";
}

bool PanoramaParams::valid(std::string* why) const
{
    if (max_canvas_side < 64 || max_canvas_side > 32768) {
        *why = "panorama max_canvas_side " + std::to_string(max_canvas_side) + " outside 64..32768";
        return false;
    }
    if (bands < 1 || bands > kMaxBands) {
        *why = "panorama bands " + std::to_string(bands) + " outside 1.." + std::to_string(kMaxBands);
        return false;
    }
    if (!(max_overlap_residual >= 0)) {
        *why = "panorama max_overlap_residual must be >= 0 (0: no check)";
        return false;
    }
    if (!(seam_megapixels > 0.001 && seam_megapixels <= 100)) {
        *why = "panorama seam_megapixels must be in (0.001, 100]";
        return false;
    }
    if (border_px < 0 || border_px > 50) {
        *why = "panorama border_px " + std::to_string(border_px) + " outside 0..50";
        return false;
    }
    return true;
}

Mosaic start_mosaic(const cv::Mat& frame_bgr)
{
    Mosaic m;
    frame_bgr.copyTo(m.image);
    m.mask = cv::Mat(frame_bgr.size(), CV_8UC1, cv::Scalar(255));
    m.frames = 1;
    return m;
}

cv::Matx33d mosaic_from_cam(const cv::Matx33d& H_cam_from_obj, cv::Size mosaic_size)
{
    return translation(0.5 * mosaic_size.width, 0.5 * mosaic_size.height) * H_cam_from_obj.inv();
}

bool frame_outline(const cv::Matx33d& H, cv::Size frame, std::array<cv::Point2f, 4>* c)
{
    const double w = frame.width - 1;
    const double h = frame.height - 1;
    const cv::Point2d src[4] = {{0, 0}, {w, 0}, {w, h}, {0, h}};
    double first = 0;
    for (int i = 0; i < 4; ++i) {
        double depth = 0;
        (*c)[static_cast<std::size_t>(i)] = apply(H, src[i], &depth);
        if (!std::isfinite(depth) || std::abs(depth) < kMinDepth || (i > 0 && (depth > 0) != (first > 0))) {
            return false;
        }
        first = i == 0 ? depth : first;
    }
    return convex_quad(*c);
}

bool blend_frame(const Mosaic& mosaic, const cv::Mat& frame, const cv::Matx33d& H_mosaic_from_frame,
    const PanoramaParams& params, BlendOutcome* out, std::string* why)
{
    if (!params.valid(why)) {
        return false;
    }
    if (mosaic.empty() || mosaic.image.type() != CV_8UC3 || mosaic.mask.type() != CV_8UC1 ||
        mosaic.mask.size() != mosaic.image.size()) {
        *why = "the mosaic is empty or not a BGR image with a matching 8-bit mask";
        return false;
    }
    if (frame.empty() || frame.type() != CV_8UC3 || frame.cols < 16 || frame.rows < 16) {
        *why = "the frame to blend is not a BGR image of at least 16x16";
        return false;
    }
    std::array<cv::Point2f, 4> corners {};
    if (!frame_outline(H_mosaic_from_frame, frame.size(), &corners)) {
        *why = "the homography does not map the frame to a convex outline in front of the mosaic";
        return false;
    }
    // The new canvas: the mosaic and the frame's footprint.
    const cv::Rect2f footprint = bounds(corners);
    const double x0 = std::min(0.0, std::floor(static_cast<double>(footprint.x)));
    const double y0 = std::min(0.0, std::floor(static_cast<double>(footprint.y)));
    const double x1 = std::max(static_cast<double>(mosaic.image.cols), std::ceil(footprint.x + footprint.width) + 1.0);
    const double y1 = std::max(static_cast<double>(mosaic.image.rows), std::ceil(footprint.y + footprint.height) + 1.0);
    if (x1 - x0 > params.max_canvas_side || y1 - y0 > params.max_canvas_side) {
        *why = "the blend would make the mosaic " + std::to_string(static_cast<long long>(x1 - x0)) + "x" +
            std::to_string(static_cast<long long>(y1 - y0)) + ", above max_canvas_side " +
            std::to_string(params.max_canvas_side);
        return false;
    }
    const cv::Size canvas(static_cast<int>(x1 - x0), static_cast<int>(y1 - y0));
    const cv::Point shift(static_cast<int>(-x0), static_cast<int>(-y0));
    const cv::Matx33d H_canvas_from_frame = translation(shift.x, shift.y) * H_mosaic_from_frame;
    try {
        // 1. The frame warped into its footprint on the canvas, and its mask.
        auto t0 = std::chrono::steady_clock::now();
        cv::Rect frame_rect(static_cast<int>(std::floor(footprint.x)) + shift.x,
            static_cast<int>(std::floor(footprint.y)) + shift.y, static_cast<int>(std::ceil(footprint.width)) + 2,
            static_cast<int>(std::ceil(footprint.height)) + 2);
        frame_rect &= cv::Rect(cv::Point(0, 0), canvas);
        const cv::Matx33d H_rect = translation(-frame_rect.x, -frame_rect.y) * H_canvas_from_frame;
        cv::Mat warped;
        cv::Mat warped_mask;
        cv::warpPerspective(frame, warped, H_rect, frame_rect.size(), cv::INTER_LINEAR, cv::BORDER_CONSTANT);
        cv::warpPerspective(cv::Mat(frame.size(), CV_8UC1, cv::Scalar(255)), warped_mask, H_rect, frame_rect.size(),
            cv::INTER_NEAREST, cv::BORDER_CONSTANT);
        if (params.border_px > 0) {
            cv::erode(warped_mask, warped_mask,
                cv::getStructuringElement(
                    cv::MORPH_RECT, cv::Size(2 * params.border_px + 1, 2 * params.border_px + 1)));
        }
        const int frame_pixels = cv::countNonZero(warped_mask);
        if (frame_pixels == 0) {
            *why = "the warped frame covers no pixel of the canvas";
            return false;
        }
        const cv::Rect mosaic_rect(shift, mosaic.image.size());
        out->times.warp_ms = ms_since(t0);

        // 2. Gain compensation (the two-image case of Brown and Lowe's, with the mosaic held: the ratio
        // of the mean brightness of the overlap in the mosaic and in the frame), and how well the frame
        // matches the mosaic there.
        t0 = std::chrono::steady_clock::now();
        out->gain = 1.0;
        out->overlap_residual = 0;
        const cv::Rect both = frame_rect & mosaic_rect;
        cv::Mat overlap;
        if (!both.empty()) {
            cv::bitwise_and(mosaic.mask(both - shift), warped_mask(both - frame_rect.tl()), overlap);
        }
        const int overlap_pixels = overlap.empty() ? 0 : cv::countNonZero(overlap);
        if (overlap_pixels >= kMinOverlapPixels) {
            const cv::Mat under = mosaic.image(both - shift);
            const cv::Scalar a = cv::mean(under, overlap);
            const cv::Scalar b = cv::mean(warped(both - frame_rect.tl()), overlap);
            const double ma = a[0] + a[1] + a[2];
            const double mb = b[0] + b[1] + b[2];
            if (params.gain_compensation && mb > 1.0) {
                out->gain = std::clamp(ma / mb, kMinGain, kMaxGain);
                warped.convertTo(warped, CV_8UC3, out->gain);
            }
            cv::Mat g0;
            cv::Mat g1;
            cv::cvtColor(under, g0, cv::COLOR_BGR2GRAY);
            cv::cvtColor(warped(both - frame_rect.tl()), g1, cv::COLOR_BGR2GRAY);
            cv::absdiff(g0, g1, g0);
            out->overlap_residual = cv::mean(g0, overlap)[0];
        }
        out->overlap_fraction = static_cast<double>(overlap_pixels) / frame_pixels;
        if (params.max_overlap_residual > 0 && out->overlap_residual > params.max_overlap_residual) {
            *why = "the frame does not match the mosaic where they overlap (mean difference " +
                std::to_string(static_cast<int>(std::lround(out->overlap_residual))) + " grey levels, above " +
                std::to_string(static_cast<int>(std::lround(params.max_overlap_residual))) +
                "): the live homography is off; the mosaic is kept";
            return false;
        }
        out->times.exposure_ms = ms_since(t0);

        // 3. The seam, on downscaled images, within the frame's footprint and a margin of a few of the
        // blender's coarsest pixels (the rest of the mosaic is kept as it is, not passed through the
        // pyramids again at every blend).
        t0 = std::chrono::steady_clock::now();
        const int margin = 2 << params.bands;
        const cv::Rect work = cv::Rect(frame_rect.x - margin, frame_rect.y - margin, frame_rect.width + 2 * margin,
                                  frame_rect.height + 2 * margin) &
            cv::Rect(cv::Point(0, 0), canvas);
        const cv::Rect old_part = work & mosaic_rect;
        const cv::Mat old_image = mosaic.image(old_part - shift);
        const cv::Mat old_mask = mosaic.mask(old_part - shift);
        const std::vector<cv::Point> tl = {old_part.tl(), frame_rect.tl()};
        const double scale = std::min(1.0, std::sqrt(params.seam_megapixels * 1e6 / work.area()));
        std::vector<cv::UMat> small(2);
        std::vector<cv::UMat> small_masks(2);
        std::vector<cv::Point> small_tl(2);
        const cv::Mat* full[2] = {&old_image, &warped};
        const cv::Mat* full_masks[2] = {&old_mask, &warped_mask};
        for (std::size_t i = 0; i < 2; ++i) {
            const cv::Size s(std::max(1, static_cast<int>(std::lround(full[i]->cols * scale))),
                std::max(1, static_cast<int>(std::lround(full[i]->rows * scale))));
            cv::Mat f;
            cv::resize(*full[i], f, s, 0, 0, cv::INTER_AREA);
            f.convertTo(small[i], CV_32FC3);
            cv::resize(*full_masks[i], small_masks[i], s, 0, 0, cv::INTER_NEAREST);
            small_tl[i] = cv::Point(
                static_cast<int>(std::lround(tl[i].x * scale)), static_cast<int>(std::lround(tl[i].y * scale)));
        }
        make_seam_finder(params.seam)->find(small, small_tl, small_masks);
        cv::Mat seam_masks[2];
        for (std::size_t i = 0; i < 2; ++i) {
            cv::Mat grown;
            cv::dilate(small_masks[i], grown, cv::Mat());
            cv::resize(grown, seam_masks[i], full_masks[i]->size(), 0, 0, cv::INTER_LINEAR);
            cv::bitwise_and(seam_masks[i], *full_masks[i], seam_masks[i]);
        }
        out->times.seam_ms = ms_since(t0);

        // 4. Multi-band blending across the seam, then the blended region into the grown canvas.
        t0 = std::chrono::steady_clock::now();
        cv::detail::MultiBandBlender blender(false, params.bands);
        blender.prepare(work);
        for (std::size_t i = 0; i < 2; ++i) {
            cv::Mat s16;
            full[i]->convertTo(s16, CV_16SC3);
            blender.feed(s16, seam_masks[i], tl[i]);
        }
        cv::Mat result;
        cv::Mat result_mask;
        blender.blend(result, result_mask);
        Mosaic& m = out->mosaic;
        m.image = cv::Mat(canvas, CV_8UC3, cv::Scalar::all(0));
        m.mask = cv::Mat(canvas, CV_8UC1, cv::Scalar(0));
        mosaic.image.copyTo(m.image(mosaic_rect));
        mosaic.mask.copyTo(m.mask(mosaic_rect));
        cv::Mat blended;
        result(cv::Rect(cv::Point(0, 0), work.size())).convertTo(blended, CV_8UC3);
        const cv::Mat blended_mask = result_mask(cv::Rect(cv::Point(0, 0), work.size()));
        blended.copyTo(m.image(work), blended_mask);
        m.mask(work).setTo(cv::Scalar(255), blended_mask);
        m.frames = mosaic.frames + 1;
        out->times.blend_ms = ms_since(t0);
    } catch (const cv::Exception& e) {
        *why = std::string("OpenCV refused the blend: ") + e.what();
        return false;
    }
    out->shift_px = shift;
    for (std::size_t i = 0; i < 4; ++i) {
        out->frame_corners_px[i] = corners[i] + cv::Point2f(static_cast<float>(shift.x), static_cast<float>(shift.y));
    }
    return true;
}

bool build_mosaic_model(
    const Mosaic& mosaic, const DetectorParams& params, double frame_area_px, ObjectModel* model, std::string* why)
{
    if (mosaic.empty()) {
        *why = "the mosaic is empty";
        return false;
    }
    DetectorParams p = params;
    const double growth =
        std::clamp(cv::countNonZero(mosaic.mask) / std::max(frame_area_px, 1.0), 1.0, kMaxFeatureGrowth);
    p.object_features = static_cast<int>(std::lround(params.object_features * growth));
    p.object_corners = static_cast<int>(std::lround(params.object_corners * growth));
    cv::Mat inner;
    cv::erode(mosaic.mask, inner,
        cv::getStructuringElement(cv::MORPH_RECT, cv::Size(2 * kModelRimPx + 1, 2 * kModelRimPx + 1)),
        cv::Point(-1, -1), 1, cv::BORDER_CONSTANT, cv::Scalar(0));
    return build_object_model(mosaic.image, p, model, why, inner);
}

bool PanoramaPreview::configure(cv::Size size, std::string* why)
{
    if (size.width < 16 || size.height < 16) {
        *why = "panorama preview size " + std::to_string(size.width) + "x" + std::to_string(size.height) +
            " is below 16x16";
        return false;
    }
    size_ = size;
    background_ = cv::Mat(size, CV_8UC3, cv::Scalar::all(0));
    scale_ = 1;
    offset_ = {};
    return true;
}

void PanoramaPreview::set_mosaic(const Mosaic& mosaic, cv::Size frame_size)
{
    // The view: the mosaic with half a frame of room on every side, fitted and centred.
    const double view_w = mosaic.image.cols + frame_size.width;
    const double view_h = mosaic.image.rows + frame_size.height;
    scale_ = std::min(size_.width / view_w, size_.height / view_h);
    offset_ = {0.5 * (size_.width - scale_ * mosaic.image.cols), 0.5 * (size_.height - scale_ * mosaic.image.rows)};
    background_.setTo(cv::Scalar::all(0));
    const cv::Rect roi(static_cast<int>(std::lround(offset_.x)), static_cast<int>(std::lround(offset_.y)),
        std::max(1, static_cast<int>(std::lround(scale_ * mosaic.image.cols))),
        std::max(1, static_cast<int>(std::lround(scale_ * mosaic.image.rows))));
    const cv::Rect inside = roi & cv::Rect(cv::Point(0, 0), size_);
    if (inside.empty() || mosaic.empty()) {
        return;
    }
    cv::Mat scaled;
    cv::Mat scaled_mask;
    cv::resize(mosaic.image, scaled, roi.size(), 0, 0, cv::INTER_AREA);
    cv::resize(mosaic.mask, scaled_mask, roi.size(), 0, 0, cv::INTER_NEAREST);
    scaled.setTo(cv::Scalar::all(255.0 * kEmptyLevel), ~scaled_mask);
    scaled(inside - roi.tl()).copyTo(background_(inside));
}

void PanoramaPreview::render(const cv::Mat& frame_bgr, const cv::Matx33d* H_mosaic_from_frame, cv::Mat& out) const
{
    out.create(size_, CV_8UC3);
    background_.copyTo(out);
    if (H_mosaic_from_frame == nullptr || frame_bgr.empty()) {
        return;
    }
    const cv::Matx33d P = cv::Matx33d(scale_, 0, offset_.x, 0, scale_, offset_.y, 0, 0, 1) * *H_mosaic_from_frame;
    std::array<cv::Point2f, 4> c {};
    if (!frame_outline(P, frame_bgr.size(), &c)) {
        return;
    }
    const cv::Rect2f b = bounds(c);
    const cv::Rect box = cv::Rect(cv::Point(static_cast<int>(std::floor(b.x)), static_cast<int>(std::floor(b.y))),
                             cv::Point(static_cast<int>(std::ceil(b.x + b.width)) + 1,
                                 static_cast<int>(std::ceil(b.y + b.height)) + 1)) &
        cv::Rect(cv::Point(0, 0), size_);
    if (box.empty()) {
        return;
    }
    cv::Mat roi = out(box);
    cv::warpPerspective(
        frame_bgr, roi, translation(-box.x, -box.y) * P, box.size(), cv::INTER_LINEAR, cv::BORDER_TRANSPARENT);
    const cv::Scalar outline(0, 220, 255);
    for (std::size_t i = 0; i < 4; ++i) {
        cv::line(out, c[i], c[(i + 1) % 4], outline, 2, cv::LINE_AA);
    }
}

} // namespace ocellus::sar
