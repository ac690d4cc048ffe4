#pragma once
// Image health measures for the `monitor` mode, computed on the luminance of each frame:
// mean level, the fractions of under- and over-exposed pixels, and a focus measure (the variance of
// the 4-neighbour Laplacian, Pech-Pacheco et al. 2000). A slower companion, TextureTiles, splits the
// image into square tiles and counts those whose Shi-Tomasi score (the smaller eigenvalue of the
// structure tensor summed over the tile) passes a threshold: the share of the view a feature tracker
// could lock onto. The pipeline runs it off the frame path.
// Both are written as plain loops over pre-sized buffers so that they allocate nothing per frame.
// Limits: both measures depend on scene texture, so compare them over time for one scene only.

#include "core/image.h"

#include <string>

namespace ocellus {

struct FrameStatsParams {
    int dark_level = 8; // pixels at or below this level count as under-exposed
    int bright_level = 247; // pixels at or above this level count as over-exposed

    bool valid(std::string* why) const;
};

struct FrameStatsResult {
    int64_t t_ns = 0;
    double mean_level = 0.0; // 0..255
    double dark_fraction = 0.0; // 0..1
    double bright_fraction = 0.0; // 0..1
    double focus = 0.0; // variance of the Laplacian, grey levels squared
};

class FrameStats {
public:
    bool configure(const FrameStatsParams& params, std::string* why);
    FrameStatsResult process(const ImageView& image);

private:
    FrameStatsParams params_;
    cv::Mat grey_;
    cv::Mat laplacian_;
};

struct TextureTilesParams {
    int tile_px = 32; // tile side, pixels
    double min_eigenvalue = 100.0; // per-pixel mean of the smaller structure-tensor eigenvalue, grey levels^2

    bool valid(std::string* why) const;
};

struct TextureTilesResult {
    int64_t t_ns = 0;
    int tiles = 0; // tiles that fit in the image
    int textured_tiles = 0; // tiles whose score passes min_eigenvalue
};

class TextureTiles {
public:
    bool configure(const TextureTilesParams& params, std::string* why);
    TextureTilesResult process(const ImageView& image);

private:
    TextureTilesParams params_;
    cv::Mat grey_;
};

} // namespace ocellus
