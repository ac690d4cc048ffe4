// v-disparity floor fit, floor removal and obstacle blobs; see obstacles.h for the method and its limits.

#include "agv/obstacles.h"

#include <algorithm>
#include <cmath>
#include <random>

namespace ocellus::agv {

namespace {

constexpr double kSubpixel = 16.0; // OpenCV's fixed-point disparity scale
constexpr double kNearPercentile = 0.05;
constexpr double kTopPercentile = 0.95;
constexpr double kSidePercentile = 0.02;

bool fail(std::string* why, const char* msg)
{
    if (why) {
        *why = msg;
    }
    return false;
}

bool check_inputs(const StereoCamera& cam, const cv::Mat& disparity_q4, const cv::Mat& valid)
{
    return disparity_q4.type() == CV_16SC1 && valid.type() == CV_8UC1 && disparity_q4.cols == cam.width_px
        && disparity_q4.rows == cam.height_px && valid.size() == disparity_q4.size();
}

// Value at fraction q of the first n entries of v (partially reorders them).
float percentile(std::vector<float>& v, int n, double q)
{
    const int k = std::clamp(static_cast<int>(std::lround(q * (n - 1))), 0, n - 1);
    std::nth_element(v.begin(), v.begin() + k, v.begin() + n);
    return v[static_cast<std::size_t>(k)];
}

} // namespace

bool FloorParams::valid(std::string* why) const
{
    if (max_disparity_px < 8 || max_disparity_px > 1024) {
        return fail(why, "floor max_disparity_px must be within 8..1024");
    }
    if (min_cell_count < 1 || ransac_iterations < 1 || min_inlier_pixels < 0) {
        return fail(why, "floor min_cell_count and ransac_iterations must be positive, min_inlier_pixels >= 0");
    }
    if (!(inlier_tolerance_px > 0.0)) {
        return fail(why, "floor inlier_tolerance_px must be positive");
    }
    if (!(slope_tolerance > 0.0 && slope_tolerance < 1.0)) {
        return fail(why, "floor slope_tolerance must be within (0, 1)");
    }
    return true;
}

FloorFit calibrated_floor(const StereoCamera& cam)
{
    FloorFit f;
    const double k = cam.baseline_m / cam.height_m;
    f.slope_px_per_row = k * std::cos(cam.tilt_rad);
    f.offset_px = k * (cam.f_px * std::sin(cam.tilt_rad) - cam.cy_px * std::cos(cam.tilt_rad));
    return f;
}

bool FloorEstimator::configure(const StereoCamera& cam, const FloorParams& params, std::string* why)
{
    if (!cam.valid(why) || !params.valid(why)) {
        return false;
    }
    cam_ = cam;
    p_ = params;
    hist_.create(cam.height_px, params.max_disparity_px + 1, CV_32SC1);
    cells_.clear();
    cells_.reserve(static_cast<std::size_t>(cam.height_px) * static_cast<std::size_t>(params.max_disparity_px + 1));
    cumulative_.assign(cells_.capacity(), 0);
    return true;
}

FloorFit FloorEstimator::fit(const cv::Mat& disparity_q4, const cv::Mat& valid)
{
    const FloorFit prior = calibrated_floor(cam_);
    if (!check_inputs(cam_, disparity_q4, valid)) {
        return prior;
    }
    for (int v = 0; v < hist_.rows; ++v) {
        std::fill_n(hist_.ptr<int>(v), hist_.cols, 0); // Mat::setTo allocates a buffer per call
    }
    for (int v = 0; v < disparity_q4.rows; ++v) {
        const int16_t* d = disparity_q4.ptr<int16_t>(v);
        const uint8_t* ok = valid.ptr<uint8_t>(v);
        int* h = hist_.ptr<int>(v);
        for (int u = 0; u < disparity_q4.cols; ++u) {
            if (ok[u] && d[u] > 0) {
                const int bin = (d[u] + 8) >> 4;
                if (bin <= p_.max_disparity_px) {
                    ++h[bin];
                }
            }
        }
    }
    cells_.clear();
    for (int v = 0; v < hist_.rows; ++v) {
        const int* h = hist_.ptr<int>(v);
        for (int d = 1; d < hist_.cols; ++d) {
            if (h[d] >= p_.min_cell_count) {
                cells_.push_back({v, d, h[d]});
            }
        }
    }
    if (cells_.size() < 2) {
        return prior;
    }
    // Cells are drawn in proportion to their pixel counts: the floor's cells are full, noise is sparse.
    long total = 0;
    for (std::size_t i = 0; i < cells_.size(); ++i) {
        total += cells_[i].count;
        cumulative_[i] = total;
    }
    std::mt19937 rng(p_.seed);
    std::uniform_int_distribution<long> pick_pixel(0, total - 1);
    auto pick = [&](std::mt19937& g) {
        const long x = pick_pixel(g);
        const auto end = cumulative_.begin() + static_cast<std::ptrdiff_t>(cells_.size());
        return static_cast<std::size_t>(std::upper_bound(cumulative_.begin(), end, x) - cumulative_.begin());
    };
    const double slope_lo = prior.slope_px_per_row * (1.0 - p_.slope_tolerance);
    const double slope_hi = prior.slope_px_per_row * (1.0 + p_.slope_tolerance);
    long best_score = -1;
    double best_a = 0.0;
    double best_b = 0.0;
    auto score_of = [&](double a, double b) {
        long s = 0;
        for (const Cell& c : cells_) {
            if (std::abs(a * c.row + b - c.disparity) <= p_.inlier_tolerance_px) {
                s += c.count;
            }
        }
        return s;
    };
    for (int it = 0; it < p_.ransac_iterations; ++it) {
        const Cell& c1 = cells_[pick(rng)];
        const Cell& c2 = cells_[pick(rng)];
        if (c1.row == c2.row) {
            continue;
        }
        const double a = static_cast<double>(c2.disparity - c1.disparity) / (c2.row - c1.row);
        if (a < slope_lo || a > slope_hi) {
            continue;
        }
        const double b = c1.disparity - a * c1.row;
        const long s = score_of(a, b);
        if (s > best_score) {
            best_score = s;
            best_a = a;
            best_b = b;
        }
    }
    if (best_score < p_.min_inlier_pixels) {
        FloorFit f = prior;
        f.inlier_pixels = static_cast<int>(std::max(0L, best_score));
        return f;
    }
    // Weighted least squares over the inliers of the best hypothesis, twice.
    for (int pass = 0; pass < 2; ++pass) {
        double sw = 0.0;
        double sx = 0.0;
        double sy = 0.0;
        double sxx = 0.0;
        double sxy = 0.0;
        for (const Cell& c : cells_) {
            if (std::abs(best_a * c.row + best_b - c.disparity) <= p_.inlier_tolerance_px) {
                const double w = c.count;
                sw += w;
                sx += w * c.row;
                sy += w * c.disparity;
                sxx += w * c.row * c.row;
                sxy += w * c.row * c.disparity;
            }
        }
        const double den = sw * sxx - sx * sx;
        if (sw <= 0.0 || std::abs(den) < 1e-9) {
            break;
        }
        best_a = (sw * sxy - sx * sy) / den;
        best_b = (sy - best_a * sx) / sw;
    }
    FloorFit f;
    f.fitted = true;
    f.slope_px_per_row = best_a;
    f.offset_px = best_b;
    f.inlier_pixels = static_cast<int>(score_of(best_a, best_b));
    return f;
}

bool ObstacleParams::valid(std::string* why) const
{
    if (grid_step_px < 1 || grid_step_px > 8) {
        return fail(why, "obstacles grid_step_px must be within 1..8");
    }
    if (floor_tolerance_px < 0.0 || floor_tolerance_rel < 0.0 || connect_tolerance_px < 0.0
        || connect_tolerance_rel < 0.0) {
        return fail(why, "obstacles tolerances must not be negative");
    }
    if (!(min_disparity_px > 0.0) || !(max_depth_m > 0.0)) {
        return fail(why, "obstacles min_disparity_px and max_depth_m must be positive");
    }
    if (min_area_cells < 1 || max_obstacles < 1) {
        return fail(why, "obstacles min_area_cells and max_obstacles must be positive");
    }
    if (min_height_m < 0.0 || min_cell_height_m < 0.0) {
        return fail(why, "obstacles min_height_m and min_cell_height_m must not be negative");
    }
    return true;
}

bool ObstacleDetector::configure(const StereoCamera& cam, const FloorParams& floor, const ObstacleParams& params,
    std::string* why)
{
    if (!params.valid(why) || !floor_.configure(cam, floor, why)) {
        return false;
    }
    cam_ = cam;
    p_ = params;
    gcols_ = cam.width_px / params.grid_step_px;
    grows_ = cam.height_px / params.grid_step_px;
    const auto n = static_cast<std::size_t>(gcols_) * static_cast<std::size_t>(grows_);
    d_.assign(n, 0.0F);
    p_vehicle_.assign(n, cv::Vec3f());
    label_.assign(n, -1);
    queue_.assign(n, 0);
    scratch_.assign(n, 0.0F);
    obstacles_.clear();
    obstacles_.reserve(static_cast<std::size_t>(params.max_obstacles));
    return true;
}

cv::Point ObstacleDetector::cell_pixel(int cell) const
{
    const int half = p_.grid_step_px / 2;
    return {(cell % gcols_) * p_.grid_step_px + half, (cell / gcols_) * p_.grid_step_px + half};
}

std::span<const Obstacle> ObstacleDetector::process(const cv::Mat& disparity_q4, const cv::Mat& valid)
{
    obstacles_.clear();
    if (!check_inputs(cam_, disparity_q4, valid)) {
        floor_fit_ = calibrated_floor(cam_);
        return {};
    }
    floor_fit_ = floor_.fit(disparity_q4, valid);
    const double min_disp = std::max(p_.min_disparity_px, cam_.disparity_px(p_.max_depth_m));
    // 1. Decimated grid of non-floor cells with their 3D points.
    for (int gy = 0; gy < grows_; ++gy) {
        for (int gx = 0; gx < gcols_; ++gx) {
            const int i = gy * gcols_ + gx;
            const cv::Point px = cell_pixel(i);
            d_[static_cast<std::size_t>(i)] = 0.0F;
            label_[static_cast<std::size_t>(i)] = -1;
            if (!valid.at<uint8_t>(px) || disparity_q4.at<int16_t>(px) <= 0) {
                continue;
            }
            const double d = disparity_q4.at<int16_t>(px) / kSubpixel;
            if (d < min_disp) {
                continue;
            }
            const double df = floor_fit_.disparity_px(px.y);
            if (df > 0.0 && std::abs(d - df) <= p_.floor_tolerance_px + p_.floor_tolerance_rel * df) {
                continue;
            }
            const cv::Vec3d pv = cam_.cam_to_vehicle(cam_.pixel_to_cam(px.x, px.y, d));
            if (pv[2] < p_.min_cell_height_m) {
                continue;
            }
            d_[static_cast<std::size_t>(i)] = static_cast<float>(d);
            p_vehicle_[static_cast<std::size_t>(i)] = cv::Vec3f(pv);
        }
    }
    // 2. 4-connected blobs of similar disparity (breadth first, in place in queue_).
    int used = 0;
    const int n = gcols_ * grows_;
    for (int seed = 0; seed < n; ++seed) {
        if (d_[static_cast<std::size_t>(seed)] <= 0.0F || label_[static_cast<std::size_t>(seed)] >= 0) {
            continue;
        }
        const int label = static_cast<int>(obstacles_.size());
        const int start = used;
        int head = used;
        queue_[static_cast<std::size_t>(used++)] = seed;
        label_[static_cast<std::size_t>(seed)] = label;
        while (head < used) {
            const int c = queue_[static_cast<std::size_t>(head++)];
            const float dc = d_[static_cast<std::size_t>(c)];
            const int cx = c % gcols_;
            const int cy = c / gcols_;
            const int nb[4] = {cx > 0 ? c - 1 : -1, cx + 1 < gcols_ ? c + 1 : -1, cy > 0 ? c - gcols_ : -1,
                cy + 1 < grows_ ? c + gcols_ : -1};
            for (int k : nb) {
                if (k < 0 || label_[static_cast<std::size_t>(k)] >= 0) {
                    continue;
                }
                const float dk = d_[static_cast<std::size_t>(k)];
                if (dk <= 0.0F
                    || std::abs(dk - dc) > p_.connect_tolerance_px + p_.connect_tolerance_rel * std::max(dk, dc)) {
                    continue;
                }
                label_[static_cast<std::size_t>(k)] = label;
                queue_[static_cast<std::size_t>(used++)] = k;
            }
        }
        const int area = used - start;
        bool keep = area >= p_.min_area_cells && static_cast<int>(obstacles_.size()) < p_.max_obstacles;
        Obstacle ob;
        if (keep) {
            // Robust statistics of the blob from its cells.
            auto collect = [&](auto value) {
                for (int j = 0; j < area; ++j) {
                    scratch_[static_cast<std::size_t>(j)] =
                        value(queue_[static_cast<std::size_t>(start) + static_cast<std::size_t>(j)]);
                }
            };
            collect([&](int c) { return p_vehicle_[static_cast<std::size_t>(c)][2]; });
            ob.height_m = percentile(scratch_, area, kTopPercentile);
            keep = ob.height_m >= p_.min_height_m;
            if (keep) {
                collect([&](int c) { return d_[static_cast<std::size_t>(c)]; });
                ob.disparity_px = percentile(scratch_, area, 0.5);
                ob.depth_m = cam_.depth_m(ob.disparity_px);
                collect([&](int c) { return p_vehicle_[static_cast<std::size_t>(c)][0]; });
                ob.nearest_x_m = percentile(scratch_, area, kNearPercentile);
                collect([&](int c) { return p_vehicle_[static_cast<std::size_t>(c)][1]; });
                ob.min_y_m = percentile(scratch_, area, kSidePercentile);
                ob.max_y_m = percentile(scratch_, area, 1.0 - kSidePercentile);
                int x0 = gcols_;
                int y0 = grows_;
                int x1 = -1;
                int y1 = -1;
                for (int j = 0; j < area; ++j) {
                    const int c = queue_[static_cast<std::size_t>(start) + static_cast<std::size_t>(j)];
                    x0 = std::min(x0, c % gcols_);
                    x1 = std::max(x1, c % gcols_);
                    y0 = std::min(y0, c / gcols_);
                    y1 = std::max(y1, c / gcols_);
                }
                const int s = p_.grid_step_px;
                ob.bbox_px = cv::Rect(x0 * s, y0 * s, (x1 - x0 + 1) * s, (y1 - y0 + 1) * s);
                ob.area_cells = area;
                ob.first_cell = start;
            }
        }
        if (keep) {
            obstacles_.push_back(ob);
        } else {
            // Drop the blob's cells from the list; their labels stay, so they are not visited again, but
            // they name a label no obstacle has.
            used = start;
        }
    }
    used_cells_ = used;
    return obstacles_;
}

} // namespace ocellus::agv
