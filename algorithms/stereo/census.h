#pragma once
// Census transform and Hamming matching cost (Zabih and Woodfill, ECCV 1994; the matching cost the
// AGV paper of Cucchiara, Perini and Pistoni uses in its section 3.5 "Disparity map").
// Each pixel gets a signature with one bit per neighbour of a w x h window (centre excluded): the bit is
// set when the neighbour is darker than the centre. Windows up to 9x7 (62 bits) fit one 64-bit word.
// The cost of matching two pixels is the number of differing bits. Bits are numbered in row-major order
// over the window, skipping the centre; image borders replicate the edge pixel.
// The matcher stores signatures as byte planes (plane b holds bits 8b..8b+7 of every pixel) so that
// one SIMD lane per disparity can compare them; the functions here are the scalar reference of that
// layout, used by the tests and the tools.
// Limits: a signature only orders grey levels, so it is blind to contrast but also to smooth gradients
// inside the window; textureless areas give flat costs that aggregation has to bridge.

#include "core/image.h"

#include <cstdint>
#include <string>

namespace ocellus {

constexpr int kCensusMaxBits = 64;

struct CensusParams {
    int window_width = 5; // odd, 1..9
    int window_height = 5; // odd, 1..9, window_width * window_height - 1 <= 64

    bool valid(std::string* why) const;
    int bits() const { return window_width * window_height - 1; }
    int planes() const { return (bits() + 7) / 8; }
};

// The signature of pixel (x, y) of a Grey8 image (scalar reference).
uint64_t census_signature(const ImageView& grey, const CensusParams& params, int x, int y);

inline int hamming_cost(uint64_t a, uint64_t b)
{
    return __builtin_popcountll(a ^ b);
}

} // namespace ocellus
