#pragma once
// Panorama stitching with a real-time preview (Lee and Jang 2018, section IV.3, Fig. 9-10). The planar
// tracker tracks the mosaic itself as its object: the first frame is the mosaic, the tracker's object
// homography H_cam_from_obj gives the live homography between the camera frame and the mosaic, and the
// preview draws the live frame over the mosaic with it on every frame. When the user selects a frame (a
// button, a command), blend_frame() blends it into the mosaic with OpenCV's stitching detail API (after
// Brown and Lowe's automatic stitcher, the paper's [31]): the frame warped into mosaic pixels by the
// live homography, gain compensation of the frame to the mosaic over their overlap (optional), a seam between them
// found on downscaled images (dynamic programming by default; Voronoi or graph cut) and multi-band blending across the
// seam. The canvas grows to hold the frame (the shift of the old pixels is returned, for the tracker's rebase), up to
// max_canvas_side. It is slow (tens to hundreds of ms) and allocates: the app runs it on a blending thread and builds
// the new object model there too (build_mosaic_model()). PanoramaPreview is the per-frame part: the mosaic scaled once
// per blend into a view that leaves half a frame of room around it, and the live frame warped over it within its own
// bounding box. Errors: bool with the reason; a homography that does not map the frame to a convex quadrilateral in
// front of the mosaic, one that would make the canvas larger than max_canvas_side, or one under which
// the frame does not match the mosaic where they overlap (max_overlap_residual), is refused and the
// mosaic is kept.

#include "sar/detection.h"

#include <opencv2/core/mat.hpp>
#include <opencv2/core/matx.hpp>
#include <opencv2/core/types.hpp>

#include <array>
#include <cstdint>
#include <string>
#include <string_view>

namespace ocellus::sar {

enum class SeamMethod : uint8_t { Voronoi, DynamicProgramming, GraphCut };

// "voronoi", "dp", "graphcut".
bool parse_seam_method(std::string_view name, SeamMethod* out);
const char* seam_method_name(SeamMethod m);

struct PanoramaParams {
    int max_canvas_side = 8192; // px; a blend that needs a larger mosaic is refused
    int bands = 5; // multi-band blending levels (1..10)
    SeamMethod seam = SeamMethod::DynamicProgramming;
    double seam_megapixels = 0.1; // the seam is found on images scaled down to about this size
    bool gain_compensation = true; // scale the frame to the mosaic's mean brightness over their overlap
    int border_px = 2; // the warped frame's mask is eroded by this much (interpolation at its rim)
    // A blend whose frame differs from the mosaic over their overlap by more than this mean absolute
    // grey difference is refused (a wrong live homography would spoil the mosaic; 0: no check).
    double max_overlap_residual = 20;
    bool valid(std::string* why) const;
};

struct Mosaic {
    cv::Mat image; // BGR
    cv::Mat mask; // CV_8UC1, 255 where the mosaic has content
    int frames = 0; // frames blended into it (the first frame counts)
    bool empty() const { return image.empty(); }
};

// The first frame as a mosaic (a copy).
Mosaic start_mosaic(const cv::Mat& frame_bgr);

struct BlendTimes {
    double warp_ms = 0;
    double exposure_ms = 0;
    double seam_ms = 0;
    double blend_ms = 0;
};

struct BlendOutcome {
    Mosaic mosaic;
    cv::Point shift_px; // new mosaic pixel = old mosaic pixel + shift_px (the canvas grew left/up)
    std::array<cv::Point2f, 4> frame_corners_px {}; // the blended frame's outline in the new mosaic
    double gain = 1; // applied to the frame (gain compensation)
    double overlap_fraction = 0; // of the frame's footprint already in the mosaic
    double overlap_residual = 0; // mean absolute grey difference of frame and mosaic there, after the gain
    BlendTimes times;
};

// Blends `frame` (BGR, any size) into `mosaic`; H_mosaic_from_frame maps frame pixels to mosaic pixels.
bool blend_frame(const Mosaic& mosaic, const cv::Mat& frame, const cv::Matx33d& H_mosaic_from_frame,
    const PanoramaParams& params, BlendOutcome* out, std::string* why);

// The tracker's object model of a mosaic: ORB features and corners only where the mosaic has content,
// away from its rim (whose edge against the empty canvas is no feature of the scene). Feature counts
// grow with the mosaic's area relative to `frame_area_px` (up to 4x the params').
bool build_mosaic_model(
    const Mosaic& mosaic, const DetectorParams& params, double frame_area_px, ObjectModel* model, std::string* why);

// The planar tracker's object homography (object pixels with the origin at the mosaic's centre, as
// ObjectModel::p_w) as H_mosaic_from_cam, mosaic pixels from camera pixels.
cv::Matx33d mosaic_from_cam(const cv::Matx33d& H_cam_from_obj, cv::Size mosaic_size);

// A frame's corners (top left, top right, bottom right, bottom left) under H; false when one falls
// behind the homography's horizon (the corners after it are then left as they were) or the outline is
// not a convex quadrilateral.
bool frame_outline(const cv::Matx33d& H, cv::Size frame, std::array<cv::Point2f, 4>* corners);

// The per-frame preview.
class PanoramaPreview {
public:
    // `size`: the preview's size (the display's, or the preview page's).
    bool configure(cv::Size size, std::string* why);
    // A new mosaic (once per blend; allocates).
    void set_mosaic(const Mosaic& mosaic, cv::Size frame_size);
    // The mosaic with the live frame drawn over it where H_mosaic_from_frame puts it (nullptr: not
    // tracking; the mosaic alone) into `out` (size() x CV_8UC3; reused, no allocation once sized).
    void render(const cv::Mat& frame_bgr, const cv::Matx33d* H_mosaic_from_frame, cv::Mat& out) const;
    cv::Size size() const { return size_; }
    // Preview pixel = scale() * mosaic pixel + offset().
    double scale() const { return scale_; }
    cv::Point2d offset() const { return offset_; }

private:
    cv::Size size_;
    cv::Mat background_; // the mosaic scaled into the view, dimmed where empty
    double scale_ = 1;
    cv::Point2d offset_;
};

} // namespace ocellus::sar
