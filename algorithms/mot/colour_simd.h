#pragma once
// SIMD kernels of the colour model (colour_simd.cpp), compiled by Google Highway once per instruction set
// (SSE4, AVX2, AVX-512 on x86-64, NEON on arm) and dispatched at run time to the best the CPU has.
// Internal to algorithms/mot: colour_model.cpp calls them when ColourModelParams::simd is set, and keeps
// its scalar loops as the reference that tests compare against.

#include <cstdint>

namespace ocellus::mot::colour_simd {

// sum_i sqrt(a_i b_i), in single precision.
float bhattacharyya(const float* a, const float* b, int n);

// Epanechnikov weights of `count` pixels on one row: k_i = max(0, 1 - ((dx0 + i step)^2 inv_w2 + ry)).
// Returns their sum. k must have room for count rounded up to a multiple of 64 (whole vectors are stored).
float epanechnikov_row(float dx0, float step, float inv_w2, float ry, int count, float* k);

// Mean-shift weights of eq. 13 per bin: w_i = sqrt(ref_i / cur_i) where cur_i > 0, else 0.
void meanshift_weights(const float* ref, const float* cur, int n, float* w);

// The instruction set the kernels run on ("AVX2", "NEON", ...).
const char* target_name();

} // namespace ocellus::mot::colour_simd
