#pragma once
// The SIMD kernels of the stereo matcher (stereo_simd.cpp), compiled by Google Highway once per
// instruction set (SSE4, AVX2, AVX-512, NEON, ...) and dispatched at run time to the best the CPU has.
// Internal to algorithms/stereo: the matcher owns every buffer these kernels touch.

#include <cstddef>
#include <cstdint>

namespace ocellus::stereo_simd {

constexpr int kSlotAlign = 64; // cost-volume slots are padded to a multiple of the widest vector (bytes)
constexpr int kPathPad = 64; // bytes in front of each path-cost slot (holds the d = -1 sentinel)

// Census byte planes of a padded Grey8 image: `padded` has `radius_x` columns and `radius_y` rows of
// replicated border on each side. Plane b of pixel (x, y) is at planes[b * plane_size + y * stride + x].
void census_planes(const uint8_t* padded, size_t padded_stride, int width, int height, int window_width,
    int window_height, uint8_t* planes, size_t stride, size_t plane_size);

struct MatchJob {
    int width = 0;
    int height = 0;
    int slot = 0; // bytes per pixel of the cost volumes, multiple of kSlotAlign
    const int* row_disp = nullptr; // per row: disparities searched (<= slot, <= 256)
    int planes = 0;
    const uint8_t* left_planes = nullptr; // census planes of the left image (census_planes layout)
    size_t left_stride = 0;
    size_t left_plane_size = 0;
    const uint8_t* right_rev = nullptr; // right census planes with each row reversed, padded by slot
    size_t right_stride = 0;
    size_t right_plane_size = 0;

    int aggregation = 1; // 0 box, 1 SGM 4 paths, 2 SGM 8 paths
    uint8_t p1 = 7;
    uint8_t p2 = 56;
    uint8_t* volume = nullptr; // SGM: height * width * slot bytes (the forward-pass path sums)
    uint8_t* path_rows = nullptr; // SGM: 3 paths x 2 rows x (width + 2) slots of (slot + kPathPad) bytes
    uint8_t* path_mins = nullptr; // SGM: 3 x 2 x (width + 2)
    uint8_t* line = nullptr; // SGM: 2 slots of (slot + kPathPad) bytes for the horizontal path
    int box_width = 7;
    int box_height = 7;
    uint8_t* cost_ring = nullptr; // box: box_height rows of width * slot bytes
    uint16_t* column_sums = nullptr; // box: width * slot
    void* sums = nullptr; // the aggregated costs of one row: width * slot of uint8 (SGM) or uint16 (box)
    void* right_best = nullptr; // width + slot + kSlotAlign of the sums' type
    void* right_disp = nullptr; // width + slot + kSlotAlign of the sums' type
    uint8_t* row_min = nullptr; // width of the sums' type: each pixel's least sum
    uint16_t* row_best = nullptr; // width: each pixel's winning disparity, 0xFFFF for none

    int subpixel = 1; // 0 none, 1 parabola, 2 equiangular
    int uniqueness_percent = 0;
    bool lr_check = true;
    int lr_max_diff = 1;
    int16_t* disparity = nullptr; // 1/16 px; invalid: -16
    size_t disparity_stride = 0; // elements
    uint8_t* valid = nullptr;
    size_t valid_stride = 0;
};

// Runs the whole match: costs, aggregation, winner, sub-pixel, uniqueness, left-right check.
void match(const MatchJob& job);

// The instruction set match() and census_planes() run with (hwy::TargetName of the dispatched target).
const char* target_name();

} // namespace ocellus::stereo_simd
