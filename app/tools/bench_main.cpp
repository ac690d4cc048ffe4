// ocellus-bench: times Ocellus against peers on the same input in one run, single thread.
// Absolute times on shared machines are noisy; compare the ratios.
//
//   ocellus-bench monitor [--input PATH] [--repeat N] --json FILE
//       per-frame image measures: Ocellus's FrameStats + TextureTiles against the same measures made
//       of stock OpenCV calls (cv::mean, cv::Laplacian + cv::meanStdDev, cv::cornerMinEigenVal).
//
//   ocellus-bench stereo [--repeat N] [--only METHOD] --json FILE
//       stereo matching on Middlebury Aloe (opencv-doc) at 640x480 with 112 disparities and at 320x240
//       with 64: Ocellus's matchers against OpenCV's StereoBM and StereoSGBM, keyed
//       <method>@<width>x<height>, each with ms_median, ms_min and their ratios to cv_sgbm and cv_bm of the
//       same size.

#include "camera/replay_camera.h"
#include "core/frame_stats.h"
#include "core/latency.h"
#include "tools/json_out.h"
#include "tools/planar_runner.h"
#include "tools/stereo_tools.h"

#include <opencv2/core/utility.hpp>
#include <opencv2/imgproc.hpp>

#include <algorithm>
#include <chrono>
#include <cstdio>
#include <exception>
#include <string>
#include <vector>

namespace {

constexpr int kExitUsage = 2;
const char* const kDefaultInput = OCELLUS_DEFAULT_RECORDING;

double median(std::vector<double> v)
{
    if (v.empty()) {
        return 0.0;
    }
    std::nth_element(v.begin(), v.begin() + static_cast<std::ptrdiff_t>(v.size() / 2), v.end());
    return v[v.size() / 2];
}

template <typename F>
double time_ms(F&& f)
{
    const auto t0 = std::chrono::steady_clock::now();
    f();
    return ocellus::ms_since(t0);
}

int bench_monitor(const std::string& input, int repeat, const std::string& json_path)
{
    using namespace ocellus;
    cv::setNumThreads(1);
    ReplayOptions options;
    options.input = input;
    std::string why;
    std::unique_ptr<Camera> camera = open_replay_camera(options, &why);
    if (!camera || camera->start() < 0) {
        std::fprintf(stderr, "ocellus-bench monitor: %s\n", camera ? camera->last_error().c_str() : why.c_str());
        return 1;
    }
    std::vector<cv::Mat> frames;
    Capture capture;
    while (camera->next(capture, 1000) == 0) {
        frames.push_back(capture.frames[0].view().mat().clone());
        capture.reset();
    }
    if (frames.empty()) {
        std::fprintf(stderr, "ocellus-bench monitor: %s has no frames\n", input.c_str());
        return 1;
    }
    FrameStats stats;
    TextureTiles tiles;
    const TextureTilesParams tp;
    stats.configure({}, &why);
    tiles.configure(tp, &why);
    std::vector<double> ours;
    std::vector<double> theirs;
    cv::Mat lap;
    cv::Mat eig;
    volatile double sink = 0;
    for (int r = 0; r < repeat; ++r) {
        for (const cv::Mat& f : frames) {
            const ImageView v = view_of(f, 0);
            ours.push_back(time_ms([&] { sink = sink + stats.process(v).focus + tiles.process(v).textured_tiles; }));
            theirs.push_back(time_ms([&] {
                const double m = cv::mean(f)[0];
                cv::Laplacian(f, lap, CV_16S);
                cv::Scalar mean;
                cv::Scalar sd;
                cv::meanStdDev(lap, mean, sd);
                cv::cornerMinEigenVal(f, eig, tp.tile_px / 4);
                sink = sink + m + sd[0] + cv::mean(eig)[0];
            }));
        }
    }
    const double ours_ms = median(ours);
    const double theirs_ms = median(theirs);
    nlohmann::json doc = tool_document("monitor", input);
    doc["frames"] = frames.size();
    doc["repeat"] = repeat;
    doc["methods"]["ocellus"] = {
        {"ms_median", ours_ms}, {"ratio_to_opencv", theirs_ms > 0 ? ours_ms / theirs_ms : 0.0}};
    doc["methods"]["opencv"] = {{"ms_median", theirs_ms}};
    return write_tool_json(json_path, doc) ? 0 : 1;
}

int bench_stereo(int repeat, const std::string& only, const std::string& json_path)
{
    using namespace ocellus;
    cv::setNumThreads(1);
    struct Case {
        cv::Size size;
        int num_disparities;
    };
    const Case cases[] = {{cv::Size(640, 480), 112}, {cv::Size(320, 240), 64}};
    const char* const methods[] = {"ocellus_wta", "ocellus_sgm4_nolr", "ocellus_sgm4", "ocellus_sgm8",
        "ocellus_sgm4_half", "ocellus_sgm4_rowrange", "cv_bm", "cv_sgbm"};
    nlohmann::json doc = tool_document("stereo", std::string(tools::kAloeLeft) + " " + tools::kAloeRight);
    doc["simd_target"] = StereoMatcher::simd_target();
    doc["threads"] = 1;
    doc["repeat"] = repeat;
    doc["note"] = "ocellus_sgm4, _sgm8, _half and _rowrange include the left-right check, ocellus_sgm4_nolr does "
                  "not; _rowrange searches the row-dependent range of the default AGV geometry (timing only)";
    for (const Case& c : cases) {
        tools::StereoCase sc;
        std::string why;
        if (!tools::load_stereo_case(
                tools::kAloeLeft, tools::kAloeRight, tools::kAloeGt, tools::kAloeGtScale, "", c.size, &sc, &why)) {
            std::fprintf(stderr, "ocellus-bench stereo: %s\n", why.c_str());
            return 1;
        }
        std::vector<std::pair<std::string, tools::MethodTimes>> times;
        for (const char* name : methods) {
            if (!only.empty() && only != name) {
                continue;
            }
            std::unique_ptr<tools::StereoMethod> m =
                tools::make_stereo_method(name, sc.left.cols, sc.left.rows, c.num_disparities, &why);
            if (!m) {
                std::fprintf(stderr, "ocellus-bench stereo: %s: %s\n", name, why.c_str());
                return 1;
            }
            times.emplace_back(name, tools::time_method_ms(*m, sc.left, sc.right, repeat));
        }
        tools::MethodTimes sgbm;
        tools::MethodTimes bm;
        for (const auto& [name, t] : times) {
            sgbm = name == "cv_sgbm" ? t : sgbm;
            bm = name == "cv_bm" ? t : bm;
        }
        for (const auto& [name, t] : times) {
            nlohmann::json e = {{"ms_median", t.median_ms}, {"ms_min", t.min_ms}, {"cpu_ms_median", t.cpu_median_ms},
                {"cpu_ms_min", t.cpu_min_ms}, {"num_disparities", c.num_disparities}};
            if (sgbm.median_ms > 0) {
                e["ratio_to_cv_sgbm"] = t.median_ms / sgbm.median_ms;
                e["ratio_to_cv_sgbm_min"] = t.min_ms / sgbm.min_ms;
                e["ratio_to_cv_sgbm_cpu"] = t.cpu_median_ms / sgbm.cpu_median_ms;
            }
            if (bm.median_ms > 0) {
                e["ratio_to_cv_bm"] = t.median_ms / bm.median_ms;
                e["ratio_to_cv_bm_min"] = t.min_ms / bm.min_ms;
                e["ratio_to_cv_bm_cpu"] = t.cpu_median_ms / bm.cpu_median_ms;
            }
            doc["methods"][name + "@" + sc.size_name] = e;
            std::fprintf(stderr, "%-20s %-8s median %8.2f ms  min %8.2f ms  cpu median %8.2f ms\n", name.c_str(),
                sc.size_name.c_str(), t.median_ms, t.min_ms, t.cpu_median_ms);
        }
    }
    return write_tool_json(json_path, doc) ? 0 : 1;
}

} // namespace

namespace ocellus {
int bench_slam(const std::vector<std::string>& args); // bench_slam.cpp
int bench_mot(const std::vector<std::string>& args); // bench_mot.cpp
}

namespace {

// The SAR tracking step against ORB detection and matching on every frame, one core, on the
// generated graf sequence at 640 x 480 without disturbances; detection (3000 ORB features, plus up to
// 600 model corners verified by the ORB fit for the tracker) whenever fewer than 300 features are
// tracked. ORB on every frame is the plain ORB detector.
int bench_planar(const std::string& json_path)
{
    using namespace ocellus;
    constexpr int kFrames = 300;
    constexpr int kGraf = 1;
    cv::setNumThreads(1);
    tools::PlanarInput in;
    std::string why;
    if (!tools::make_synth_input(kGraf, kFrames, &in, &why, false)) {
        std::fprintf(stderr, "ocellus-bench planar: %s\n", why.c_str());
        return 1;
    }
    tools::PlanarRunOptions opt;
    opt.max_features = 600;
    opt.min_tracked = 300;
    opt.scene_features = 3000;
    nlohmann::json doc = tool_document("planar", in.name + " generated, 640x480, " + std::to_string(kFrames) + " frames");
    for (const char* m : {"ocellus", "orb_every_frame"}) {
        tools::MethodRecord rec;
        if (!tools::run_planar_method(in, m, opt, &rec, &why)) {
            std::fprintf(stderr, "ocellus-bench planar: %s\n", why.c_str());
            return 1;
        }
        doc["methods"][m] = tools::score_record(rec, in.have_K);
    }
    const double ours = doc["methods"]["ocellus"]["track_p50_ms"].get<double>();
    const double theirs = doc["methods"]["orb_every_frame"]["track_p50_ms"].get<double>();
    doc["speedup_p50"] = ours > 0 ? theirs / ours : 0.0;
    return write_tool_json(json_path, doc) ? 0 : 1;
}

int run(int argc, char** argv)
{
    std::vector<std::string> args(argv + 1, argv + argc);
    if (!args.empty() && args[0] == "slam") {
        return ocellus::bench_slam(args);
    }
    if (!args.empty() && args[0] == "mot") {
        return ocellus::bench_mot(args);
    }
    const char* usage = "usage: ocellus-bench monitor [--input PATH] [--repeat N] --json FILE\n"
                        "       ocellus-bench stereo [--repeat N] [--only METHOD] --json FILE\n"
                        "       ocellus-bench slam [--repeat N] [--observations M] --json FILE\n"
                        "       ocellus-bench planar --json FILE\n"
                        "       ocellus-bench mot [--frames N] [--pixel-step S] --json FILE\n";
    if (args.size() == 3 && args[0] == "planar" && args[1] == "--json") {
        return bench_planar(args[2]);
    }
    if (args.empty() || (args[0] != "monitor" && args[0] != "stereo")) {
        std::fputs(usage, stderr);
        return kExitUsage;
    }
    std::string input = kDefaultInput;
    std::string json = "-";
    std::string only;
    int repeat = args[0] == "stereo" ? 15 : 3;
    for (std::size_t i = 1; i < args.size(); ++i) {
        if (args[0] == "monitor" && args[i] == "--input" && i + 1 < args.size()) {
            input = args[++i];
        } else if (args[0] == "stereo" && args[i] == "--only" && i + 1 < args.size()) {
            only = args[++i];
        } else if (args[i] == "--json" && i + 1 < args.size()) {
            json = args[++i];
        } else if (args[i] == "--repeat" && i + 1 < args.size()) {
            repeat = std::max(1, std::atoi(args[++i].c_str()));
        } else {
            std::fprintf(stderr, "ocellus-bench: unknown argument %s\n%s", args[i].c_str(), usage);
            return kExitUsage;
        }
    }
    if (args[0] == "stereo") {
        return bench_stereo(repeat, only, json);
    }
    return bench_monitor(input, repeat, json);
}

} // namespace

int main(int argc, char** argv)
{
    // Anything thrown (out of memory, a library's exception) ends the tool with a message, not an abort.
    try {
        return run(argc, argv);
    } catch (const std::exception& e) {
        std::fprintf(stderr, "ocellus-bench: %s\n", e.what());
    } catch (...) {
        std::fprintf(stderr, "ocellus-bench: unknown exception\n");
    }
    return 1;
}
