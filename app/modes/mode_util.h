#pragma once
// Small helpers every mode processor uses: the digest its results are compared by, and stage timing
// (ms_since, from core/latency.h).

#include "core/latency.h" // ms_since

#include <chrono>
#include <cstddef>
#include <cstdint>

namespace ocellus {

// Folds `size` bytes into the 64-bit FNV-1a hash *h (start from kFnvOffset). Two replays with equal
// digests gave identical results.
inline constexpr uint64_t kFnvOffset = 1469598103934665603ULL;
inline void fnv1a(uint64_t* h, const void* data, std::size_t size)
{
    const auto* p = static_cast<const unsigned char*>(data);
    for (std::size_t i = 0; i < size; ++i) {
        *h ^= p[i];
        *h *= 1099511628211ULL;
    }
}


} // namespace ocellus
