// SIMD kernels of the colour model, written once with Google Highway (see colour_simd.h). Per-pixel kernel
// weights and mean-shift weights are computed a vector of pixels at a time (the bin lookups of the
// mean-shift weights are gathers); the histogram's scatter-add into bins stays scalar, as no instruction
// set below AVX-512 CD can add conflicting lanes into memory. Sums are single precision within a row and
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

void MeanshiftRow(
    const int32_t* idx, const float* ref, const float* cur, float dx0, float step, int count, double* sw, double* swdx)
{
    const hn::ScalableTag<float> d;
    const hn::RebindToSigned<decltype(d)> di;
    const int lanes = static_cast<int>(hn::Lanes(d));
    const auto zero = hn::Zero(d);
    const auto tiny = hn::Set(d, 1e-30f);
    auto dx = hn::MulAdd(hn::Iota(d, 0.0f), hn::Set(d, step), hn::Set(d, dx0));
    const auto advance = hn::Set(d, step * static_cast<float>(lanes));
    auto acc_w = zero;
    auto acc_wdx = zero;
    // Whole vectors, the last one partly past count: idx holds valid bins (0) up to a multiple of the
    // lanes, and the lanes past count are masked off.
    for (int i = 0; i < count; i += lanes) {
        const auto vi = hn::LoadU(di, idx + i);
        const auto c = hn::GatherIndex(d, cur, vi);
        const auto r = hn::GatherIndex(d, ref, vi);
        const auto live = hn::And(hn::Gt(c, zero), hn::FirstN(d, static_cast<std::size_t>(count - i)));
        const auto w = hn::IfThenElseZero(live, hn::Sqrt(hn::Div(r, hn::Max(c, tiny))));
        acc_w = hn::Add(acc_w, w);
        acc_wdx = hn::MulAdd(w, dx, acc_wdx);
        dx = hn::Add(dx, advance);
    }
    *sw += hn::GetLane(hn::SumOfLanes(d, acc_w));
    *swdx += hn::GetLane(hn::SumOfLanes(d, acc_wdx));
}

} // namespace HWY_NAMESPACE
} // namespace ocellus::mot::colour_simd
HWY_AFTER_NAMESPACE();

#if HWY_ONCE
namespace ocellus::mot::colour_simd {

HWY_EXPORT(Bhattacharyya);
HWY_EXPORT(EpanechnikovRow);
HWY_EXPORT(MeanshiftRow);
HWY_EXPORT(TargetId);

float bhattacharyya(const float* a, const float* b, int n)
{
    return HWY_DYNAMIC_DISPATCH(Bhattacharyya)(a, b, n);
}

float epanechnikov_row(float dx0, float step, float inv_w2, float ry, int count, float* k)
{
    return HWY_DYNAMIC_DISPATCH(EpanechnikovRow)(dx0, step, inv_w2, ry, count, k);
}

void meanshift_row(
    const int32_t* idx, const float* ref, const float* cur, float dx0, float step, int count, double* sw, double* swdx)
{
    HWY_DYNAMIC_DISPATCH(MeanshiftRow)(idx, ref, cur, dx0, step, count, sw, swdx);
}

const char* target_name()
{
    return hwy::TargetName(HWY_DYNAMIC_DISPATCH(TargetId)());
}

} // namespace ocellus::mot::colour_simd
#endif
