// Scalar reference of the census transform (see census.h); the matcher's SIMD version lives in
// stereo_simd.cpp and the tests compare the two bit for bit.

#include "stereo/census.h"

#include <algorithm>

namespace ocellus {

bool CensusParams::valid(std::string* why) const
{
    auto fail = [&](const char* what) {
        if (why != nullptr) {
            *why = what;
        }
        return false;
    };
    if (window_width < 1 || window_width > 9 || window_width % 2 == 0) {
        return fail("census window_width must be odd and 1..9");
    }
    if (window_height < 1 || window_height > 9 || window_height % 2 == 0) {
        return fail("census window_height must be odd and 1..9");
    }
    if (bits() < 1 || bits() > kCensusMaxBits) {
        return fail("census window must have 2..65 pixels (at most 64 signature bits)");
    }
    return true;
}

uint64_t census_signature(const ImageView& grey, const CensusParams& params, int x, int y)
{
    auto at = [&](int xx, int yy) {
        xx = std::clamp(xx, 0, grey.width - 1);
        yy = std::clamp(yy, 0, grey.height - 1);
        return grey.data[static_cast<size_t>(yy) * static_cast<size_t>(grey.stride_bytes) + static_cast<size_t>(xx)];
    };
    const int rx = params.window_width / 2;
    const int ry = params.window_height / 2;
    const uint8_t centre = at(x, y);
    uint64_t signature = 0;
    int bit = 0;
    for (int dy = -ry; dy <= ry; ++dy) {
        for (int dx = -rx; dx <= rx; ++dx) {
            if (dx == 0 && dy == 0) {
                continue;
            }
            if (at(x + dx, y + dy) < centre) {
                signature |= uint64_t {1} << bit;
            }
            ++bit;
        }
    }
    return signature;
}

} // namespace ocellus
