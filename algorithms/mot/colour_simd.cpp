// SIMD kernels of the colour model, written once with Google Highway (see colour_simd.h): per-pixel kernel
// weights a vector of pixels at a time, per-bin mean-shift weights a vector of bins at a time, and the
// Bhattacharyya sums. The histogram's scatter-add into bins stays scalar, as no instruction set below
// AVX-512 CD can add conflicting lanes into memory. Kernel sums are single precision within a row and
// accumulated in double across rows.

#undef HWY_TARGET_INCLUDE
#define HWY_TARGET_INCLUDE "mot/colour_simd.cpp"
#include "mot/colour_simd.h"

#include <cmath>
#include <hwy/foreach_target.h> // IWYU pragma: keep
#include <hwy/highway.h>

HWY_BEFORE_NAMESPACE();
namespace ocellus::mot::colour_simd {
namespace HWY_NAMESPACE {
namespace hn = hwy::HWY_NAMESPACE;

int64_t TargetId()
{
    return HWY_TARGET;
}

float Bhattacharyya(const float* a, const float* b, int n)
{
    const hn::ScalableTag<float> d;
    const int lanes = static_cast<int>(hn::Lanes(d));
    auto acc = hn::Zero(d);
    int i = 0;
    for (; i + lanes <= n; i += lanes) {
        acc = hn::Add(acc, hn::Sqrt(hn::Mul(hn::LoadU(d, a + i), hn::LoadU(d, b + i))));
    }
    float s = hn::GetLane(hn::SumOfLanes(d, acc));
    for (; i < n; ++i) {
        s += std::sqrt(a[i] * b[i]);
    }
    return s;
}

float EpanechnikovRow(float dx0, float step, float inv_w2, float ry, int count, float* k)
{
    const hn::ScalableTag<float> d;
    const int lanes = static_cast<int>(hn::Lanes(d));
    const auto vstep = hn::Set(d, step);
    const auto vinv = hn::Set(d, inv_w2);
    const auto one_minus_ry = hn::Set(d, 1.0f - ry);
    const auto zero = hn::Zero(d);
    auto dx = hn::MulAdd(hn::Iota(d, 0.0f), vstep, hn::Set(d, dx0));
    const auto advance = hn::Set(d, step * static_cast<float>(lanes));
    auto acc = zero;
    // Whole vectors, the last one partly past count (k has room up to a multiple of the lanes; those
    // entries are written but neither summed nor used).
    for (int i = 0; i < count; i += lanes) {
        const auto v = hn::Max(zero, hn::NegMulAdd(hn::Mul(dx, dx), vinv, one_minus_ry));
        hn::StoreU(v, d, k + i);
        acc = hn::Add(acc, hn::IfThenElseZero(hn::FirstN(d, static_cast<std::size_t>(count - i)), v));
        dx = hn::Add(dx, advance);
    }
    return hn::GetLane(hn::SumOfLanes(d, acc));
}

void MeanshiftWeights(const float* ref, const float* cur, int n, float* w)
{
    const hn::ScalableTag<float> d;
    const int lanes = static_cast<int>(hn::Lanes(d));
    const auto zero = hn::Zero(d);
    const auto tiny = hn::Set(d, 1e-30f);
    int i = 0;
    for (; i + lanes <= n; i += lanes) {
        const auto c = hn::LoadU(d, cur + i);
        const auto r = hn::LoadU(d, ref + i);
        hn::StoreU(hn::IfThenElseZero(hn::Gt(c, zero), hn::Sqrt(hn::Div(r, hn::Max(c, tiny)))), d, w + i);
    }
    for (; i < n; ++i) {
        w[i] = cur[i] > 0 ? std::sqrt(ref[i] / cur[i]) : 0.0f;
    }
}

} // namespace HWY_NAMESPACE
} // namespace ocellus::mot::colour_simd
HWY_AFTER_NAMESPACE();

#if HWY_ONCE
namespace ocellus::mot::colour_simd {

HWY_EXPORT(Bhattacharyya);
HWY_EXPORT(EpanechnikovRow);
HWY_EXPORT(MeanshiftWeights);
HWY_EXPORT(TargetId);

float bhattacharyya(const float* a, const float* b, int n)
{
    return HWY_DYNAMIC_DISPATCH(Bhattacharyya)(a, b, n);
}

float epanechnikov_row(float dx0, float step, float inv_w2, float ry, int count, float* k)
{
    return HWY_DYNAMIC_DISPATCH(EpanechnikovRow)(dx0, step, inv_w2, ry, count, k);
}

void meanshift_weights(const float* ref, const float* cur, int n, float* w)
{
    HWY_DYNAMIC_DISPATCH(MeanshiftWeights)(ref, cur, n, w);
}

const char* target_name()
{
    return hwy::TargetName(HWY_DYNAMIC_DISPATCH(TargetId)());
}

} // namespace ocellus::mot::colour_simd
#endif
