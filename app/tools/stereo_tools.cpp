// Stereo pairs, methods and error measures for the host tools (see stereo_tools.h). The OpenCV methods
// use the settings of OpenCV's own stereo_match sample, scaled to the disparity range.

#include "tools/stereo_tools.h"

#include "core/latency.h"

#include <opencv2/calib3d.hpp>
#include <opencv2/core/utility.hpp>
#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>
#include <opencv2/stereo.hpp>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <cstring>
#include <ctime>
#include <fstream>

namespace ocellus::tools {

const char* const kAloeLeft = "/usr/share/doc/opencv-doc/examples/data/aloeL.jpg";
const char* const kAloeRight = "/usr/share/doc/opencv-doc/examples/data/aloeR.jpg";
const char* const kAloeGt = "/usr/share/doc/opencv-doc/examples/data/aloeGT.png";

namespace {

bool fail(std::string* why, const std::string& what)
{
    if (why != nullptr) {
        *why = what;
    }
    return false;
}

// Portable float map: "Pf" (one channel), width height, scale (< 0: little endian), rows bottom up.
bool read_pfm(const std::string& path, cv::Mat* out, std::string* why)
{
    std::ifstream in(path, std::ios::binary);
    if (!in) {
        return fail(why, "cannot open " + path);
    }
    std::string magic;
    int w = 0;
    int h = 0;
    double scale = 0;
    in >> magic >> w >> h >> scale;
    in.get();
    if ((magic != "Pf" && magic != "PF") || w <= 0 || h <= 0 || scale == 0) {
        return fail(why, path + " is not a PFM file");
    }
    const int channels = magic == "PF" ? 3 : 1;
    std::vector<float> row(static_cast<size_t>(w) * channels);
    out->create(h, w, CV_32FC1);
    const bool swap = scale > 0; // big endian data on a little-endian host
    for (int y = h - 1; y >= 0; --y) {
        in.read(reinterpret_cast<char*>(row.data()), static_cast<std::streamsize>(row.size() * sizeof(float)));
        if (!in) {
            return fail(why, path + " is truncated");
        }
        float* o = out->ptr<float>(y);
        for (int x = 0; x < w; ++x) {
            float v = row[static_cast<size_t>(x) * channels];
            if (swap) {
                uint32_t u;
                std::memcpy(&u, &v, 4);
                u = __builtin_bswap32(u);
                std::memcpy(&v, &u, 4);
            }
            o[x] = std::isfinite(v) && v > 0 ? v : 0.0f;
        }
    }
    return true;
}

class OcellusMethod final : public StereoMethod {
public:
    bool init(const StereoParams& p, int w, int h, std::string* why) { return matcher_.configure(p, w, h, why); }
    void run(const cv::Mat& left, const cv::Mat& right) override
    {
        std::string why;
        if (!matcher_.compute(view_of(left, 0), view_of(right, 0), &why)) {
            std::fprintf(stderr, "ocellus stereo: %s\n", why.c_str());
        }
    }
    void disparity_px(cv::Mat& out) const override
    {
        matcher_.disparity_q4().convertTo(out, CV_32F, 1.0 / 16.0);
        out.setTo(-1.0f, matcher_.validity() == 0);
    }

private:
    StereoMatcher matcher_;
};

// cv::StereoMatcher (calib3d) or cv::stereo::StereoMatcher (contrib), which share no base.
template <class Matcher>
class OpenCvMethod final : public StereoMethod {
public:
    explicit OpenCvMethod(cv::Ptr<Matcher> m) : m_(std::move(m)) { }
    void run(const cv::Mat& left, const cv::Mat& right) override { m_->compute(left, right, raw_); }
    void disparity_px(cv::Mat& out) const override
    {
        if (raw_.type() == CV_16SC1) {
            raw_.convertTo(out, CV_32F, 1.0 / 16.0);
        } else {
            raw_.convertTo(out, CV_32F);
        }
        out.setTo(-1.0f, out < 0.0f);
    }

private:
    cv::Ptr<Matcher> m_;
    cv::Mat raw_;
};

} // namespace

bool load_stereo_case(const std::string& left, const std::string& right, const std::string& gt, double gt_scale,
    const std::string& mask, cv::Size size, StereoCase* out, std::string* why)
{
    cv::Mat l = cv::imread(left, cv::IMREAD_GRAYSCALE);
    cv::Mat r = cv::imread(right, cv::IMREAD_GRAYSCALE);
    if (l.empty() || r.empty()) {
        return fail(why, "cannot read " + (l.empty() ? left : right));
    }
    if (l.size() != r.size()) {
        return fail(why, left + " and " + right + " differ in size");
    }
    cv::Mat g;
    const bool pfm = gt.size() > 4 && gt.compare(gt.size() - 4, 4, ".pfm") == 0;
    if (pfm) {
        if (!read_pfm(gt, &g, why)) {
            return false;
        }
    } else {
        cv::Mat raw = cv::imread(gt, cv::IMREAD_UNCHANGED);
        if (raw.empty() || raw.channels() != 1) {
            return fail(why, "cannot read " + gt + " as a one-channel disparity image");
        }
        raw.convertTo(g, CV_32F, 1.0 / gt_scale);
    }
    if (g.size() != l.size()) {
        return fail(why, gt + " is not of the images' size");
    }
    cv::Mat m;
    if (!mask.empty()) {
        m = cv::imread(mask, cv::IMREAD_GRAYSCALE);
        if (m.size() != l.size()) {
            return fail(why, "cannot read " + mask + " as a mask of the images' size");
        }
    } else {
        m = cv::Mat(l.size(), CV_8UC1, cv::Scalar(255));
    }
    if (size.width <= 0 || size.height <= 0) {
        size = l.size();
    }
    const double sx = static_cast<double>(size.width) / l.cols;
    if (size != l.size()) {
        cv::resize(l, out->left, size, 0, 0, cv::INTER_AREA);
        cv::resize(r, out->right, size, 0, 0, cv::INTER_AREA);
        cv::resize(g, out->gt_px, size, 0, 0, cv::INTER_NEAREST);
        cv::resize(m, out->mask, size, 0, 0, cv::INTER_NEAREST);
        out->gt_px *= sx;
    } else {
        out->left = l;
        out->right = r;
        out->gt_px = g;
        out->mask = m;
    }
    out->size_name = std::to_string(size.width) + "x" + std::to_string(size.height);
    return true;
}

StereoParams ocellus_method_params(const std::string& name, int num_disparities)
{
    StereoParams p;
    p.num_disparities = num_disparities;
    if (name == "ocellus_wta") {
        p.aggregation = StereoAggregation::Box;
    } else if (name == "ocellus_sgm8") {
        p.aggregation = StereoAggregation::Sgm8;
    } else if (name == "ocellus_sgm4_nolr") {
        p.lr_check = false;
    } else if (name == "ocellus_sgm4_half") {
        p.half_resolution = true;
    } else if (name == "ocellus_sgm4_rowrange") {
        // The default AGV geometry (camera 0.5 m up, 0.2 rad down, f 500 px at 640 columns, B 0.12 m):
        // for timing only, Aloe is no floor scene.
        p.row_range.enabled = true;
    }
    return p;
}

std::unique_ptr<StereoMethod> make_stereo_method(
    const std::string& name, int width, int height, int num_disparities, std::string* why)
{
    if (name.rfind("ocellus_", 0) == 0) {
        if (name != "ocellus_wta" && name != "ocellus_sgm4" && name != "ocellus_sgm4_nolr" && name != "ocellus_sgm8" &&
            name != "ocellus_sgm4_half" && name != "ocellus_sgm4_rowrange") {
            fail(why, "unknown method " + name);
            return nullptr;
        }
        auto m = std::make_unique<OcellusMethod>();
        StereoParams p = ocellus_method_params(name, num_disparities);
        p.row_range.focal_px *= width / 640.0;
        if (!m->init(p, width, height, why)) {
            return nullptr;
        }
        return m;
    }
    const int nd = (num_disparities + 15) / 16 * 16;
    if (name == "cv_bm") {
        auto bm = cv::StereoBM::create(nd, 9);
        bm->setPreFilterCap(31);
        bm->setTextureThreshold(10);
        bm->setUniquenessRatio(15);
        bm->setSpeckleWindowSize(100);
        bm->setSpeckleRange(32);
        bm->setDisp12MaxDiff(1);
        return std::make_unique<OpenCvMethod<cv::StereoMatcher>>(bm);
    }
    if (name == "cv_sgbm" || name == "cv_sgbm_3way") {
        constexpr int kBlock = 5;
        auto sgbm = cv::StereoSGBM::create(0, nd, kBlock, 8 * kBlock * kBlock, 32 * kBlock * kBlock, 1, 63, 10, 100, 32,
            name == "cv_sgbm" ? cv::StereoSGBM::MODE_SGBM : cv::StereoSGBM::MODE_SGBM_3WAY);
        return std::make_unique<OpenCvMethod<cv::StereoMatcher>>(sgbm);
    }
    if (name == "cv_binary_sgbm") {
        auto b = cv::stereo::StereoBinarySGBM::create(0, nd, 5, 100, 1000, 1, 0, 5, 400, 200);
        return std::make_unique<OpenCvMethod<cv::stereo::StereoMatcher>>(b);
    }
    fail(why, "unknown method " + name);
    return nullptr;
}

namespace {

cv::Mat disparity_colour_map(const cv::Mat& disparity_px, int num_disparities)
{
    cv::Mat grey;
    disparity_px.convertTo(grey, CV_8U, 255.0 / std::max(1, num_disparities));
    cv::Mat colour;
    cv::applyColorMap(grey, colour, cv::COLORMAP_JET);
    colour.setTo(cv::Scalar::all(0), disparity_px <= 0.0f);
    return colour;
}

bool write_png(const std::string& path, const cv::Mat& image, std::string* why)
{
    bool ok = false;
    try {
        ok = cv::imwrite(path, image);
    } catch (const cv::Exception&) {
        ok = false;
    }
    if (!ok) {
        *why = path + ": cannot write the image";
    }
    return ok;
}

} // namespace

bool write_disparity_plots(const cv::Mat& disparity_px, const StereoCase& c, int num_disparities,
    const std::string& prefix, std::string* why)
{
    cv::Mat shown = disparity_px.clone();
    shown.setTo(0.0f, disparity_px < 0.0f);
    if (!write_png(prefix + "_disparity.png", disparity_colour_map(shown, num_disparities), why)) {
        return false;
    }
    const cv::Vec3b kGood(60, 180, 60), kBad1(40, 220, 230), kBad2(30, 140, 250), kBad4(40, 40, 220),
        kMissing(200, 90, 30);
    cv::Mat error(c.gt_px.size(), CV_8UC3, cv::Scalar::all(0));
    for (int y = 0; y < c.gt_px.rows; ++y) {
        const float* g = c.gt_px.ptr<float>(y);
        const float* d = disparity_px.ptr<float>(y);
        const uint8_t* m = c.mask.ptr<uint8_t>(y);
        cv::Vec3b* out = error.ptr<cv::Vec3b>(y);
        for (int x = 0; x < c.gt_px.cols; ++x) {
            if (!(g[x] > 0.0f) || m[x] == 0) {
                continue;
            }
            if (d[x] < 0.0f) {
                out[x] = kMissing;
                continue;
            }
            const double e = std::abs(static_cast<double>(d[x]) - g[x]);
            out[x] = e <= 1.0 ? kGood : e <= 2.0 ? kBad1 : e <= 4.0 ? kBad2 : kBad4;
        }
    }
    return write_png(prefix + "_error.png", error, why);
}

bool write_ground_truth_plot(const StereoCase& c, int num_disparities, const std::string& prefix, std::string* why)
{
    return write_png(prefix + "_gt.png", disparity_colour_map(c.gt_px, num_disparities), why);
}

StereoScore score_disparity(const cv::Mat& disparity_px, const StereoCase& c)
{
    int64_t n = 0;
    int64_t bad1 = 0;
    int64_t bad2 = 0;
    int64_t bad4 = 0;
    int64_t valid = 0;
    int64_t bad2v = 0;
    double err = 0;
    for (int y = 0; y < c.gt_px.rows; ++y) {
        const float* g = c.gt_px.ptr<float>(y);
        const float* d = disparity_px.ptr<float>(y);
        const uint8_t* m = c.mask.ptr<uint8_t>(y);
        for (int x = 0; x < c.gt_px.cols; ++x) {
            if (!(g[x] > 0.0f) || m[x] == 0) {
                continue;
            }
            ++n;
            if (d[x] < 0.0f) {
                ++bad1;
                ++bad2;
                ++bad4;
                continue;
            }
            const double e = std::abs(static_cast<double>(d[x]) - g[x]);
            ++valid;
            err += e;
            bad1 += e > 1.0;
            bad2 += e > 2.0;
            bad4 += e > 4.0;
            bad2v += e > 2.0;
        }
    }
    StereoScore s;
    s.scored_px = n;
    if (n > 0) {
        s.bad1_all = 100.0 * static_cast<double>(bad1) / static_cast<double>(n);
        s.bad2_all = 100.0 * static_cast<double>(bad2) / static_cast<double>(n);
        s.bad4_all = 100.0 * static_cast<double>(bad4) / static_cast<double>(n);
        s.density = static_cast<double>(valid) / static_cast<double>(n);
    }
    if (valid > 0) {
        s.bad2_valid = 100.0 * static_cast<double>(bad2v) / static_cast<double>(valid);
        s.avg_err_px = err / static_cast<double>(valid);
    }
    return s;
}

MethodTimes time_method_ms(StereoMethod& m, const cv::Mat& left, const cv::Mat& right, int repeat)
{
    auto thread_cpu_ms = [] {
        timespec ts {};
        clock_gettime(CLOCK_THREAD_CPUTIME_ID, &ts);
        return static_cast<double>(ts.tv_sec) * 1e3 + static_cast<double>(ts.tv_nsec) * 1e-6;
    };
    m.run(left, right);
    std::vector<double> t;
    std::vector<double> cpu;
    for (int i = 0; i < repeat; ++i) {
        const double c0 = thread_cpu_ms();
        const auto t0 = std::chrono::steady_clock::now();
        m.run(left, right);
        t.push_back(ms_since(t0));
        cpu.push_back(thread_cpu_ms() - c0);
    }
    std::sort(t.begin(), t.end());
    std::sort(cpu.begin(), cpu.end());
    return {t[t.size() / 2], t.front(), cpu[cpu.size() / 2], cpu.front()};
}

} // namespace ocellus::tools
