// Self-similar landmark detection, decoding and triangulation; see landmarks.h.

#include "agv/landmarks.h"

// core.hpp (it sorts first) for cv::isAligned: without NEON (Debian armhf's baseline) intrin.hpp falls
// back to intrin_cpp.hpp, which in OpenCV 4.6 calls it without including its declaration.
#include <opencv2/core.hpp>
#include <opencv2/core/hal/intrin.hpp>

#include <algorithm>
#include <cmath>

namespace ocellus::agv {

namespace {

constexpr int kSamples = static_cast<int>(kLandmarkSamples);
constexpr int kSamplesPerOctave = 4;
constexpr double kFirstBarFraction = 1.0 / 8.0; // x_min over the window length (three octaves)
constexpr double kPatternSpan = 7.0; // (x_max - x_min) / x_min
constexpr double kClusterWindowRatio = 1.2;
constexpr float kTieContrast = 0.95F;
constexpr double kClusterOriginFraction = 1.0 / 12.0;
constexpr double kMaxOverlap = 0.3;
constexpr double kCodeRowFrom = 0.2; // code band rows sampled, below the pattern, in pattern heights
constexpr double kCodeRowTo = 0.4;
constexpr double kCellInner = 0.3; // the middle of each code cell is sampled, from 0.3 to 0.7 of it
constexpr int kRefineRows = 5;
constexpr int kFitPasses = 3;
constexpr double kRefineInner = 0.1;
constexpr double kFitWindowTolerance = 0.15;
constexpr double kFitOriginTolerance = 0.08;
constexpr double kRefineScaleFrom = 0.85; // window scales tried: 0.85, 0.86, ..., 1.14
constexpr double kRefineScaleStep = 0.01;
constexpr int kRefineScales = 30;
constexpr double kRefineOriginFraction = 0.08;
constexpr double kRefineOriginStep = 0.5;
constexpr double kMinCodeMargin = 0.2; // each cell must differ from the threshold by this part of the contrast

bool fail(std::string* why, const char* msg)
{
    if (why) {
        *why = msg;
    }
    return false;
}

double row_mean(const cv::Mat& img, int row, double u0, double u1)
{
    const int a = std::max(0, static_cast<int>(std::lround(u0)));
    const int b = std::min(img.cols - 1, static_cast<int>(std::lround(u1)));
    if (row < 0 || row >= img.rows || b < a) {
        return -1.0;
    }
    const uint8_t* p = img.ptr<uint8_t>(row);
    double s = 0.0;
    for (int u = a; u <= b; ++u) {
        s += p[u];
    }
    return s / (b - a + 1);
}

// Signed contrast between opposite bars of the pattern with origin u0 (samples at `off`), and whether
// it passes: contrast >= min and the similar samples (an octave apart) differ by little.
} // namespace

bool LandmarkDetector::overlap(const Hit& a, const Hit& b)
{
    const double a0 = a.origin + a.window_px * kFirstBarFraction;
    const double a1 = a.origin + a.window_px;
    const double b0 = b.origin + b.window_px * kFirstBarFraction;
    const double b1 = b.origin + b.window_px;
    return std::min(a1, b1) - std::max(a0, b0) > kMaxOverlap * std::min(a1 - a0, b1 - b0);
}

float LandmarkDetector::pattern_score(
    const uint8_t* I, int u0, const std::array<int, kLandmarkSamples>& off, bool* pass) const
{
    *pass = false;
    // Early out, most origins: the second bar must be brighter than the first and the third by half the
    // minimum contrast.
    const int b1 = I[u0 + off[2]];
    const int half_min = static_cast<int>(0.5 * p_.min_contrast);
    if (b1 - I[u0 + off[1]] < half_min || b1 - I[u0 + off[4]] < half_min) {
        return 0.0F;
    }
    int g[kSamples];
    for (int k = 0; k < kSamples; ++k) {
        g[k] = I[u0 + off[static_cast<std::size_t>(k)]];
    }
    int signed_sum = 0;
    for (int k = 0; k + 2 < kSamples; ++k) {
        const int d = g[k + 2] - g[k];
        signed_sum += ((k / 2) % 2 == 0) ? d : -d;
    }
    const float contrast = static_cast<float>(signed_sum) / (kSamples - 2);
    if (contrast >= static_cast<float>(p_.min_contrast)) {
        int dissimilar = 0;
        for (int k = 0; k + 4 < kSamples; ++k) {
            dissimilar += std::abs(g[k + 4] - g[k]);
        }
        *pass = static_cast<float>(dissimilar) / (kSamples - 4) <= static_cast<float>(p_.max_dissimilarity) * contrast;
    }
    return contrast;
}

bool LandmarkDesign::valid(std::string* why) const
{
    if (!(width_m > 0.0 && pattern_height_m > 0.0 && code_height_m > 0.0)) {
        return fail(why, "landmark width_m, pattern_height_m and code_height_m must be positive");
    }
    return true;
}

int landmark_paint(const LandmarkDesign& design, int id, double s, double t_m)
{
    if (s < 0.0 || s >= 1.0) {
        return -1;
    }
    const double half = 0.5 * design.pattern_height_m;
    if (t_m >= -half && t_m < half) {
        const int bar = std::min(kLandmarkBars - 1, static_cast<int>(2.0 * std::log2(1.0 + kPatternSpan * s)));
        return (bar % 2 == 0) ? 0 : 1;
    }
    if (t_m >= half && t_m < half + design.code_height_m) {
        const int cell = std::min(kLandmarkCodeCells - 1, static_cast<int>(s * kLandmarkCodeCells));
        if (cell == 0) {
            return 0;
        }
        if (cell == kLandmarkCodeCells - 1) {
            return 1;
        }
        const int bit = (id >> (kLandmarkCodeBits - cell)) & 1;
        return bit ? 0 : 1;
    }
    return -1;
}

bool LandmarkParams::valid(std::string* why) const
{
    if (!design.valid(why)) {
        return false;
    }
    if (row_step_px < 1 || row_step_px > 16) {
        return fail(why, "landmarks row_step_px must be within 1..16");
    }
    if (min_window_px < 16 || max_window_px < min_window_px) {
        return fail(why, "landmarks need 16 <= min_window_px <= max_window_px");
    }
    if (!(window_ratio > 1.01 && window_ratio < 2.0)) {
        return fail(why, "landmarks window_ratio must be within (1.01, 2)");
    }
    if (!(min_contrast > 0.0) || !(max_dissimilarity > 0.0 && max_dissimilarity < 1.0)) {
        return fail(why, "landmarks min_contrast must be positive and max_dissimilarity within (0, 1)");
    }
    if (min_rows < 1 || max_hits < 1 || max_landmarks < 1) {
        return fail(why, "landmarks min_rows, max_hits and max_landmarks must be positive");
    }
    if (!(min_width_ratio > 0.0 && max_width_ratio > min_width_ratio)) {
        return fail(why, "landmarks need 0 < min_width_ratio < max_width_ratio");
    }
    return true;
}

bool LandmarkDetector::configure(const StereoCamera& cam, const LandmarkParams& params, std::string* why)
{
    if (!cam.valid(why) || !params.valid(why)) {
        return false;
    }
    cam_ = cam;
    p_ = params;
    windows_px_.clear();
    offsets_.clear();
    // Window lengths min, min r, min r^2, ... up to max; valid() keeps r > 1, so this ends.
    double L = params.min_window_px;
    while (L <= params.max_window_px) {
        windows_px_.push_back(static_cast<int>(std::lround(L)));
        std::array<int, kSamples> off{};
        for (int k = 0; k < kSamples; ++k) {
            off[static_cast<std::size_t>(k)] = static_cast<int>(
                std::lround(L * kFirstBarFraction * std::exp2((k + 0.5) / kSamplesPerOctave)));
        }
        offsets_.push_back(off);
        L *= params.window_ratio;
    }
    hits_.clear();
    hits_.reserve(static_cast<std::size_t>(params.max_hits));
    clusters_.clear();
    clusters_.reserve(static_cast<std::size_t>(params.max_hits));
    hit_cluster_.assign(static_cast<std::size_t>(params.max_hits), -1);
    order_.clear();
    order_.reserve(static_cast<std::size_t>(params.max_hits));
    row_hits_.clear();
    row_hits_.reserve(static_cast<std::size_t>(cam.width_px) * windows_px_.size());
    scratch_.assign(static_cast<std::size_t>(cam.width_px) * static_cast<std::size_t>(cam.height_px), 0.0F);
    found_.clear();
    found_.reserve(static_cast<std::size_t>(params.max_landmarks));
    return true;
}

namespace {

// Pattern test with interpolated samples: signed contrast and dissimilarity of one row.
// `inner`: where in each bar (in log space) its two samples sit, inner and 1 - inner; 0.25 tolerates a
// scale error of 1/8 octave, smaller values locate the pattern more sharply.
bool sample_row(const cv::Mat& left, int row, double origin, double L, double* contrast, double* dissimilarity,
    double inner = 0.25)
{
    const uint8_t* I = left.ptr<uint8_t>(row);
    double g[kSamples];
    for (int k = 0; k < kSamples; ++k) {
        const double in_bar = (k % 2 == 0) ? inner : 1.0 - inner;
        const int bar = k / 2;
        const double x = origin + L * kFirstBarFraction * std::exp2(0.5 * (bar + in_bar));
        const int xi = static_cast<int>(std::floor(x));
        if (xi < 0 || xi + 1 >= left.cols) {
            return false;
        }
        const double t = x - xi;
        g[k] = (1.0 - t) * I[xi] + t * I[xi + 1];
    }
    double c = 0.0;
    for (int k = 0; k + 2 < kSamples; ++k) {
        const double d = g[k + 2] - g[k];
        c += ((k / 2) % 2 == 0) ? d : -d;
    }
    double s = 0.0;
    for (int k = 0; k + 4 < kSamples; ++k) {
        s += std::abs(g[k + 4] - g[k]);
    }
    *contrast = c / (kSamples - 2);
    *dissimilarity = s / (kSamples - 4);
    return true;
}

} // namespace

LandmarkDetector::Model LandmarkDetector::fit_model(int cluster) const
{
    // Weighted least squares origin(row) and window(row) over the cluster's hits: a floor pattern seen
    // off-axis is slanted and foreshortened, so both change linearly along the rows. Hits far from the
    // first fit (the bar code below can pass for a pattern of another size) are dropped and the fit
    // repeated.
    Model m;
    for (int pass = 0; pass < kFitPasses; ++pass) {
        double n = 0.0;
        double sr = 0.0;
        double srr = 0.0;
        double so = 0.0;
        double sro = 0.0;
        double sl = 0.0;
        double srl = 0.0;
        for (std::size_t i = 0; i < hits_.size(); ++i) {
            if (hit_cluster_[i] != cluster) {
                continue;
            }
            const double r = hits_[i].row;
            const double o = hits_[i].origin;
            const double l = hits_[i].window_px;
            if (pass > 0
                && (std::abs(l / m.window_at(r) - 1.0) > kFitWindowTolerance
                    || std::abs(o - m.origin_at(r)) > std::max(2.0, kFitOriginTolerance * l))) {
                continue;
            }
            const double w = static_cast<double>(hits_[i].contrast) * hits_[i].contrast;
            n += w;
            sr += w * r;
            srr += w * r * r;
            so += w * o;
            sro += w * r * o;
            sl += w * l;
            srl += w * r * l;
        }
        if (n <= 0.0) {
            break;
        }
        Model f;
        f.row_mid = sr / n;
        const double var = srr / n - f.row_mid * f.row_mid;
        f.origin = so / n;
        f.window_px = sl / n;
        if (var > 1.0) {
            f.origin_per_row = (sro / n - f.row_mid * f.origin) / var;
            f.window_per_row = (srl / n - f.row_mid * f.window_px) / var;
        }
        m = f;
    }
    return m;
}

void LandmarkDetector::refine(const cv::Mat& left, const Cluster& c, Model* m) const
{
    const Model m0 = *m;
    double best = -1e30;
    const double o_range = std::max(2.0, m0.window_px * kRefineOriginFraction);
    // The scale is accumulated step by step, as the detector was tuned with; the origin offsets are exact.
    double scale = kRefineScaleFrom;
    for (int si = 0; si < kRefineScales; ++si, scale += kRefineScaleStep) {
        for (int oi = 0;; ++oi) {
            const double delta = -o_range + oi * kRefineOriginStep;
            if (delta > o_range) {
                break;
            }
            Model t = m0;
            t.origin += delta;
            t.window_px *= scale;
            t.window_per_row *= scale;
            double score = 0.0;
            for (int i = 0; i < kRefineRows; ++i) {
                const int row = c.first_row + (c.last_row - c.first_row) * (2 * i + 1) / (2 * kRefineRows);
                double contrast = 0.0;
                double dissimilarity = 0.0;
                if (sample_row(left, row, t.origin_at(row), t.window_at(row), &contrast, &dissimilarity,
                        kRefineInner)) {
                    score += std::max(0.0, contrast - dissimilarity);
                }
            }
            if (score > best) {
                best = score;
                *m = t;
            }
        }
    }
}

bool LandmarkDetector::decode(const cv::Mat& left, int cluster, LandmarkDetection* out) const
{
    const Cluster& c = clusters_[static_cast<std::size_t>(cluster)];
    Model m = fit_model(cluster);
    refine(left, c, &m);
    // The band: the longest run of rows that pass with the refined model (a cluster can run on into the
    // bar code, whose cells can pass for a pattern of another size).
    int run_first = -1;
    int run_last = -1;
    int best_first = -1;
    int best_last = -1;
    int best_rows = 0;
    int run_rows = 0;
    for (int row = c.first_row; row <= c.last_row; row += p_.row_step_px) {
        double contrast = 0.0;
        double dissimilarity = 0.0;
        const bool pass = sample_row(left, row, m.origin_at(row), m.window_at(row), &contrast, &dissimilarity)
            && contrast >= p_.min_contrast && dissimilarity <= p_.max_dissimilarity * contrast;
        if (pass) {
            if (run_first < 0 || row - run_last > 2 * p_.row_step_px) {
                run_first = row;
                run_rows = 0;
            }
            run_last = row;
            ++run_rows;
            if (run_rows > best_rows) {
                best_rows = run_rows;
                best_first = run_first;
                best_last = run_last;
            }
        }
    }
    if (best_rows < p_.min_rows) {
        return false;
    }
    auto u_left = [&](double row) { return m.origin_at(row) + m.window_at(row) * kFirstBarFraction; };
    auto u_right = [&](double row) { return m.origin_at(row) + m.window_at(row); };
    // Dark and bright levels from the band's middle row, at the bar centres.
    const int mid = (best_first + best_last) / 2;
    const double w_mid = u_right(mid) - u_left(mid);
    constexpr int kBarsPerShade = kLandmarkBars / 2; // dark bars, and bright ones
    double dark = 0.0;
    double bright = 0.0;
    for (int b = 0; b < kLandmarkBars; ++b) {
        const double x0 = std::exp2(0.5 * b);
        const double x1 = std::exp2(0.5 * (b + 1));
        const double s0 = (x0 + 0.25 * (x1 - x0) - 1.0) / kPatternSpan;
        const double s1 = (x0 + 0.75 * (x1 - x0) - 1.0) / kPatternSpan;
        const double v = row_mean(left, mid, u_left(mid) + s0 * w_mid, u_left(mid) + s1 * w_mid);
        (b % 2 == 0 ? dark : bright) += v / kBarsPerShade;
    }
    const double contrast = bright - dark;
    if (contrast < p_.min_contrast) {
        return false;
    }
    const double threshold = 0.5 * (dark + bright);
    const double h = best_last - best_first + p_.row_step_px;
    const int r0 = best_last + static_cast<int>(std::lround(kCodeRowFrom * h));
    const int r1 = best_last + static_cast<int>(std::lround(kCodeRowTo * h));
    if (r1 >= left.rows) {
        return false;
    }
    int id = 0;
    for (int cell = 0; cell < kLandmarkCodeCells; ++cell) {
        double sum = 0.0;
        int n = 0;
        for (int r = r0; r <= r1; ++r) {
            const double ul = u_left(r);
            const double w = u_right(r) - ul;
            const double v = row_mean(left, r, ul + (cell + kCellInner) / kLandmarkCodeCells * w,
                ul + (cell + 1.0 - kCellInner) / kLandmarkCodeCells * w);
            if (v >= 0.0) {
                sum += v;
                ++n;
            }
        }
        if (n == 0) {
            return false;
        }
        const double v = sum / n;
        if (std::abs(v - threshold) < kMinCodeMargin * contrast) {
            return false;
        }
        const bool is_dark = v < threshold;
        if ((cell == 0 && !is_dark) || (cell == kLandmarkCodeCells - 1 && is_dark)) {
            return false;
        }
        if (cell > 0 && cell < kLandmarkCodeCells - 1) {
            id = (id << 1) | (is_dark ? 1 : 0);
        }
    }
    out->id = id;
    out->u_left_px = u_left(mid);
    out->u_right_px = u_right(mid);
    out->row_top_px = best_first;
    out->row_bottom_px = best_last;
    out->contrast = contrast;
    return true;
}

std::span<const LandmarkDetection> LandmarkDetector::process(const cv::Mat& left, const cv::Mat& disparity_q4,
    const cv::Mat& valid)
{
    found_.clear();
    hits_.clear();
    clusters_.clear();
    if (left.type() != CV_8UC1 || left.cols != cam_.width_px || left.rows != cam_.height_px) {
        return {};
    }
    const bool triangulate = !disparity_q4.empty() && disparity_q4.type() == CV_16SC1
        && disparity_q4.size() == left.size() && valid.type() == CV_8UC1 && valid.size() == left.size();
    const int width = left.cols;
    const auto n_windows = static_cast<int>(windows_px_.size());
#if CV_SIMD128
    const int half_min = static_cast<int>(0.5 * p_.min_contrast);
    const cv::v_uint8x16 v_half = cv::v_setall_u8(static_cast<uint8_t>(std::clamp(half_min, 0, 255)));
    // pattern_score passes a signed sum S when S / 10 >= min_contrast in float: S >= 10 min_contrast - 1
    // keeps every such S whatever the rounding (|S| <= 10 * 255 fits int16).
    const auto contrast_bound = static_cast<int16_t>(
        std::clamp(static_cast<int>(std::floor((kSamples - 2) * p_.min_contrast)) - 1, -32768, 32767));
#endif
    // 1. Row hits: the best origin of every run of passing origins, for every window; then, within the
    // row, the strongest of overlapping hits only (a pattern passes for a few neighbouring windows).
    for (int row = 0; row < left.rows && static_cast<int>(hits_.size()) < p_.max_hits; row += p_.row_step_px) {
        const uint8_t* I = left.ptr<uint8_t>(row);
        row_hits_.clear();
        for (int wi = 0; wi < n_windows; ++wi) {
            const auto& off = offsets_[static_cast<std::size_t>(wi)];
            const int u_begin = -off[0];
            const int u_end = width - 1 - off[kSamples - 1];
            bool in_run = false;
            int run_best = 0;
            int run_best_last = 0;
            float run_contrast = 0.0F;
            // The early-out test of pattern_score() for a whole vector of origins at a time; runs of
            // origins that all fail it are skipped (ending an open run, as a failing origin does).
            // Then the signed contrast, as the sum of the samples weighted by (-1 -1 2 2 -2 -2 2 2 -2 -2 1 1)
            // (pattern_score's sum of opposite-bar differences), against a bound one below the exact one;
            // origins that pass both go to pattern_score(), which decides.
#if CV_SIMD128
            uint32_t candidates = 0; // bit i: origin chunk_begin + i passed the vector tests
            int chunk_begin = u_begin;
#endif
            for (int u0 = u_begin; u0 <= u_end + 1; ++u0) {
#if CV_SIMD128
                constexpr int kLanes = 16;
                if ((u0 - u_begin) % kLanes == 0) {
                    candidates = 0xFFFFU;
                    chunk_begin = u0;
                }
                if ((u0 - u_begin) % kLanes == 0 && u0 + kLanes - 1 <= u_end) {
                    // Sample k of the 16 origins from u0 on: I + u0 + off[k], u0 + off[k] >= 0.
                    auto at = [&](int k) { return I + (u0 + off[static_cast<std::size_t>(k)]); };
                    const cv::v_uint8x16 b = cv::v_load(at(2));
                    // Saturating differences: bar 2 brighter than bars 1 and 3 by half the minimum contrast.
                    const cv::v_uint8x16 ok = (b - cv::v_load(at(1)) >= v_half) & (b - cv::v_load(at(4)) >= v_half);
                    int mask = cv::v_check_any(ok) ? cv::v_signmask(ok) : 0;
                    if (mask != 0) {
                        cv::v_int16x8 lo = cv::v_setzero_s16();
                        cv::v_int16x8 hi = cv::v_setzero_s16();
                        for (int k = 0; k < kSamples; ++k) {
                            static constexpr int kWeight[kSamples] = {-1, -1, 2, 2, -2, -2, 2, 2, -2, -2, 1, 1};
                            cv::v_uint16x8 a;
                            cv::v_uint16x8 c;
                            cv::v_expand(cv::v_load(at(k)), a, c);
                            const cv::v_int16x8 w = cv::v_setall_s16(static_cast<int16_t>(kWeight[k]));
                            lo += cv::v_reinterpret_as_s16(a) * w;
                            hi += cv::v_reinterpret_as_s16(c) * w;
                        }
                        const cv::v_int16x8 bound = cv::v_setall_s16(contrast_bound);
                        const cv::v_uint8x16 strong = cv::v_pack(cv::v_reinterpret_as_u16(lo >= bound),
                            cv::v_reinterpret_as_u16(hi >= bound));
                        mask &= cv::v_signmask(strong);
                    }
                    candidates = static_cast<uint32_t>(mask);
                    if (mask == 0) {
                        if (in_run) {
                            if (row_hits_.size() < row_hits_.capacity()) {
                                row_hits_.push_back({row, 0.5F * static_cast<float>(run_best + run_best_last),
                                    static_cast<float>(windows_px_[static_cast<std::size_t>(wi)]), run_contrast});
                            }
                            in_run = false;
                            run_contrast = 0.0F;
                        }
                        u0 += kLanes - 1;
                        continue;
                    }
                }
#endif
                bool pass = false;
                float contrast = 0.0F;
                bool candidate = true;
#if CV_SIMD128
                candidate = ((candidates >> (u0 - chunk_begin)) & 1U) != 0;
#endif
                if (u0 <= u_end && candidate) {
                    contrast = pattern_score(I, u0, off, &pass);
                }
                if (pass) {
                    in_run = true;
                    if (contrast > run_contrast) {
                        run_contrast = contrast;
                        run_best = u0;
                        run_best_last = u0;
                    } else if (contrast == run_contrast && run_best_last == u0 - 1) {
                        run_best_last = u0; // a plateau of equal contrast: its middle is the origin
                    }
                } else if (in_run) {
                    if (row_hits_.size() < row_hits_.capacity()) {
                        row_hits_.push_back({row, 0.5F * static_cast<float>(run_best + run_best_last),
                            static_cast<float>(windows_px_[static_cast<std::size_t>(wi)]), run_contrast});
                    }
                    in_run = false;
                    run_contrast = 0.0F;
                }
            }
        }
        std::sort(row_hits_.begin(), row_hits_.end(), [](const Hit& a, const Hit& b) { return a.contrast > b.contrast; });
        // Strongest first; a kept hit takes the mean origin and the geometric mean window of the hits it
        // covers that are nearly as strong (at large scales several windows pass equally well).
        const std::size_t first_of_row = hits_.size();
        for (std::size_t i = 0; i < row_hits_.size(); ++i) {
            Hit h = row_hits_[i];
            if (h.contrast <= 0.0F) {
                continue; // absorbed
            }
            bool covered = false;
            for (std::size_t j = first_of_row; j < hits_.size() && !covered; ++j) {
                covered = overlap(h, hits_[j]);
            }
            if (covered) {
                continue;
            }
            double n = 0.0;
            double so = 0.0;
            double slog = 0.0;
            for (std::size_t j = i; j < row_hits_.size(); ++j) {
                Hit& o = row_hits_[j];
                if (o.contrast >= kTieContrast * h.contrast && overlap(h, o)) {
                    n += 1.0;
                    so += o.origin;
                    slog += std::log(o.window_px);
                    if (j != i) {
                        o.contrast = 0.0F;
                    }
                }
            }
            h.origin = static_cast<float>(so / n);
            h.window_px = static_cast<float>(std::exp(slog / n));
            if (static_cast<int>(hits_.size()) < p_.max_hits) {
                hits_.push_back(h);
            }
        }
    }
    // 2. Group hits of neighbouring rows with the same origin and window length.
    for (std::size_t hi = 0; hi < hits_.size(); ++hi) {
        const Hit& hit = hits_[hi];
        const double L = hit.window_px;
        Cluster* best = nullptr;
        double best_d = 0.0;
        for (Cluster& c : clusters_) {
            if (c.last_row < hit.row - 2 * p_.row_step_px) {
                continue;
            }
            const double cL = c.last_window_px;
            const double co = c.last_origin;
            if (std::max(cL / L, L / cL) > kClusterWindowRatio) {
                continue;
            }
            const double d = std::abs(co - hit.origin);
            if (d > std::max(2.0, kClusterOriginFraction * L)) {
                continue;
            }
            if (!best || d < best_d) {
                best = &c;
                best_d = d;
            }
        }
        hit_cluster_[hi] = best ? static_cast<int>(best - clusters_.data()) : static_cast<int>(clusters_.size());
        if (best) {
            if (best->last_row != hit.row) {
                ++best->rows;
                best->origin_sum += hit.origin;
                best->window_px_sum += L;
            }
            best->last_row = hit.row;
            best->last_origin = hit.origin;
            best->last_window_px = L;
            best->contrast_sum += hit.contrast;
        } else if (clusters_.size() < clusters_.capacity()) {
            clusters_.push_back(
                {hit.row, hit.row, 1, static_cast<double>(hit.origin), L, hit.contrast, L, hit.origin});
        }
    }
    order_.resize(clusters_.size());
    for (std::size_t i = 0; i < order_.size(); ++i) {
        order_[i] = static_cast<int>(i);
    }
    std::sort(order_.begin(), order_.end(), [&](int ia, int ib) {
        const Cluster& a = clusters_[static_cast<std::size_t>(ia)];
        const Cluster& b = clusters_[static_cast<std::size_t>(ib)];
        return a.rows != b.rows ? a.rows > b.rows : a.contrast_sum > b.contrast_sum;
    });
    // 3. Decode, triangulate and check the size, strongest first, without overlaps.
    for (const int ci : order_) {
        const Cluster& c = clusters_[static_cast<std::size_t>(ci)];
        if (c.rows < p_.min_rows || static_cast<int>(found_.size()) >= p_.max_landmarks) {
            continue;
        }
        LandmarkDetection det;
        if (!decode(left, ci, &det)) {
            continue;
        }
        bool overlaps = false;
        for (const LandmarkDetection& f : found_) {
            const double ix = std::min(f.u_right_px, det.u_right_px) - std::max(f.u_left_px, det.u_left_px);
            const double iy = std::min(f.row_bottom_px, det.row_bottom_px) - std::max(f.row_top_px, det.row_top_px) + 1.0;
            const double area = (det.u_right_px - det.u_left_px) * (det.row_bottom_px - det.row_top_px + 1.0);
            if (ix > 0.0 && iy > 0.0 && ix * iy > kMaxOverlap * area) {
                overlaps = true;
                break;
            }
        }
        if (overlaps) {
            continue;
        }
        if (triangulate) {
            int n = 0;
            for (int r = det.row_top_px; r <= det.row_bottom_px; r += p_.row_step_px) {
                const int16_t* d = disparity_q4.ptr<int16_t>(r);
                const uint8_t* ok = valid.ptr<uint8_t>(r);
                for (int u = std::max(0, static_cast<int>(det.u_left_px));
                     u <= std::min(width - 1, static_cast<int>(det.u_right_px)); u += 2) {
                    if (ok[u] && d[u] > 0) {
                        scratch_[static_cast<std::size_t>(n++)] = d[u] / 16.0F;
                    }
                }
            }
            if (n == 0) {
                continue;
            }
            std::nth_element(scratch_.begin(), scratch_.begin() + n / 2, scratch_.begin() + n);
            det.disparity_px = scratch_[static_cast<std::size_t>(n / 2)];
            const double z = cam_.depth_m(det.disparity_px);
            det.width_m = (det.u_right_px - det.u_left_px) * z / cam_.f_px;
            const double ratio = det.width_m / p_.design.width_m;
            if (ratio < p_.min_width_ratio || ratio > p_.max_width_ratio) {
                continue;
            }
            const double uc = 0.5 * (det.u_left_px + det.u_right_px);
            const double vc = 0.5 * (det.row_top_px + det.row_bottom_px);
            det.p_vehicle_m = cam_.cam_to_vehicle(cam_.pixel_to_cam(uc, vc, det.disparity_px));
            det.range_m = std::hypot(det.p_vehicle_m[0], det.p_vehicle_m[1]);
            det.bearing_rad = std::atan2(det.p_vehicle_m[1], det.p_vehicle_m[0]);
        }
        found_.push_back(det);
    }
    return found_;
}

} // namespace ocellus::agv
