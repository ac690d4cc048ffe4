#include "core/frame_stats.h"

#include <algorithm>
#include <cmath>

namespace ocellus {

namespace {
constexpr int kMaxLevel = 255;
constexpr int kMinTilePx = 4;
constexpr int kMaxTilePx = 512;
} // namespace

bool FrameStatsParams::valid(std::string* why) const
{
    if (dark_level < 0 || dark_level > kMaxLevel || bright_level < 0 || bright_level > kMaxLevel) {
        *why = "dark_level and bright_level must lie in 0..255";
        return false;
    }
    if (dark_level >= bright_level) {
        *why = "dark_level must be below bright_level";
        return false;
    }
    return true;
}

bool FrameStats::configure(const FrameStatsParams& params, std::string* why)
{
    if (!params.valid(why)) {
        return false;
    }
    params_ = params;
    return true;
}

FrameStatsResult FrameStats::process(const ImageView& image)
{
    FrameStatsResult r;
    r.t_ns = image.t_ns;
    if (image.empty()) {
        return r;
    }
    to_grey(image, grey_);
    const double pixels = static_cast<double>(grey_.total());
    int64_t level_sum = 0;
    int dark = 0;
    int bright = 0;
    for (int y = 0; y < grey_.rows; ++y) {
        const uint8_t* row = grey_.ptr<uint8_t>(y);
        for (int x = 0; x < grey_.cols; ++x) {
            level_sum += row[x];
            dark += row[x] <= params_.dark_level;
            bright += row[x] >= params_.bright_level;
        }
    }
    r.mean_level = static_cast<double>(level_sum) / pixels;
    r.dark_fraction = dark / pixels;
    r.bright_fraction = bright / pixels;
    // Variance of the 4-neighbour Laplacian over the interior pixels.
    double sum = 0.0;
    double sum_sq = 0.0;
    for (int y = 1; y + 1 < grey_.rows; ++y) {
        const uint8_t* up = grey_.ptr<uint8_t>(y - 1);
        const uint8_t* row = grey_.ptr<uint8_t>(y);
        const uint8_t* down = grey_.ptr<uint8_t>(y + 1);
        for (int x = 1; x + 1 < grey_.cols; ++x) {
            const int lap = up[x] + down[x] + row[x - 1] + row[x + 1] - 4 * row[x];
            sum += lap;
            sum_sq += static_cast<double>(lap) * lap;
        }
    }
    const double n = static_cast<double>(grey_.rows - 2) * static_cast<double>(grey_.cols - 2);
    if (n > 0) {
        const double mean = sum / n;
        r.focus = sum_sq / n - mean * mean;
    }
    return r;
}

bool TextureTilesParams::valid(std::string* why) const
{
    if (tile_px < kMinTilePx || tile_px > kMaxTilePx) {
        *why = "tile_px must lie in 4..512";
        return false;
    }
    if (!(min_eigenvalue > 0.0)) {
        *why = "min_eigenvalue must be positive";
        return false;
    }
    return true;
}

bool TextureTiles::configure(const TextureTilesParams& params, std::string* why)
{
    if (!params.valid(why)) {
        return false;
    }
    params_ = params;
    return true;
}

TextureTilesResult TextureTiles::process(const ImageView& image)
{
    TextureTilesResult r;
    r.t_ns = image.t_ns;
    if (image.empty()) {
        return r;
    }
    to_grey(image, grey_);
    const int tile = params_.tile_px;
    // Central differences need one pixel of margin on each side.
    const int tiles_x = (grey_.cols - 2) / tile;
    const int tiles_y = (grey_.rows - 2) / tile;
    r.tiles = tiles_x * tiles_y;
    const double pixels_per_tile = static_cast<double>(tile) * tile;
    for (int ty = 0; ty < tiles_y; ++ty) {
        for (int tx = 0; tx < tiles_x; ++tx) {
            double sxx = 0.0;
            double syy = 0.0;
            double sxy = 0.0;
            for (int y = 1 + ty * tile; y < 1 + (ty + 1) * tile; ++y) {
                const uint8_t* up = grey_.ptr<uint8_t>(y - 1);
                const uint8_t* row = grey_.ptr<uint8_t>(y);
                const uint8_t* down = grey_.ptr<uint8_t>(y + 1);
                for (int x = 1 + tx * tile; x < 1 + (tx + 1) * tile; ++x) {
                    const double gx = 0.5 * (row[x + 1] - row[x - 1]);
                    const double gy = 0.5 * (down[x] - up[x]);
                    sxx += gx * gx;
                    syy += gy * gy;
                    sxy += gx * gy;
                }
            }
            sxx /= pixels_per_tile;
            syy /= pixels_per_tile;
            sxy /= pixels_per_tile;
            const double half_trace = 0.5 * (sxx + syy);
            const double det = sxx * syy - sxy * sxy;
            const double min_eig = half_trace - std::sqrt(std::max(0.0, half_trace * half_trace - det));
            r.textured_tiles += min_eig >= params_.min_eigenvalue;
        }
    }
    return r;
}

} // namespace ocellus
