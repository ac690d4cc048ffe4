// The stereo matcher's parameters, buffers and the glue around the SIMD kernels (stereo_simd.cpp): grey
// conversion, the optional 2x2 reduction of the half-resolution mode (AGV paper, section 3.5: "the same
// noise level using a half-resolution disparity map"), census planes, the reversed right planes the cost
// kernel reads, the row-dependent disparity range, and the upscaling of half-resolution results.
// Limits: see stereo_matcher.h.

#include "stereo/stereo_matcher.h"

#include "stereo/stereo_simd.h"

#include <opencv2/calib3d.hpp>

#include <algorithm>
#include <cmath>
#include <cstdlib>
#include <cstring>

namespace ocellus {

namespace {

bool fail(std::string* why, const std::string& what)
{
    if (why != nullptr) {
        *why = what;
    }
    return false;
}

struct FreeDeleter {
    void operator()(uint8_t* p) const { std::free(p); }
};
using AlignedBytes = std::unique_ptr<uint8_t[], FreeDeleter>;

AlignedBytes aligned_bytes(size_t n, uint8_t fill)
{
    const size_t rounded =
        (std::max<size_t>(n, 1) + stereo_simd::kSlotAlign - 1) / stereo_simd::kSlotAlign * stereo_simd::kSlotAlign;
    AlignedBytes p(static_cast<uint8_t*>(std::aligned_alloc(stereo_simd::kSlotAlign, rounded)));
    if (p) {
        std::memset(p.get(), fill, rounded);
    }
    return p;
}

size_t round_up(size_t n, size_t m)
{
    return (n + m - 1) / m * m;
}

constexpr int kMaxDisparities = 256;
constexpr int kMaxBoxSide = 15; // 15 x 15 x 255 fits the 16-bit box sums
constexpr int kMinWorkSide = 8;

} // namespace

struct StereoMatcher::Buffers {
    size_t plane_stride = 0;
    size_t plane_size = 0;
    size_t rev_stride = 0;
    size_t rev_size = 0;
    AlignedBytes left_planes;
    AlignedBytes right_planes;
    AlignedBytes right_rev;
    AlignedBytes volume;
    AlignedBytes path_rows;
    AlignedBytes path_mins;
    AlignedBytes line;
    AlignedBytes cost_ring;
    AlignedBytes column_sums;
    AlignedBytes sums;
    AlignedBytes right_best;
    AlignedBytes right_disp;
    AlignedBytes row_min;
    AlignedBytes row_best;
};

bool RowDisparityRange::valid(std::string* why) const
{
    if (!(camera_height_m > 0.0)) {
        return fail(why, "row_range camera_height_m must be > 0");
    }
    if (!(max_height_m >= 0.0 && max_height_m < camera_height_m)) {
        return fail(why, "row_range max_height_m must be >= 0 and below camera_height_m");
    }
    if (!(focal_px > 0.0) || !(baseline_m > 0.0)) {
        return fail(why, "row_range focal_px and baseline_m must be > 0");
    }
    if (!(std::abs(tilt_rad) < 1.5)) {
        return fail(why, "row_range tilt_rad must be within +-1.5 rad");
    }
    if (margin_px < 0 || min_row_disparities < 1) {
        return fail(why, "row_range margin_px must be >= 0 and min_row_disparities >= 1");
    }
    return true;
}

void RowDisparityRange::fill(int height, int num_disparities, std::vector<int>* out) const
{
    out->assign(static_cast<size_t>(std::max(height, 0)), num_disparities);
    if (!enabled) {
        return;
    }
    const double cy = cy_px < 0.0 ? 0.5 * (height - 1) : cy_px;
    const double drop_m = camera_height_m - max_height_m;
    const double c = std::cos(tilt_rad);
    const double s = std::sin(tilt_rad);
    int previous = 1;
    for (int v = 0; v < height; ++v) {
        const double plane_disparity = baseline_m / drop_m * ((v - cy) * c + focal_px * s);
        int limit = min_row_disparities;
        if (plane_disparity > 0.0) {
            limit = std::max(limit, static_cast<int>(std::ceil(plane_disparity)) + margin_px + 1);
        }
        limit = std::clamp(limit, previous, num_disparities);
        (*out)[static_cast<size_t>(v)] = limit;
        previous = limit;
    }
}

bool StereoParams::valid(std::string* why) const
{
    if (num_disparities < 2 || num_disparities > kMaxDisparities) {
        return fail(why, "num_disparities must be 2..256");
    }
    if (!census.valid(why)) {
        return false;
    }
    if (box_width < 1 || box_width > kMaxBoxSide || box_width % 2 == 0 || box_height < 1 || box_height > kMaxBoxSide ||
        box_height % 2 == 0) {
        return fail(why, "box_width and box_height must be odd and 1..15");
    }
    if (p1 < 0 || p2 < p1 || p2 > 255) {
        return fail(why, "SGM penalties need 0 <= p1 <= p2 <= 255");
    }
    if (uniqueness_percent < 0 || uniqueness_percent > 99) {
        return fail(why, "uniqueness_percent must be 0..99");
    }
    if (lr_max_diff_px < 0) {
        return fail(why, "lr_max_diff_px must be >= 0");
    }
    if (speckle_window_px < 0) {
        return fail(why, "speckle_window_px must be >= 0 (0: no speckle filter)");
    }
    if (!(speckle_range_px > 0.0 && speckle_range_px <= 64.0)) {
        return fail(why, "speckle_range_px must be in (0, 64]");
    }
    if (half_resolution && num_disparities < 4) {
        return fail(why, "half_resolution needs num_disparities >= 4");
    }
    if (row_range.enabled && !row_range.valid(why)) {
        return false;
    }
    return true;
}

StereoMatcher::StereoMatcher() = default;
StereoMatcher::~StereoMatcher() = default;

const char* StereoMatcher::simd_target()
{
    return stereo_simd::target_name();
}

bool StereoMatcher::configure(const StereoParams& params, int width, int height, std::string* why)
{
    if (!params.valid(why)) {
        return false;
    }
    const int ww = params.half_resolution ? width / 2 : width;
    const int wh = params.half_resolution ? height / 2 : height;
    const int wd = params.half_resolution ? (params.num_disparities + 1) / 2 : params.num_disparities;
    if (ww < kMinWorkSide || wh < kMinWorkSide) {
        return fail(why, "image of " + std::to_string(width) + "x" + std::to_string(height) + " is too small to match");
    }
    if (wd >= ww) {
        return fail(why, "num_disparities must be below the image width");
    }
    params_ = params;
    width_ = width;
    height_ = height;
    work_width_ = ww;
    work_height_ = wh;
    work_disp_ = wd;
    slot_ = static_cast<int>(round_up(static_cast<size_t>(wd), stereo_simd::kSlotAlign));

    RowDisparityRange rr = params.row_range;
    if (params.half_resolution) {
        rr.focal_px *= 0.5;
        rr.cy_px = rr.cy_px < 0.0 ? -1.0 : rr.cy_px * 0.5;
        rr.margin_px = (rr.margin_px + 1) / 2;
        rr.min_row_disparities = std::max(1, (rr.min_row_disparities + 1) / 2);
    }
    rr.fill(wh, wd, &row_disp_);

    grey_left_.create(height, width, CV_8UC1);
    grey_right_.create(height, width, CV_8UC1);
    if (params.half_resolution) {
        half_left_.create(wh, ww, CV_8UC1);
        half_right_.create(wh, ww, CV_8UC1);
        work_disp16_.create(wh, ww, CV_16SC1);
        work_valid_.create(wh, ww, CV_8UC1);
    }
    disparity_.create(height, width, CV_16SC1);
    valid_.create(height, width, CV_8UC1);
    if (params.speckle_window_px > 0) {
        // cv::filterSpeckles needs 9 bytes per pixel (labels, wavefront, region types).
        speckle_buf_.create(1, ww * wh * 9, CV_8UC1);
    }
    disparity_.setTo(-16);
    valid_.setTo(0);
    const int rx = params.census.window_width / 2;
    const int ry = params.census.window_height / 2;
    padded_.create(wh + 2 * ry, static_cast<int>(round_up(static_cast<size_t>(ww), 64)) + 2 * rx + 64, CV_8UC1);
    padded_.setTo(0);

    auto b = std::make_unique<Buffers>();
    const size_t W = static_cast<size_t>(ww);
    const size_t H = static_cast<size_t>(wh);
    const size_t slot = static_cast<size_t>(slot_);
    const size_t planes = static_cast<size_t>(params.census.planes());
    const size_t pslot = slot + stereo_simd::kPathPad;
    b->plane_stride = round_up(W, 64);
    b->plane_size = b->plane_stride * H;
    b->rev_stride = round_up(W + slot + 64, 64);
    b->rev_size = b->rev_stride * H;
    b->left_planes = aligned_bytes(planes * b->plane_size, 0);
    b->right_planes = aligned_bytes(planes * b->plane_size, 0);
    b->right_rev = aligned_bytes(planes * b->rev_size, 0);
    if (params.aggregation == StereoAggregation::Box) {
        b->cost_ring = aligned_bytes(static_cast<size_t>(params.box_height) * W * slot, 255);
        b->column_sums = aligned_bytes(W * slot * sizeof(uint16_t), 0);
    } else {
        b->volume = aligned_bytes(H * W * slot, 0);
        b->path_rows = aligned_bytes(size_t {3} * 2 * (W + 2) * pslot + stereo_simd::kPathPad, 255);
        b->path_mins = aligned_bytes(size_t {3} * 2 * (W + 2), 0);
        b->line = aligned_bytes(3 * pslot, 255);
    }
    b->sums = aligned_bytes(W * slot * sizeof(uint16_t), 255);
    b->right_best = aligned_bytes((W + slot + 64) * sizeof(uint16_t), 255);
    b->right_disp = aligned_bytes((W + slot + 64) * sizeof(uint16_t), 255);
    b->row_min = aligned_bytes(W * sizeof(uint16_t), 255);
    b->row_best = aligned_bytes(W * sizeof(uint16_t), 0);
    const bool ok = b->left_planes && b->right_planes && b->right_rev && b->sums && b->right_best && b->right_disp &&
        b->row_min && b->row_best &&
        (params.aggregation == StereoAggregation::Box ? b->cost_ring && b->column_sums
                                                      : b->volume && b->path_rows && b->path_mins && b->line);
    if (!ok) {
        buffers_.reset();
        return fail(why, "out of memory for the stereo buffers");
    }
    buffers_ = std::move(b);
    return true;
}

namespace {

// 2x2 box average of a Grey8 image into `out` (of half the size, rounded down).
void halve(const cv::Mat& in, cv::Mat& out)
{
    for (int y = 0; y < out.rows; ++y) {
        const uint8_t* a = in.ptr<uint8_t>(2 * y);
        const uint8_t* b = in.ptr<uint8_t>(2 * y + 1);
        uint8_t* o = out.ptr<uint8_t>(y);
        for (std::ptrdiff_t x = 0; x < out.cols; ++x) {
            o[x] = static_cast<uint8_t>((a[2 * x] + a[2 * x + 1] + b[2 * x] + b[2 * x + 1] + 2) / 4);
        }
    }
}

// Copies a w x h Grey8 image into `padded` with rx columns / ry rows of replicated border around it
// (and replicated columns out to the padded width, which the SIMD census reads past the right edge).
void pad_replicate(const uint8_t* src, size_t stride, int w, int h, int rx, int ry, cv::Mat& padded)
{
    for (int py = 0; py < padded.rows; ++py) {
        const int sy = std::clamp(py - ry, 0, h - 1);
        const uint8_t* s = src + static_cast<size_t>(sy) * stride;
        uint8_t* p = padded.ptr<uint8_t>(py);
        std::memset(p, s[0], static_cast<size_t>(rx));
        std::memcpy(p + rx, s, static_cast<size_t>(w));
        std::memset(p + rx + w, s[w - 1], static_cast<size_t>(padded.cols - rx - w));
    }
}

} // namespace

bool StereoMatcher::compute(const ImageView& left, const ImageView& right, std::string* why)
{
    if (!buffers_) {
        return fail(why, "stereo matcher is not configured");
    }
    for (const ImageView* v : {&left, &right}) {
        if (v->empty() || v->width != width_ || v->height != height_) {
            return fail(why,
                std::string(v == &left ? "left" : "right") + " image is not " + std::to_string(width_) + "x" +
                    std::to_string(height_));
        }
        if (v->format != PixelFormat::Grey8 && v->format != PixelFormat::Bgr8) {
            return fail(why,
                std::string(v == &left ? "left" : "right") + " image must be Grey8 or Bgr8, not " +
                    std::string(to_string(v->format)));
        }
    }
    const uint8_t* lp = left.data;
    const uint8_t* rp = right.data;
    int ls = left.stride_bytes;
    int rs = right.stride_bytes;
    if (left.format != PixelFormat::Grey8) {
        to_grey(left, grey_left_);
        lp = grey_left_.data;
        ls = static_cast<int>(grey_left_.step);
    }
    if (right.format != PixelFormat::Grey8) {
        to_grey(right, grey_right_);
        rp = grey_right_.data;
        rs = static_cast<int>(grey_right_.step);
    }
    if (params_.half_resolution) {
        const cv::Mat lm(height_, width_, CV_8UC1, const_cast<uint8_t*>(lp), static_cast<size_t>(ls));
        const cv::Mat rm(height_, width_, CV_8UC1, const_cast<uint8_t*>(rp), static_cast<size_t>(rs));
        halve(lm, half_left_);
        halve(rm, half_right_);
        match(half_left_.data, static_cast<int>(half_left_.step), half_right_.data, static_cast<int>(half_right_.step));
        for (int y = 0; y < height_; ++y) {
            const int sy = std::min(y / 2, work_height_ - 1);
            const int16_t* sd = work_disp16_.ptr<int16_t>(sy);
            const uint8_t* sv = work_valid_.ptr<uint8_t>(sy);
            int16_t* od = disparity_.ptr<int16_t>(y);
            uint8_t* ov = valid_.ptr<uint8_t>(y);
            for (int x = 0; x < width_; ++x) {
                const int sx = std::min(x / 2, work_width_ - 1);
                od[x] = sv[sx] != 0 ? static_cast<int16_t>(sd[sx] * 2) : static_cast<int16_t>(-16);
                ov[x] = sv[sx];
            }
        }
        return true;
    }
    return match(lp, ls, rp, rs);
}

bool StereoMatcher::match(const uint8_t* left, int left_stride, const uint8_t* right, int right_stride)
{
    Buffers& b = *buffers_;
    const int w = work_width_;
    const int h = work_height_;
    const int rx = params_.census.window_width / 2;
    const int ry = params_.census.window_height / 2;
    const int planes = params_.census.planes();
    pad_replicate(left, static_cast<size_t>(left_stride), w, h, rx, ry, padded_);
    stereo_simd::census_planes(padded_.data, padded_.step, w, h, params_.census.window_width,
        params_.census.window_height, b.left_planes.get(), b.plane_stride, b.plane_size);
    pad_replicate(right, static_cast<size_t>(right_stride), w, h, rx, ry, padded_);
    stereo_simd::census_planes(padded_.data, padded_.step, w, h, params_.census.window_width,
        params_.census.window_height, b.right_planes.get(), b.plane_stride, b.plane_size);
    for (int p = 0; p < planes; ++p) {
        for (int y = 0; y < h; ++y) {
            const uint8_t* s =
                b.right_planes.get() + static_cast<size_t>(p) * b.plane_size + static_cast<size_t>(y) * b.plane_stride;
            uint8_t* r =
                b.right_rev.get() + static_cast<size_t>(p) * b.rev_size + static_cast<size_t>(y) * b.rev_stride;
            std::reverse_copy(s, s + w, r);
        }
    }
    cv::Mat& out_disp = params_.half_resolution ? work_disp16_ : disparity_;
    cv::Mat& out_valid = params_.half_resolution ? work_valid_ : valid_;
    stereo_simd::MatchJob job;
    job.width = w;
    job.height = h;
    job.slot = slot_;
    job.row_disp = row_disp_.data();
    job.planes = planes;
    job.left_planes = b.left_planes.get();
    job.left_stride = b.plane_stride;
    job.left_plane_size = b.plane_size;
    job.right_rev = b.right_rev.get();
    job.right_stride = b.rev_stride;
    job.right_plane_size = b.rev_size;
    job.aggregation = params_.aggregation == StereoAggregation::Box ? 0
        : params_.aggregation == StereoAggregation::Sgm4            ? 1
                                                                    : 2;
    job.p1 = static_cast<uint8_t>(params_.p1);
    job.p2 = static_cast<uint8_t>(params_.p2);
    job.volume = b.volume.get();
    job.path_rows = b.path_rows.get();
    job.path_mins = b.path_mins.get();
    job.line = b.line.get();
    job.box_width = params_.box_width;
    job.box_height = params_.box_height;
    job.cost_ring = b.cost_ring.get();
    job.column_sums = reinterpret_cast<uint16_t*>(b.column_sums.get());
    job.sums = b.sums.get();
    job.right_best = b.right_best.get();
    job.right_disp = b.right_disp.get();
    job.row_min = b.row_min.get();
    job.row_best = reinterpret_cast<uint16_t*>(b.row_best.get());
    job.subpixel = static_cast<int>(params_.subpixel);
    job.uniqueness_percent = params_.uniqueness_percent;
    job.lr_check = params_.lr_check;
    job.lr_max_diff = params_.lr_max_diff_px;
    job.disparity = out_disp.ptr<int16_t>(0);
    job.disparity_stride = out_disp.step1();
    job.valid = out_valid.ptr<uint8_t>(0);
    job.valid_stride = out_valid.step;
    stereo_simd::match(job);
    if (params_.speckle_window_px > 0) {
        const int range_q4 = std::max(1, static_cast<int>(std::lround(params_.speckle_range_px * 16.0)));
        cv::filterSpeckles(out_disp, -16, params_.speckle_window_px, range_q4, speckle_buf_);
        for (int y = 0; y < h; ++y) {
            const int16_t* dr = out_disp.ptr<int16_t>(y);
            uint8_t* vr = out_valid.ptr<uint8_t>(y);
            for (int x = 0; x < w; ++x) {
                vr[x] = dr[x] < 0 ? 0 : vr[x];
            }
        }
    }
    searched_cells_ = 0;
    for (int d : row_disp_) {
        searched_cells_ += static_cast<int64_t>(d) * w;
    }
    return true;
}

} // namespace ocellus
