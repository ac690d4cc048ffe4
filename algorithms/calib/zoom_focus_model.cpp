#include "calib/zoom_focus_model.h"

#include "core/yaml_subset.h"

#include <Eigen/QR>
#include <opencv2/core.hpp>

#include <algorithm>
#include <cmath>

namespace ocellus::calib {

namespace {

constexpr int kMinLutSteps = 2;

double unit(double v, double lo, double hi)
{
    const double c = std::clamp(v, lo, hi);
    return hi > lo ? 2 * (c - lo) / (hi - lo) - 1 : 0.0;
}

// Monomials z^a f^b, a + b <= 3, in the order 1, z, f, z2, zf, f2, z3, z2f, zf2, f3.
std::array<double, kZoomFocusTerms> monomials(double z, double f)
{
    return {1, z, f, z * z, z * f, f * f, z * z * z, z * z * f, z * f * f, f * f * f};
}

std::array<double, kZoomFocusFields> fields(const Intrinsics& in)
{
    return {in.fx_px, in.fy_px, in.cx_px, in.cy_px, in.k1};
}

Intrinsics from_fields(const std::array<double, kZoomFocusFields>& v)
{
    return {v[0], v[1], v[2], v[3], v[4]};
}

} // namespace

bool ZoomFocusModel::valid(std::string* why) const
{
    if (!(zoom_max > zoom_min) || !(focus_max > focus_min)) {
        *why = "zoom/focus model: the ranges must have max > min";
        return false;
    }
    for (const auto& row : coefficients) {
        for (const double c : row) {
            if (!std::isfinite(c)) {
                *why = "zoom/focus model: coefficients must be finite";
                return false;
            }
        }
    }
    return true;
}

Intrinsics ZoomFocusModel::evaluate(double zoom, double focus) const
{
    const std::array<double, kZoomFocusTerms> m = monomials(unit(zoom, zoom_min, zoom_max), unit(focus, focus_min, focus_max));
    std::array<double, kZoomFocusFields> v{};
    for (int k = 0; k < kZoomFocusFields; ++k) {
        for (int t = 0; t < kZoomFocusTerms; ++t) {
            v[static_cast<std::size_t>(k)] += coefficients[static_cast<std::size_t>(k)][static_cast<std::size_t>(t)] * m[static_cast<std::size_t>(t)];
        }
    }
    return from_fields(v);
}

bool fit_zoom_focus(const std::vector<ZoomFocusSample>& samples, ZoomFocusModel* out, std::string* why)
{
    if (static_cast<int>(samples.size()) < kZoomFocusTerms) {
        *why = "zoom/focus fit needs at least " + std::to_string(kZoomFocusTerms) + " settings, have " +
            std::to_string(samples.size());
        return false;
    }
    ZoomFocusModel m;
    m.zoom_min = m.zoom_max = samples[0].zoom;
    m.focus_min = m.focus_max = samples[0].focus;
    for (const ZoomFocusSample& s : samples) {
        if (!s.intrinsics.valid(why)) {
            *why = "zoom/focus sample: " + *why;
            return false;
        }
        m.zoom_min = std::min(m.zoom_min, s.zoom);
        m.zoom_max = std::max(m.zoom_max, s.zoom);
        m.focus_min = std::min(m.focus_min, s.focus);
        m.focus_max = std::max(m.focus_max, s.focus);
    }
    if (!(m.zoom_max > m.zoom_min) || !(m.focus_max > m.focus_min)) {
        *why = "zoom/focus fit: the samples must vary in both zoom and focus";
        return false;
    }
    const auto n = static_cast<Eigen::Index>(samples.size());
    Eigen::MatrixXd A(n, kZoomFocusTerms);
    Eigen::MatrixXd B(n, kZoomFocusFields);
    for (Eigen::Index r = 0; r < n; ++r) {
        const ZoomFocusSample& s = samples[static_cast<std::size_t>(r)];
        const auto mono = monomials(unit(s.zoom, m.zoom_min, m.zoom_max), unit(s.focus, m.focus_min, m.focus_max));
        const auto v = fields(s.intrinsics);
        for (int t = 0; t < kZoomFocusTerms; ++t) {
            A(r, t) = mono[static_cast<std::size_t>(t)];
        }
        for (int k = 0; k < kZoomFocusFields; ++k) {
            B(r, k) = v[static_cast<std::size_t>(k)];
        }
    }
    const Eigen::ColPivHouseholderQR<Eigen::MatrixXd> qr(A);
    if (qr.rank() < kZoomFocusTerms) {
        *why = "zoom/focus fit: the settings do not determine a bivariate cubic (rank " + std::to_string(qr.rank()) +
            " of 10); spread them over a grid";
        return false;
    }
    const Eigen::MatrixXd C = qr.solve(B);
    for (int k = 0; k < kZoomFocusFields; ++k) {
        for (int t = 0; t < kZoomFocusTerms; ++t) {
            m.coefficients[static_cast<std::size_t>(k)][static_cast<std::size_t>(t)] = C(t, k);
        }
    }
    const Eigen::MatrixXd R = A * C - B;
    m.rms_fx_px = std::sqrt(R.col(0).squaredNorm() / static_cast<double>(n));
    m.rms_cx_px = std::sqrt(R.col(2).squaredNorm() / static_cast<double>(n));
    *out = m;
    return true;
}

bool write_zoom_focus_yaml(const std::string& path, const ZoomFocusModel& m, std::string* why)
{
    if (!m.valid(why)) {
        return false;
    }
    try {
        cv::FileStorage fs(path, cv::FileStorage::WRITE | cv::FileStorage::FORMAT_YAML);
        if (!fs.isOpened()) {
            *why = path + ": cannot open for writing";
            return false;
        }
        cv::Mat c(kZoomFocusFields, kZoomFocusTerms, CV_64F);
        for (int k = 0; k < kZoomFocusFields; ++k) {
            for (int t = 0; t < kZoomFocusTerms; ++t) {
                c.at<double>(k, t) = m.coefficients[static_cast<std::size_t>(k)][static_cast<std::size_t>(t)];
            }
        }
        fs << "zoom_min" << m.zoom_min << "zoom_max" << m.zoom_max << "focus_min" << m.focus_min << "focus_max"
           << m.focus_max;
        fs << "layout" << "rows fx fy cx cy k1; columns 1 z f z2 zf f2 z3 z2f zf2 f3; z, f mapped to [-1, 1] over the ranges";
        fs << "coefficients" << c;
        fs.release();
    } catch (const cv::Exception& e) {
        *why = path + ": " + e.what();
        return false;
    }
    return true;
}

bool read_zoom_focus_yaml(const std::string& path, ZoomFocusModel* m, std::string* why)
{
    try {
        cv::FileStorage fs;
        if (!yaml::open_file_storage(path, &fs, why)) {
            return false;
        }
        cv::Mat c;
        fs["coefficients"] >> c;
        if (c.rows != kZoomFocusFields || c.cols != kZoomFocusTerms || fs["zoom_min"].empty() ||
            fs["zoom_max"].empty() || fs["focus_min"].empty() || fs["focus_max"].empty()) {
            *why = path + ": needs zoom_min, zoom_max, focus_min, focus_max and a 5x10 coefficients matrix";
            return false;
        }
        c.convertTo(c, CV_64F);
        ZoomFocusModel r;
        r.zoom_min = static_cast<double>(fs["zoom_min"]);
        r.zoom_max = static_cast<double>(fs["zoom_max"]);
        r.focus_min = static_cast<double>(fs["focus_min"]);
        r.focus_max = static_cast<double>(fs["focus_max"]);
        for (int k = 0; k < kZoomFocusFields; ++k) {
            for (int t = 0; t < kZoomFocusTerms; ++t) {
                r.coefficients[static_cast<std::size_t>(k)][static_cast<std::size_t>(t)] = c.at<double>(k, t);
            }
        }
        if (!r.valid(why)) {
            *why = path + ": " + *why;
            return false;
        }
        *m = r;
    } catch (const std::exception& e) { // cv::Exception, or what OpenCV let through from its parser
        *why = path + ": " + e.what();
        return false;
    }
    return true;
}

bool ZoomFocusLut::configure(const ZoomFocusModel& m, int zoom_steps, int focus_steps, std::string* why)
{
    if (!m.valid(why)) {
        return false;
    }
    if (zoom_steps < kMinLutSteps || focus_steps < kMinLutSteps) {
        *why = "zoom/focus look-up table needs at least 2 steps per axis";
        return false;
    }
    model_ = m;
    nz_ = zoom_steps;
    nf_ = focus_steps;
    table_.assign(static_cast<std::size_t>(nz_) * static_cast<std::size_t>(nf_), {});
    for (int iz = 0; iz < nz_; ++iz) {
        for (int jf = 0; jf < nf_; ++jf) {
            const double z = m.zoom_min + (m.zoom_max - m.zoom_min) * iz / (nz_ - 1);
            const double f = m.focus_min + (m.focus_max - m.focus_min) * jf / (nf_ - 1);
            table_[cell(iz, jf)] = fields(m.evaluate(z, f));
        }
    }
    return true;
}

Intrinsics ZoomFocusLut::lookup(double zoom, double focus) const
{
    if (table_.empty()) {
        return {};
    }
    const double gz = (std::clamp(zoom, model_.zoom_min, model_.zoom_max) - model_.zoom_min) /
        (model_.zoom_max - model_.zoom_min) * (nz_ - 1);
    const double gf = (std::clamp(focus, model_.focus_min, model_.focus_max) - model_.focus_min) /
        (model_.focus_max - model_.focus_min) * (nf_ - 1);
    const int iz = std::min(static_cast<int>(gz), nz_ - 2);
    const int jf = std::min(static_cast<int>(gf), nf_ - 2);
    const double az = gz - iz;
    const double af = gf - jf;
    std::array<double, kZoomFocusFields> v{};
    const auto& t00 = table_[cell(iz, jf)];
    const auto& t01 = table_[cell(iz, jf + 1)];
    const auto& t10 = table_[cell(iz + 1, jf)];
    const auto& t11 = table_[cell(iz + 1, jf + 1)];
    for (std::size_t k = 0; k < v.size(); ++k) {
        v[k] = (1 - az) * ((1 - af) * t00[k] + af * t01[k]) + az * ((1 - af) * t10[k] + af * t11[k]);
    }
    return from_fields(v);
}

} // namespace ocellus::calib
