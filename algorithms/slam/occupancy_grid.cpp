#include "slam/occupancy_grid.h"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <cstdlib>

namespace ocellus::slam {

namespace {
constexpr int kMaxCells = 8192; // per side
constexpr uint8_t kPgmOccupied = 0;
constexpr uint8_t kPgmFree = 254;
constexpr uint8_t kPgmUnknown = 205;

bool fail(std::string* why, const std::string& m)
{
    if (why != nullptr) {
        *why = m;
    }
    return false;
}
} // namespace

bool OccupancyGridParams::valid(std::string* why) const
{
    if (!(resolution_m > 0.0) || !std::isfinite(resolution_m)) {
        return fail(why, "grid resolution must be > 0");
    }
    if (!(size_x_m >= resolution_m) || !(size_y_m >= resolution_m)) {
        return fail(why, "grid size must be at least one cell");
    }
    if (size_x_m / resolution_m > kMaxCells || size_y_m / resolution_m > kMaxCells) {
        return fail(why, "grid of more than " + std::to_string(kMaxCells) + " cells a side");
    }
    if (!std::isfinite(origin_x_m) || !std::isfinite(origin_y_m)) {
        return fail(why, "grid origin must be finite");
    }
    if (!(log_odds_hit > 0.0f) || !(log_odds_miss < 0.0f) || !(log_odds_min < 0.0f) || !(log_odds_max > 0.0f)) {
        return fail(why, "grid log-odds: hit and max > 0, miss and min < 0");
    }
    if (!(free_thresh > 0.0) || !(free_thresh < occupied_thresh) || !(occupied_thresh < 1.0)) {
        return fail(why, "grid thresholds: 0 < free_thresh < occupied_thresh < 1");
    }
    return true;
}

bool OccupancyGrid::configure(const OccupancyGridParams& params, std::string* why)
{
    if (!params.valid(why)) {
        return false;
    }
    params_ = params;
    width_ = static_cast<int>(std::ceil(params.size_x_m / params.resolution_m - 1e-9));
    height_ = static_cast<int>(std::ceil(params.size_y_m / params.resolution_m - 1e-9));
    cells_.assign(static_cast<std::size_t>(width_) * static_cast<std::size_t>(height_), 0.0f);
    return true;
}

void OccupancyGrid::clear()
{
    std::fill(cells_.begin(), cells_.end(), 0.0f);
}

bool OccupancyGrid::cell_of(double x_m, double y_m, int* ix, int* iy) const
{
    const double fx = std::floor((x_m - params_.origin_x_m) / params_.resolution_m);
    const double fy = std::floor((y_m - params_.origin_y_m) / params_.resolution_m);
    if (!(fx >= 0.0) || !(fy >= 0.0) || fx >= width_ || fy >= height_) {
        return false;
    }
    *ix = static_cast<int>(fx);
    *iy = static_cast<int>(fy);
    return true;
}

void OccupancyGrid::add(int ix, int iy, float delta)
{
    if (ix < 0 || iy < 0 || ix >= width_ || iy >= height_) {
        return;
    }
    float& c = cells_[static_cast<std::size_t>(iy) * static_cast<std::size_t>(width_) + static_cast<std::size_t>(ix)];
    c = std::clamp(c + delta, params_.log_odds_min, params_.log_odds_max);
}

void OccupancyGrid::integrate_ray(double x0_m, double y0_m, double x1_m, double y1_m, bool hit)
{
    if (width_ == 0 || !std::isfinite(x0_m) || !std::isfinite(y0_m) || !std::isfinite(x1_m) || !std::isfinite(y1_m)) {
        return;
    }
    // Cell coordinates, possibly outside the grid (Bresenham runs on them; add() skips what is outside).
    const auto cx = [&](double x) {
        return static_cast<int64_t>(std::floor((x - params_.origin_x_m) / params_.resolution_m));
    };
    const auto cy = [&](double y) {
        return static_cast<int64_t>(std::floor((y - params_.origin_y_m) / params_.resolution_m));
    };
    int64_t x = cx(x0_m);
    int64_t y = cy(y0_m);
    const int64_t xe = cx(x1_m);
    const int64_t ye = cy(y1_m);
    const int64_t dx = std::llabs(xe - x);
    const int64_t dy = -std::llabs(ye - y);
    const int64_t sx = x < xe ? 1 : -1;
    const int64_t sy = y < ye ? 1 : -1;
    int64_t err = dx + dy;
    while (x != xe || y != ye) {
        if (x >= 0 && y >= 0 && x < width_ && y < height_) {
            add(static_cast<int>(x), static_cast<int>(y), params_.log_odds_miss);
        }
        const int64_t e2 = 2 * err;
        if (e2 >= dy) {
            err += dy;
            x += sx;
        }
        if (e2 <= dx) {
            err += dx;
            y += sy;
        }
    }
    if (hit && xe >= 0 && ye >= 0 && xe < width_ && ye < height_) {
        add(static_cast<int>(xe), static_cast<int>(ye), params_.log_odds_hit);
    }
}

double OccupancyGrid::probability(int ix, int iy) const
{
    return 1.0 - 1.0 / (1.0 + std::exp(static_cast<double>(log_odds(ix, iy))));
}

float OccupancyGrid::occupied_log_odds() const
{
    return static_cast<float>(std::log(params_.occupied_thresh / (1.0 - params_.occupied_thresh)));
}

float OccupancyGrid::free_log_odds() const
{
    return static_cast<float>(std::log(params_.free_thresh / (1.0 - params_.free_thresh)));
}

int OccupancyGrid::occupied_cells() const
{
    int n = 0;
    for (int iy = 0; iy < height_; ++iy) {
        for (int ix = 0; ix < width_; ++ix) {
            n += probability(ix, iy) > params_.occupied_thresh ? 1 : 0;
        }
    }
    return n;
}

int OccupancyGrid::free_cells() const
{
    int n = 0;
    for (int iy = 0; iy < height_; ++iy) {
        for (int ix = 0; ix < width_; ++ix) {
            n += probability(ix, iy) < params_.free_thresh ? 1 : 0;
        }
    }
    return n;
}

std::string OccupancyGrid::pgm() const
{
    std::string out = "P5\n" + std::to_string(width_) + " " + std::to_string(height_) + "\n255\n";
    const std::size_t header = out.size();
    out.resize(header + static_cast<std::size_t>(width_) * static_cast<std::size_t>(height_));
    std::size_t i = header;
    for (int row = 0; row < height_; ++row) {
        const int iy = height_ - 1 - row;
        for (int ix = 0; ix < width_; ++ix) {
            const double p = probability(ix, iy);
            const uint8_t v = p > params_.occupied_thresh ? kPgmOccupied
                : p < params_.free_thresh                 ? kPgmFree
                                                          : kPgmUnknown;
            out[i++] = static_cast<char>(v);
        }
    }
    return out;
}

std::string OccupancyGrid::yaml(const std::string& image_name) const
{
    char text[512];
    std::snprintf(text, sizeof text,
        "image: %s\nresolution: %.6f\norigin: [%.6f, %.6f, 0.0]\nnegate: 0\noccupied_thresh: %.3f\nfree_thresh: "
        "%.3f\n",
        image_name.c_str(), params_.resolution_m, params_.origin_x_m, params_.origin_y_m, params_.occupied_thresh,
        params_.free_thresh);
    return text;
}

} // namespace ocellus::slam
