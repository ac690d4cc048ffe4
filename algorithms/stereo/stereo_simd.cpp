// SIMD kernels of the stereo matcher, one lane per disparity, written once with Google Highway and
// compiled for every instruction set Highway knows on the build's architecture (foreach_target.h);
// HWY_DYNAMIC_DISPATCH picks the best the CPU has at the first call (SSE4, AVX2, AVX-512 on x86-64, NEON
// on arm).
// Layout: census signatures as byte planes; the right image's planes with each row reversed, so that the
// right pixels x - d for d = 0, 1, 2, ... are consecutive bytes and one load gives a vector of candidates.
// Costs are Hamming distances (byte popcount of XOR, summed over planes), never stored: each pass
// recomputes them, which is cheaper than a 30-MB cost volume in memory.
// SGM (Hirschmueller 2008, eq. 13) runs in two passes over the rows. The forward pass (top to bottom)
// runs the paths that come from the left and from above (left-to-right, top-down and, with 8 paths, the two
// upper diagonals), one row of each path at a time, and stores their saturated 8-bit sum per pixel and
// disparity. The backward pass (bottom to top) runs the opposite paths, adds the stored sum and hands each
// finished row to the winner search. Path costs are 8-bit saturating with the minimum of the previous
// step subtracted, so they stay below cost + P2. The winner search also fills the right image's best
// disparity from the same sums (the right pixel x - d keeps the d of least cost), which the left-right
// check compares against. Box aggregation keeps running column sums (16-bit) and processes rows
// from the bottom up so that the row-dependent disparity range only ever shrinks.
// When a pixel's disparities fit in one or two vectors (up to 128 on AVX-512, 64 on AVX2, 32 on SSE4 and
// NEON) the horizontal SGM path stays in registers, its d - 1 and d + 1 neighbours made by whole-vector
// lane shifts: reading it back from memory one byte off the store just made stalls on store forwarding,
// on the path's serial chain. The box pass compiles the common vector counts to straight-line code.
// Limits: disparities are searched in whole vectors, so the row-dependent range saves work in steps of
// the vector width (64 disparities on AVX-512, 32 on AVX2, 16 on SSE4 and NEON).

#undef HWY_TARGET_INCLUDE
#define HWY_TARGET_INCLUDE "stereo/stereo_simd.cpp"
#include "stereo/stereo_simd.h"

#include <algorithm>
#include <cmath>
#include <cstdlib>
#include <cstring>
#include <hwy/foreach_target.h> // IWYU pragma: keep
#include <hwy/highway.h>
#include <limits>
#include <utility>

HWY_BEFORE_NAMESPACE();
namespace ocellus::stereo_simd {
namespace HWY_NAMESPACE {
namespace hn = hwy::HWY_NAMESPACE;

int64_t TargetId()
{
    return HWY_TARGET;
}

void CensusPlanes(const uint8_t* padded, size_t padded_stride, int width, int height, int window_width,
    int window_height, uint8_t* planes, size_t stride, size_t plane_size)
{
    const hn::ScalableTag<uint8_t> d;
    const int lanes = static_cast<int>(hn::Lanes(d));
    const int rx = window_width / 2;
    const int ry = window_height / 2;
    // Offsets of the window's neighbours in bit order (row-major, centre skipped).
    ptrdiff_t offsets[64];
    int bits = 0;
    for (int dy = 0; dy < window_height; ++dy) {
        for (int dx = 0; dx < window_width; ++dx) {
            if (dy != ry || dx != rx) {
                offsets[bits++] = static_cast<ptrdiff_t>(dy) * static_cast<ptrdiff_t>(padded_stride) + dx;
            }
        }
    }
    const int nplanes = (bits + 7) / 8;
    for (int y = 0; y < height; ++y) {
        const uint8_t* top_left = padded + static_cast<size_t>(y) * padded_stride;
        const uint8_t* centre = top_left + static_cast<size_t>(ry) * padded_stride + rx;
        for (int x = 0; x < width; x += lanes) {
            const auto c = hn::LoadU(d, centre + x);
            for (int b = 0; b < nplanes; ++b) {
                auto acc = hn::Zero(d);
                const int last = std::min(bits, 8 * b + 8);
                for (int k = 8 * b; k < last; ++k) {
                    const auto n = hn::LoadU(d, top_left + offsets[k] + x);
                    acc =
                        hn::Or(acc, hn::IfThenElseZero(hn::Lt(n, c), hn::Set(d, static_cast<uint8_t>(1u << (k & 7)))));
                }
                hn::StoreU(acc, d, planes + static_cast<size_t>(b) * plane_size + static_cast<size_t>(y) * stride + x);
            }
        }
    }
}

namespace {

// Halves a vector down to its lower 128 bits, keeping the lane-wise minimum.
template <class D>
HWY_INLINE auto MinTo128(D d, hn::Vec<D> v)
{
#if HWY_TARGET <= HWY_AVX3 && HWY_ARCH_X86
    const hn::Half<D> d256;
    const hn::Half<decltype(d256)> d128;
    const auto a = hn::Min(hn::LowerHalf(d256, v), hn::UpperHalf(d256, v));
    return hn::Min(hn::LowerHalf(d128, a), hn::UpperHalf(d128, a));
#elif HWY_TARGET == HWY_AVX2
    const hn::Half<D> d128;
    return hn::Min(hn::LowerHalf(d128, v), hn::UpperHalf(d128, v));
#else
    (void)d;
    return v;
#endif
}

// The least lane of a uint8 vector. The minimum is on every path's critical step, so x86 (SSE4.1
// PHMINPOSUW) and arm64 (UMINV) use their one-instruction horizontal minimum.
template <class D>
HWY_INLINE uint8_t MinU8(D d, hn::Vec<D> v)
{
#if HWY_TARGET == HWY_SCALAR
    (void)d;
    return hn::GetLane(v);
#elif HWY_ARCH_X86 && HWY_TARGET <= HWY_SSE4
    const __m128i x = MinTo128(d, v).raw;
    const __m128i x16 = _mm_min_epu16(_mm_and_si128(x, _mm_set1_epi16(0xFF)), _mm_srli_epi16(x, 8));
    return static_cast<uint8_t>(_mm_cvtsi128_si32(_mm_minpos_epu16(x16)));
#elif HWY_TARGET == HWY_NEON && HWY_ARCH_ARM_A64
    (void)d;
    return vminvq_u8(v.raw);
#else
    (void)d;
    const hn::RepartitionToWide<D> dw;
    const auto w = hn::BitCast(dw, v);
    const auto m = hn::Min(hn::And(w, hn::Set(dw, 0xFF)), hn::ShiftRight<8>(w));
    return static_cast<uint8_t>(hn::GetLane(hn::MinOfLanes(dw, m)));
#endif
}

// The least lane of a uint16 vector.
template <class D>
HWY_INLINE uint16_t MinU16(D d, hn::Vec<D> v)
{
#if HWY_ARCH_X86 && HWY_TARGET <= HWY_SSE4
    return static_cast<uint16_t>(_mm_cvtsi128_si32(_mm_minpos_epu16(MinTo128(d, v).raw)));
#elif HWY_TARGET == HWY_NEON && HWY_ARCH_ARM_A64
    (void)d;
    return vminvq_u16(v.raw);
#else
    return hn::GetLane(hn::MinOfLanes(d, v));
#endif
}

template <class D>
HWY_INLINE hn::TFromD<D> MinLanes(D d, hn::Vec<D> v)
{
    if constexpr (sizeof(hn::TFromD<D>) == 1) {
        return MinU8(d, v);
    } else {
        return MinU16(d, v);
    }
}

// Pointers to one image row of every census plane.
struct PlaneRows {
    const uint8_t* left[8];
    const uint8_t* right[8];
};

HWY_INLINE void plane_rows(const MatchJob& j, int y, PlaneRows* rows)
{
    for (int b = 0; b < j.planes; ++b) {
        rows->left[b] =
            j.left_planes + static_cast<size_t>(b) * j.left_plane_size + static_cast<size_t>(y) * j.left_stride;
        rows->right[b] =
            j.right_rev + static_cast<size_t>(b) * j.right_plane_size + static_cast<size_t>(y) * j.right_stride;
    }
}

// Vector v of the Hamming costs of left pixel x against right pixels x - d: lanes at or past `lim`
// (the least of the row's range and x + 1, the image's left edge) cost 255.
// kPlanes > 0: the census planes as a constant (the box pass's common windows), 0: j.planes.
template <int kPlanes = 0, class D>
HWY_INLINE hn::Vec<D> CostVec(D d, const MatchJob& j, const PlaneRows& rows, int x, int lim, int v)
{
    const int lanes = static_cast<int>(hn::Lanes(d));
    const size_t at = static_cast<size_t>(j.width - 1 - x) + static_cast<size_t>(v * lanes);
    const int planes = kPlanes > 0 ? kPlanes : j.planes;
    auto acc = hn::Zero(d);
    for (int b = 0; b < planes; ++b) {
        acc = hn::Add(acc, hn::PopulationCount(hn::Xor(hn::LoadU(d, rows.right[b] + at), hn::Set(d, rows.left[b][x]))));
    }
    if (lim < (v + 1) * lanes) {
        acc =
            hn::IfThenElse(hn::Lt(hn::Iota(d, v * lanes), hn::Set(d, static_cast<uint8_t>(lim))), acc, hn::Set(d, 255));
    }
    return acc;
}

// The costs of left pixel x for d < nvec * lanes (CostVec) to `out`; `limit` is the row's range.
template <int kPlanes = 0, class D>
HWY_INLINE void PixelCosts(
    D d, const MatchJob& j, const PlaneRows& rows, int x, int limit, int nvec, uint8_t* HWY_RESTRICT out)
{
    const int lanes = static_cast<int>(hn::Lanes(d));
    const int lim = std::min(x + 1, limit);
    for (int v = 0; v < nvec; ++v) {
        hn::Store(CostVec<kPlanes>(d, j, rows, x, lim, v), d, out + static_cast<std::ptrdiff_t>(v) * lanes);
    }
}

// One step of an SGM path (Hirschmueller 2008, eq. 13) for one pixel: `prev` is the path's cost at the
// previous pixel on the path (nullptr where the path starts), with prev[-1] and prev[slot] readable and 255.
// Writes the path's costs to `out` (255 past the searched range) and returns their minimum.
template <class D>
HWY_INLINE uint8_t PathStep(D d, const uint8_t* HWY_RESTRICT cost, const uint8_t* prev, uint8_t prev_min, uint8_t* out,
    int nvec, int slot, hn::Vec<D> vp1, int p2)
{
    const int lanes = static_cast<int>(hn::Lanes(d));
    auto vmin = hn::Set(d, 255);
    if (prev == nullptr) {
        for (int v = 0; v < nvec; ++v) {
            const auto c = hn::Load(d, cost + static_cast<std::ptrdiff_t>(v) * lanes);
            hn::Store(c, d, out + static_cast<std::ptrdiff_t>(v) * lanes);
            vmin = hn::Min(vmin, c);
        }
    } else {
        const auto vpm = hn::Set(d, prev_min);
        const auto vjump = hn::Set(d, static_cast<uint8_t>(std::min(255, prev_min + p2)));
        for (int v = 0; v < nvec; ++v) {
            const uint8_t* p = prev + static_cast<std::ptrdiff_t>(v) * lanes;
            const auto same = hn::Load(d, p);
            const auto step = hn::Min(hn::LoadU(d, p - 1), hn::LoadU(d, p + 1));
            auto t = hn::Min(same, hn::SaturatedAdd(step, vp1));
            t = hn::Sub(hn::Min(t, vjump), vpm);
            const auto l = hn::SaturatedAdd(hn::Load(d, cost + static_cast<std::ptrdiff_t>(v) * lanes), t);
            hn::Store(l, d, out + static_cast<std::ptrdiff_t>(v) * lanes);
            vmin = hn::Min(vmin, l);
        }
    }
    for (int v = nvec; v * lanes < slot; ++v) {
        hn::Store(hn::Set(d, 255), d, out + static_cast<std::ptrdiff_t>(v) * lanes);
    }
    return MinU8(d, vmin);
}

// Lane shifts by one across a whole vector (not per 128-bit block), for the horizontal path kept in
// registers: ShiftInLow gives lane i = v[i - 1] with lane 0 = prev's last lane, ShiftInHigh lane i =
// v[i + 1] with the last lane = next's lane 0. kRegisterShift says the target has them.
#if HWY_ARCH_X86 && HWY_TARGET <= HWY_AVX3
constexpr bool kRegisterShift = true;
template <class D, class V>
HWY_INLINE V ShiftInLow(D d, V v, V prev)
{
    const V t {_mm512_alignr_epi64(v.raw, prev.raw, 6)}; // blocks: prev 3, v 0, v 1, v 2
    return hn::CombineShiftRightBytes<15>(d, v, t);
}
template <class D, class V>
HWY_INLINE V ShiftInHigh(D d, V v, V next)
{
    const V t {_mm512_alignr_epi64(next.raw, v.raw, 2)}; // blocks: v 1, v 2, v 3, next 0
    return hn::CombineShiftRightBytes<1>(d, t, v);
}
#elif HWY_ARCH_X86 && HWY_TARGET == HWY_AVX2
constexpr bool kRegisterShift = true;
template <class D, class V>
HWY_INLINE V ShiftInLow(D d, V v, V prev)
{
    const V t {_mm256_permute2x128_si256(v.raw, prev.raw, 0x03)}; // blocks: prev 1, v 0
    return hn::CombineShiftRightBytes<15>(d, v, t);
}
template <class D, class V>
HWY_INLINE V ShiftInHigh(D d, V v, V next)
{
    const V t {_mm256_permute2x128_si256(v.raw, next.raw, 0x21)}; // blocks: v 1, next 0
    return hn::CombineShiftRightBytes<1>(d, t, v);
}
#elif (HWY_ARCH_X86 && (HWY_TARGET == HWY_SSE4 || HWY_TARGET == HWY_SSSE3)) || HWY_TARGET == HWY_NEON
constexpr bool kRegisterShift = true;
template <class D, class V>
HWY_INLINE V ShiftInLow(D d, V v, V prev)
{
    return hn::CombineShiftRightBytes<15>(d, v, prev);
}
template <class D, class V>
HWY_INLINE V ShiftInHigh(D d, V v, V next)
{
    return hn::CombineShiftRightBytes<1>(d, next, v);
}
#else
constexpr bool kRegisterShift = false;
template <class D, class V>
HWY_INLINE V ShiftInLow(D, V v, V)
{
    return v;
}
template <class D, class V>
HWY_INLINE V ShiftInHigh(D, V v, V)
{
    return v;
}
#endif

// PathStep on one vector held in registers: `prev` the path's previous costs of these disparities,
// `below` and `above` the vectors of the disparities before and after them (255 past the range).
template <class D, class V>
HWY_INLINE V PathStepReg(D d, V cost, V prev, V below, V above, V vp1, V vpm, V vjump)
{
    const V step = hn::Min(ShiftInLow(d, prev, below), ShiftInHigh(d, prev, above));
    V t = hn::Min(prev, hn::SaturatedAdd(step, vp1));
    t = hn::Sub(hn::Min(t, vjump), vpm);
    return hn::SaturatedAdd(cost, t);
}

// Vector v of a pixel's sums `cell`, with the lanes past the row's range `ndisp` at the maximum when
// `mask_last` (sums there are not costs).
template <class D>
HWY_INLINE hn::Vec<D> LoadSums(D d, const hn::TFromD<D>* HWY_RESTRICT cell, int v, int nvec, bool mask_last, int ndisp)
{
    const int lanes = static_cast<int>(hn::Lanes(d));
    auto sv = hn::Load(d, cell + v * lanes);
    if (mask_last && v == nvec - 1) {
        sv = hn::IfThenElse(hn::Lt(hn::Iota(d, v * lanes), hn::Set(d, static_cast<hn::TFromD<D>>(ndisp))), sv,
            hn::Set(d, std::numeric_limits<hn::TFromD<D>>::max()));
    }
    return sv;
}

// Calls f(v) for v = 0 .. n - 1, unrolled when kN > 0 (then n == kN), so that vectors indexed by v can
// stay in registers.
template <int kN, class F>
HWY_INLINE void ForVec(int n, const F& f)
{
    if constexpr (kN > 0) {
        [&]<int... kI>(std::integer_sequence<int, kI...>)
        {
            (f(kI), ...);
        }
        (std::make_integer_sequence<int, kN> {});
    } else {
        for (int v = 0; v < n; ++v) {
            f(v);
        }
    }
}

// The winner of one pixel: `get(v)` gives vector v of its sums (past-range lanes at the maximum) and
// `best_cost` their least. Applies uniqueness; returns the winning index, or -1. kN > 0: nvec == kN,
// unrolled. The left-right check and the sub-pixel fit follow per row (FinishRow).
template <int kN, class D, class Get>
HWY_INLINE int PickPixel(D d, const MatchJob& j, int nvec, int ndisp, hn::TFromD<D> best_cost, const Get& get)
{
    using T = hn::TFromD<D>;
    constexpr T kMax = std::numeric_limits<T>::max();
    const int lanes = static_cast<int>(hn::Lanes(d));
    const auto vbest = hn::Set(d, best_cost);
    int best = 0;
    if constexpr (kN > 0) {
        // The first lane equal to the least, without a branch per vector.
        best = kN * lanes;
        ForVec<kN>(nvec, [&](int v) {
            const intptr_t i = hn::FindFirstTrue(d, hn::Eq(get(v), vbest));
            best = best == kN * lanes && i >= 0 ? v * lanes + static_cast<int>(i) : best;
        });
    } else {
        for (int v = 0; v < nvec; ++v) {
            const intptr_t i = hn::FindFirstTrue(d, hn::Eq(get(v), vbest));
            if (i >= 0) {
                best = v * lanes + static_cast<int>(i);
                break;
            }
        }
    }
    if (best_cost == kMax || best >= ndisp) {
        return -1;
    }
    const int u = j.uniqueness_percent;
    if (u > 0) {
        const auto lo = hn::Set(d, static_cast<T>(std::max(0, best - 1)));
        const auto hi = hn::Set(d, static_cast<T>(best + 1));
        const auto vmax = hn::Set(d, kMax);
        auto vsecond = vmax;
        ForVec<kN>(nvec, [&](int v) {
            const auto idx = hn::Iota(d, v * lanes);
            const auto far = hn::Or(hn::Lt(idx, lo), hn::Lt(hi, idx));
            vsecond = hn::Min(vsecond, hn::IfThenElse(far, get(v), vmax));
        });
        const int second = MinLanes(d, vsecond);
        if (static_cast<int64_t>(second) * (100 - u) < static_cast<int64_t>(best_cost) * 100) {
            return -1;
        }
    }
    return best;
}

constexpr uint16_t kNoWinner = 0xFFFF;

// Finishes row y, whose winners (PickPixel) are in j.row_best: the left-right check against the right
// image's best disparities from the same sums (width x slot, type T; the right pixel x - d keeps the d of
// least sum), then the sub-pixel fit. Sums past the row's range are masked unless `saturated_past_range`
// (SGM: their costs are 255, so their sums saturate). Reading the sums here rather than while picking
// keeps these narrow loads off the wide stores that just wrote them (a store-forwarding stall each).
template <typename T>
void FinishRow(const MatchJob& j, int y, const T* HWY_RESTRICT sums, int ndisp, bool saturated_past_range)
{
    const hn::ScalableTag<T> d;
    const int lanes = static_cast<int>(hn::Lanes(d));
    const int nvec = (ndisp + lanes - 1) / lanes;
    constexpr T kMax = std::numeric_limits<T>::max();
    const bool mask_last = nvec * lanes > ndisp && !saturated_past_range;
    const int width = j.width;
    const int slot = j.slot;
    T* right_disp = static_cast<T*>(j.right_disp);
    if (j.lr_check) {
        T* right_best = static_cast<T*>(j.right_best);
        std::fill(right_best, right_best + width + slot, kMax);
        std::fill(right_disp, right_disp + width + slot, kMax);
        // Pixels `slot + 1` apart update disjoint stretches of the right rows; visiting them in that order
        // keeps each load clear of the previous unaligned store (no store-forwarding stalls), and the odd
        // stride keeps the sums' addresses off one cache set. Ties keep the first visit, the same on every
        // target.
        const int stride = slot + 1;
        for (int phase = 0; phase < std::min(stride, width); ++phase) {
            for (int x = phase; x < width; x += stride) {
                const T* s = sums + static_cast<size_t>(x) * slot;
                T* rb = right_best + (width - 1 - x);
                T* rd = right_disp + (width - 1 - x);
                for (int v = 0; v < nvec; ++v) {
                    const auto sv = LoadSums(d, s, v, nvec, mask_last, ndisp);
                    const auto mv = hn::LoadU(d, rb + v * lanes);
                    const auto better = hn::Lt(sv, mv);
                    hn::StoreU(hn::Min(sv, mv), d, rb + v * lanes);
                    hn::StoreU(hn::IfThenElse(better, hn::Iota(d, v * lanes), hn::LoadU(d, rd + v * lanes)), d,
                        rd + v * lanes);
                }
            }
        }
    }
    int16_t* disp = j.disparity + static_cast<size_t>(y) * j.disparity_stride;
    uint8_t* valid = j.valid + static_cast<size_t>(y) * j.valid_stride;
    for (int x = 0; x < width; ++x) {
        const int best = j.row_best[x];
        bool ok = best != kNoWinner;
        if (ok && j.lr_check) {
            const int xr = x - best;
            const int rd = xr >= 0 ? static_cast<int>(right_disp[width - 1 - xr]) : static_cast<int>(kMax);
            ok = rd != kMax && std::abs(rd - best) <= j.lr_max_diff;
        }
        int value = -16;
        if (ok) {
            value = best * 16;
            if (j.subpixel != 0 && best > 0 && best < ndisp - 1) {
                const T* s = sums + static_cast<size_t>(x) * slot;
                const int c0 = s[best];
                const int cm = s[best - 1];
                const int cp = s[best + 1];
                // In float: an integer division per pixel costs more than the whole winner search. Rounded
                // with rint (to nearest even, as lrint), which compiles inline where lrint is a call.
                if (j.subpixel == 1) {
                    const int denom = std::max(cm + cp - 2 * c0, 1);
                    value += static_cast<int>(std::rint(static_cast<float>((cm - cp) * 8) / static_cast<float>(denom)));
                } else {
                    const int rise = std::max(cm - c0, cp - c0);
                    if (rise > 0) {
                        value +=
                            static_cast<int>(std::rint(static_cast<float>((cm - cp) * 8) / static_cast<float>(rise)));
                    }
                }
            }
        }
        disp[x] = static_cast<int16_t>(value);
        valid[x] = ok ? 255 : 0;
    }
}

// Winner search of one row of aggregated costs `sums` (width x slot, type T), with uniqueness, sub-pixel
// refinement and the left-right check. `row_min` (nullable) holds each pixel's least sum, already found
// while summing. Sums past the row's range are masked unless `saturated_past_range` (SGM: their costs are
// 255, so their sums saturate).
template <typename T>
void WtaRow(
    const MatchJob& j, int y, const T* HWY_RESTRICT sums, int ndisp, const T* row_min, bool saturated_past_range)
{
    const hn::ScalableTag<T> d;
    const int lanes = static_cast<int>(hn::Lanes(d));
    const int nvec = (ndisp + lanes - 1) / lanes;
    const bool mask_last = nvec * lanes > ndisp && !saturated_past_range;
    for (int x = 0; x < j.width; ++x) {
        const T* s = sums + static_cast<size_t>(x) * j.slot;
        const auto get = [&](int v) { return LoadSums(d, s, v, nvec, mask_last, ndisp); };
        T best_cost;
        if (row_min != nullptr) {
            best_cost = row_min[x];
        } else {
            auto vmin = hn::Set(d, std::numeric_limits<T>::max());
            for (int v = 0; v < nvec; ++v) {
                vmin = hn::Min(vmin, get(v));
            }
            best_cost = MinLanes(d, vmin);
        }
        const int best = PickPixel<0>(d, j, nvec, ndisp, best_cost, get);
        j.row_best[x] = best >= 0 ? static_cast<uint16_t>(best) : kNoWinner;
    }
    FinishRow<T>(j, y, sums, ndisp, saturated_past_range);
}

struct PathLayout {
    uint8_t* rows;
    uint8_t* mins;
    size_t pslot;
    size_t row_bytes;
    int width;
    uint8_t* at(int path, int r, int x) const
    {
        return rows + (static_cast<size_t>(path) * 2 + r) * row_bytes + kPathPad + (static_cast<size_t>(x) + 1) * pslot;
    }
    uint8_t& min(int path, int r, int x) const
    {
        return mins[(static_cast<size_t>(path) * 2 + r) * (width + 2) + x + 1];
    }
};

// Direction and path count are template arguments and the vectors per pixel (NV, 0: any) a template
// argument of the row loop, so that the common cases compile to straight-line code with the path costs
// in registers.
template <bool forward, bool eight>
void SgmPass(const MatchJob& j, uint8_t* sums_out_row)
{
    const hn::ScalableTag<uint8_t> d;
    const int lanes = static_cast<int>(hn::Lanes(d));
    const int width = j.width;
    const int height = j.height;
    const int slot = j.slot;
    PathLayout pl {j.path_rows, j.path_mins, static_cast<size_t>(slot + kPathPad),
        static_cast<size_t>(width + 2) * static_cast<size_t>(slot + kPathPad), width};
    std::memset(j.path_rows, 255, size_t {3} * 2 * pl.row_bytes + kPathPad);
    std::memset(j.path_mins, 0, size_t {3} * 2 * static_cast<size_t>(width + 2));
    std::memset(j.line, 255, 3 * pl.pslot);
    uint8_t* line_slot[2] = {j.line + kPathPad, j.line + kPathPad + pl.pslot};
    alignas(64) uint8_t cost[256 + 64];
    const auto vp1 = hn::Set(d, j.p1);
    const int p2 = j.p2;
    PlaneRows rows {};
    for (int i = 0; i < height; ++i) {
        const int y = forward ? i : height - 1 - i;
        const int ndisp = j.row_disp[y];
        const int row_nvec = (ndisp + lanes - 1) / lanes;
        const int cur = i & 1;
        const int prv = cur ^ 1;
        const bool has_prev_row = i > 0;
        plane_rows(j, y, &rows);
        uint8_t* volume_row = j.volume + static_cast<size_t>(y) * width * slot;
        auto row_loop = [&]<int NV>(int nvec_any) {
            const int nvec = NV > 0 ? NV : nvec_any;
            // With one or two vectors per pixel the horizontal path stays in registers: reading it back
            // shifted by one byte from the store just made would stall on store forwarding, on the
            // path's critical chain.
            constexpr bool kHReg = kRegisterShift && (NV == 1 || NV == 2);
            const auto v255 = hn::Set(d, 255);
            auto h0 = v255;
            auto h1 = v255;
            uint8_t hmin = 0;
            for (int k = 0; k < width; ++k) {
                const int x = forward ? k : width - 1 - k;
                const int xb = forward ? x - 1 : x + 1; // the pixel before x on the horizontal path
                PixelCosts(d, j, rows, x, ndisp, nvec, cost);
                uint8_t* hout = line_slot[k & 1];
                if constexpr (kHReg) {
                    const auto c0 = hn::Load(d, cost);
                    const auto c1 = NV == 2 ? hn::Load(d, cost + lanes) : v255;
                    if (k == 0) {
                        h0 = c0;
                        h1 = c1;
                    } else {
                        const auto vpm = hn::Set(d, hmin);
                        const auto vjump = hn::Set(d, static_cast<uint8_t>(std::min(255, hmin + p2)));
                        const auto n0 = PathStepReg(d, c0, h0, v255, NV == 2 ? h1 : v255, vp1, vpm, vjump);
                        if constexpr (NV == 2) {
                            h1 = PathStepReg(d, c1, h1, h0, v255, vp1, vpm, vjump);
                        }
                        h0 = n0;
                    }
                    hmin = MinU8(d, NV == 2 ? hn::Min(h0, h1) : h0);
                } else {
                    hmin = PathStep(d, cost, k > 0 ? line_slot[(k - 1) & 1] : nullptr, hmin, hout, nvec, slot, vp1, p2);
                }
                uint8_t* vout = pl.at(0, cur, x);
                pl.min(0, cur, x) = PathStep(
                    d, cost, has_prev_row ? pl.at(0, prv, x) : nullptr, pl.min(0, prv, x), vout, nvec, slot, vp1, p2);
                uint8_t* d1out = nullptr;
                uint8_t* d2out = nullptr;
                if constexpr (eight) {
                    const bool p1ok =
                        has_prev_row && xb >= 0 && xb < width; // diagonal from the horizontal predecessor's column
                    d1out = pl.at(1, cur, x);
                    pl.min(1, cur, x) = PathStep(
                        d, cost, p1ok ? pl.at(1, prv, xb) : nullptr, pl.min(1, prv, xb), d1out, nvec, slot, vp1, p2);
                    const int xa = forward ? x + 1 : x - 1; // the other diagonal
                    const bool p2ok = has_prev_row && xa >= 0 && xa < width;
                    d2out = pl.at(2, cur, x);
                    pl.min(2, cur, x) = PathStep(
                        d, cost, p2ok ? pl.at(2, prv, xa) : nullptr, pl.min(2, prv, xa), d2out, nvec, slot, vp1, p2);
                }
                uint8_t* vol = volume_row + static_cast<size_t>(x) * slot;
                uint8_t* srow = sums_out_row + static_cast<size_t>(x) * slot;
                auto vbest = hn::Set(d, 255);
                for (int v = 0; v < nvec; ++v) {
                    const int o = v * lanes;
                    auto hv = v == 0 ? h0 : h1;
                    if constexpr (!kHReg) {
                        hv = hn::Load(d, hout + o);
                    }
                    auto s = hn::SaturatedAdd(hv, hn::Load(d, vout + o));
                    if constexpr (eight) {
                        s = hn::SaturatedAdd(s, hn::SaturatedAdd(hn::Load(d, d1out + o), hn::Load(d, d2out + o)));
                    }
                    if constexpr (forward) {
                        hn::Stream(
                            s, d, vol + o); // the volume is far larger than the caches: skip the read for ownership
                    } else {
                        s = hn::SaturatedAdd(s, hn::Load(d, vol + o));
                        hn::Store(s, d, srow + o);
                        vbest = hn::Min(vbest, s);
                    }
                }
                if (!forward) {
                    j.row_min[x] = MinU8(d, vbest);
                }
            }
        };
        switch (row_nvec) {
        case 1: row_loop.template operator()<1>(row_nvec); break;
        case 2: row_loop.template operator()<2>(row_nvec); break;
        case 4: row_loop.template operator()<4>(row_nvec); break;
        default: row_loop.template operator()<0>(row_nvec); break;
        }
        if (!forward) {
            WtaRow<uint8_t>(j, y, sums_out_row, ndisp, j.row_min, /*saturated_past_range=*/true);
        }
    }
}

#if HWY_TARGET != HWY_SCALAR
// Column x of the box pass's column sums (2 * nvec 16-bit vectors at `cs`) updated for the next row: row
// y_in's costs added and kept in its ring row `r_in` (kIn; `lim_in`: that row's range), the ring row
// `r_out` of the row leaving the window taken away (kOut). The new sums go to `c` too (nullable). The
// costs are widened in registers: reading a byte vector's halves back from memory right after its wide
// store stalls on store forwarding. Past the row's range (a 16-bit vector more than the range needs)
// the column sums are never read again, since the range only shrinks.
template <int kPlanes, int NV, bool kIn, bool kOut, class D, class D16>
HWY_INLINE void UpdateColumn(D d, D16 d16, const MatchJob& j, const PlaneRows& rows_in, int x, int lim_in,
    uint8_t* r_in, const uint8_t* r_out, uint16_t* cs, int nvec, hn::Vec<D16>* c)
{
    const hn::Half<D> dh;
    const size_t lanes = hn::Lanes(d);
    const size_t lanes16 = hn::Lanes(d16);
    const size_t cell = static_cast<size_t>(x) * j.slot;
    const int lim = std::min(x + 1, lim_in);
    const int n = NV > 0 ? NV : nvec;
    // A loop, unrolled, rather than ForVec: GCC keeps a lambda this size out of line, and `c` with it.
#pragma GCC unroll 8
    for (int v = 0; v < n; ++v) {
        const size_t o = static_cast<size_t>(v) * lanes;
        auto lo = hn::Load(d16, cs + o);
        auto hi = hn::Load(d16, cs + o + lanes16);
        if constexpr (kOut) {
            const auto old = hn::Load(d, r_out + cell + o);
            lo = hn::Sub(lo, hn::PromoteTo(d16, hn::LowerHalf(dh, old)));
            hi = hn::Sub(hi, hn::PromoteTo(d16, hn::UpperHalf(dh, old)));
        }
        if constexpr (kIn) {
            const auto cost = CostVec<kPlanes>(d, j, rows_in, x, lim, v);
            lo = hn::Add(lo, hn::PromoteTo(d16, hn::LowerHalf(dh, cost)));
            hi = hn::Add(hi, hn::PromoteTo(d16, hn::UpperHalf(dh, cost)));
            hn::Store(cost, d, r_in + cell + o);
        }
        if constexpr (kIn || kOut) {
            hn::Store(lo, d16, cs + o);
            hn::Store(hi, d16, cs + o + lanes16);
        }
        if (c != nullptr) {
            c[2 * static_cast<size_t>(v)] = lo;
            c[2 * static_cast<size_t>(v) + 1] = hi;
        }
    }
}
#endif

template <int kPlanes>
void BoxPass(const MatchJob& j)
{
    const hn::ScalableTag<uint8_t> d;
    const hn::ScalableTag<uint16_t> d16;
#if HWY_TARGET == HWY_SCALAR
    const hn::Rebind<uint8_t, decltype(d16)> d8h;
#endif
    const int lanes = static_cast<int>(hn::Lanes(d));
    const int lanes16 = static_cast<int>(hn::Lanes(d16));
    const int width = j.width;
    const int height = j.height;
    const int slot = j.slot;
    const int rx = j.box_width / 2;
    const int ry = j.box_height / 2;
    uint16_t* col = j.column_sums;
    uint16_t* sums = static_cast<uint16_t*>(j.sums);
    uint16_t* row_min = reinterpret_cast<uint16_t*>(j.row_min);
    const auto vmax16 = hn::Set(d16, 0xFFFF);
    std::memset(col, 0, static_cast<size_t>(width) * slot * sizeof(uint16_t));
    alignas(64) uint16_t acc[256 + 64];
    auto nvec16 = [&](int range) { return (range + lanes16 - 1) / lanes16; };
    // The window's rows of costs, in a ring of box_height rows: row yr's slot is yr % box_height, so the row
    // leaving the window and the row entering it share one.
    auto ring = [&](int yr) {
        return j.cost_ring + static_cast<size_t>(yr % j.box_height) * static_cast<size_t>(width) * slot;
    };
    // Adds row y_in's costs to the column sums and keeps them in the ring (kIn), and takes row y_out's
    // away (kOut), for any vector count (the common counts run in `fused`).
    auto update = [&]<bool kIn, bool kOut>(int y_in, int y_out, int range) {
        PlaneRows rows_in {};
        if constexpr (kIn) {
            plane_rows(j, y_in, &rows_in);
        }
        uint8_t* r_in = kIn ? ring(y_in) : nullptr;
        const uint8_t* r_out = kOut ? ring(y_out) : nullptr;
        const int nvec = (range + lanes - 1) / lanes;
        const int nv16 = nvec16(range);
        for (int x = 0; x < width; ++x) {
            const size_t cell = static_cast<size_t>(x) * slot;
            uint16_t* cs = col + cell;
#if HWY_TARGET == HWY_SCALAR
            alignas(64) uint8_t fresh[256 + 64];
            if constexpr (kIn) {
                PixelCosts<kPlanes>(d, j, rows_in, x, j.row_disp[y_in], nvec, fresh);
            }
            for (int v = 0; v < nv16; ++v) {
                const int o = v * lanes16;
                auto c = hn::Load(d16, cs + o);
                if constexpr (kIn) {
                    c = hn::Add(c, hn::PromoteTo(d16, hn::LoadU(d8h, fresh + o)));
                }
                if constexpr (kOut) {
                    c = hn::Sub(c, hn::PromoteTo(d16, hn::LoadU(d8h, r_out + cell + o)));
                }
                hn::Store(c, d16, cs + o);
            }
            if constexpr (kIn) {
                std::memcpy(r_in + cell, fresh, static_cast<size_t>(nvec) * lanes);
            }
#else
            (void)nv16;
            UpdateColumn<kPlanes, 0, kIn, kOut>(
                d, d16, j, rows_in, x, kIn ? j.row_disp[y_in] : 0, r_in, r_out, cs, nvec, nullptr);
#endif
        }
    };
    for (int yr = height - 1; yr > height - 1 - ry && yr >= 0; --yr) {
        update.template operator()<true, false>(yr, -1, j.row_disp[std::min(height - 1, yr + ry)]);
    }
#if HWY_TARGET != HWY_SCALAR
    // One row with NV byte vectors per pixel: each column is updated for the row just before it enters the
    // horizontal window, so its sums come from registers rather than a second pass over the column sums;
    // the running horizontal sum stays in registers and each pixel's winner is picked from them. The row of
    // sums is stored only for the left-right check and the sub-pixel fit (FinishRow).
    auto fused = [&]<int NV, bool kIn, bool kOut>(int y_in, int y_out, int range, bool mask_last) {
        constexpr int kV = 2 * NV;
        PlaneRows rows_in {};
        if constexpr (kIn) {
            plane_rows(j, y_in, &rows_in);
        }
        uint8_t* r_in = kIn ? ring(y_in) : nullptr;
        const uint8_t* r_out = kOut ? ring(y_out) : nullptr;
        const int lim_in = kIn ? j.row_disp[y_in] : 0;
        const auto vrange = hn::Set(d16, static_cast<uint16_t>(range));
        hn::Vec<decltype(d16)> a[kV];
        hn::Vec<decltype(d16)> c[kV];
        ForVec<kV>(kV, [&](int v) { a[v] = hn::Zero(d16); });
        for (int x = 0; x < std::min(rx, width); ++x) {
            UpdateColumn<kPlanes, NV, kIn, kOut>(
                d, d16, j, rows_in, x, lim_in, r_in, r_out, col + static_cast<size_t>(x) * slot, NV, c);
            ForVec<kV>(kV, [&](int v) { a[v] = hn::Add(a[v], c[v]); });
        }
        const auto get = [&](int v) {
            return v == kV - 1 && mask_last ? hn::IfThenElse(hn::Lt(hn::Iota(d16, v * lanes16), vrange), a[v], vmax16)
                                            : a[v];
        };
        for (int x = 0; x < width; ++x) {
            const int xin = x + rx;
            const int xout = x - rx - 1;
            if (xin < width) {
                UpdateColumn<kPlanes, NV, kIn, kOut>(
                    d, d16, j, rows_in, xin, lim_in, r_in, r_out, col + static_cast<size_t>(xin) * slot, NV, c);
                ForVec<kV>(kV, [&](int v) { a[v] = hn::Add(a[v], c[v]); });
            }
            if (xout >= 0) {
                const uint16_t* cout = col + static_cast<size_t>(xout) * slot;
                ForVec<kV>(kV, [&](int v) {
                    a[v] = hn::Sub(a[v], hn::Load(d16, cout + static_cast<std::ptrdiff_t>(v) * lanes16));
                });
            }
            uint16_t* out = sums + static_cast<size_t>(x) * slot;
            auto vbest = vmax16;
            ForVec<kV>(kV, [&](int v) {
                hn::Store(a[v], d16, out + static_cast<std::ptrdiff_t>(v) * lanes16);
                vbest = hn::Min(vbest, get(v));
            });
            const int best = PickPixel<kV>(d16, j, kV, range, MinU16(d16, vbest), get);
            j.row_best[x] = best >= 0 ? static_cast<uint16_t>(best) : kNoWinner;
        }
    };
#endif
    // One row with any vector count.
    auto row = [&](int y) {
        const int range = j.row_disp[y];
        const int nv16 = nvec16(range);
        const bool mask_last = nv16 * lanes16 > range;
        const auto vrange = hn::Set(d16, static_cast<uint16_t>(range));
        const bool leaving = y + ry + 1 <= height - 1;
        const bool entering = y - ry >= 0;
        if (leaving && entering) {
            update.template operator()<true, true>(y - ry, y + ry + 1, range);
        } else if (leaving) {
            update.template operator()<false, true>(-1, y + ry + 1, range);
        } else if (entering) {
            update.template operator()<true, false>(y - ry, -1, range);
        }
        for (int v = 0; v < nv16; ++v) {
            hn::Store(hn::Zero(d16), d16, acc + static_cast<std::ptrdiff_t>(v) * lanes16);
        }
        for (int x = 0; x < std::min(rx, width); ++x) {
            const uint16_t* cs = col + static_cast<size_t>(x) * slot;
            for (int v = 0; v < nv16; ++v) {
                const int o = v * lanes16;
                hn::Store(hn::Add(hn::Load(d16, acc + o), hn::Load(d16, cs + o)), d16, acc + o);
            }
        }
        for (int x = 0; x < width; ++x) {
            const int xin = x + rx;
            const int xout = x - rx - 1;
            const uint16_t* cin = xin < width ? col + static_cast<size_t>(xin) * slot : nullptr;
            const uint16_t* cout = xout >= 0 ? col + static_cast<size_t>(xout) * slot : nullptr;
            uint16_t* out = sums + static_cast<size_t>(x) * slot;
            auto vbest = vmax16;
            for (int v = 0; v < nv16; ++v) {
                const int o = v * lanes16;
                auto a = hn::Load(d16, acc + o);
                if (cin != nullptr) {
                    a = hn::Add(a, hn::Load(d16, cin + o));
                }
                if (cout != nullptr) {
                    a = hn::Sub(a, hn::Load(d16, cout + o));
                }
                hn::Store(a, d16, acc + o);
                hn::Store(a, d16, out + o);
                if (v == nv16 - 1 && mask_last) {
                    a = hn::IfThenElse(hn::Lt(hn::Iota(d16, o), vrange), a, vmax16);
                }
                vbest = hn::Min(vbest, a);
            }
            row_min[x] = MinU16(d16, vbest);
        }
        WtaRow<uint16_t>(j, y, sums, range, row_min, /*saturated_past_range=*/false);
    };
    for (int y = height - 1; y >= 0; --y) {
#if HWY_TARGET != HWY_SCALAR
        const int range = j.row_disp[y];
        const int nvec = (range + lanes - 1) / lanes;
        const int nv = nvec16(range) == 2 * nvec ? nvec : 0;
        const bool leaving = y + ry + 1 <= height - 1;
        const bool entering = y - ry >= 0;
        const bool mask_last = 2 * nvec * lanes16 > range;
        // The common vector counts as constants, so that their rows compile to straight-line code.
        auto fused_row = [&]<int NV>() {
            if (leaving && entering) {
                fused.template operator()<NV, true, true>(y - ry, y + ry + 1, range, mask_last);
            } else if (leaving) {
                fused.template operator()<NV, false, true>(-1, y + ry + 1, range, mask_last);
            } else if (entering) {
                fused.template operator()<NV, true, false>(y - ry, -1, range, mask_last);
            } else {
                fused.template operator()<NV, false, false>(-1, -1, range, mask_last);
            }
            FinishRow<uint16_t>(j, y, sums, range, /*saturated_past_range=*/false);
        };
        switch (nv) {
        case 1: fused_row.template operator()<1>(); continue;
        case 2: fused_row.template operator()<2>(); continue;
        case 4: fused_row.template operator()<4>(); continue;
        default: break;
        }
#endif
        row(y);
    }
}

} // namespace

void Match(const MatchJob& j)
{
    if (j.aggregation == 0) {
        // Census 5x5 gives 3 byte planes (24 bits), 9x7 gives 8 (62 bits).
        switch (j.planes) {
        case 3: BoxPass<3>(j); break;
        case 8: BoxPass<8>(j); break;
        default: BoxPass<0>(j); break;
        }
        return;
    }
    uint8_t* sums = static_cast<uint8_t*>(j.sums);
    if (j.aggregation == 2) {
        SgmPass<true, true>(j, sums);
        SgmPass<false, true>(j, sums);
    } else {
        SgmPass<true, false>(j, sums);
        SgmPass<false, false>(j, sums);
    }
}

} // namespace HWY_NAMESPACE
} // namespace ocellus::stereo_simd
HWY_AFTER_NAMESPACE();

#if HWY_ONCE
namespace ocellus::stereo_simd {

HWY_EXPORT(CensusPlanes);
HWY_EXPORT(Match);
HWY_EXPORT(TargetId);

void census_planes(const uint8_t* padded, size_t padded_stride, int width, int height, int window_width,
    int window_height, uint8_t* planes, size_t stride, size_t plane_size)
{
    HWY_DYNAMIC_DISPATCH(CensusPlanes)
    (padded, padded_stride, width, height, window_width, window_height, planes, stride, plane_size);
}

void match(const MatchJob& job)
{
    HWY_DYNAMIC_DISPATCH(Match)(job);
}

const char* target_name()
{
    return hwy::TargetName(HWY_DYNAMIC_DISPATCH(TargetId)());
}

} // namespace ocellus::stereo_simd
#endif
