// ocellus-eval: scores Ocellus against ground truth. Each task writes
// {"task", "input", "methods": {name: {metric: value}}}.
//
//   ocellus-eval monitor --input PATH --json FILE
//       the monitor mode's image measures against independent OpenCV reference computations
//       (cv::mean, cv::Laplacian + cv::meanStdDev, cv::cornerMinEigenVal per tile) on every frame.
//
//   ocellus-eval stereo [--left L --right R --gt GT [--gt-scale S] [--max-disp N] [--mask M]]
//                       [--size WxH ...] [--repeat N] [--only METHOD] [--plot DIR] --json FILE
//       disparity errors and times of Ocellus's matchers and OpenCV's on a Middlebury-style pair, single
//       thread. Without a pair: Middlebury Aloe from opencv-doc at 640x480 and 320x240. The first size's
//       results are keyed by method name, further sizes' by <method>@<width>x<height>. --plot DIR writes
//       each result's disparity and error maps and the ground truth as PNG images into DIR.

#include "camera/replay_camera.h"
#include "core/frame_stats.h"
#include "tools/json_out.h"
#include "tools/stereo_tools.h"

#include <opencv2/core/utility.hpp>
#include <opencv2/imgproc.hpp>

#include <cmath>
#include <cstdio>
#include <exception>
#include <filesystem>
#include <string>
#include <vector>

namespace {

constexpr int kExitUsage = 2;

const char* const kUsage = R"(usage: ocellus-eval <task> [options]
tasks:
  monitor --input PATH --json FILE   image measures against OpenCV reference computations
  stereo [--left L --right R --gt GT [--gt-scale S] [--max-disp N] [--mask M]] [--size WxH ...]
         [--repeat N] [--plot DIR] --json FILE   stereo matchers against Middlebury-style ground truth
  agv-scene --json FILE              AGV obstacles, landmarks and path correction on synthetic scenes
  mot (--gt F --res F [--name N] [--iou T] | --synth [--seeds N] [--scenes crossing,crowd,pan] | --seq DIR ...)
      [--plot DIR] --json FILE       MOT scores (result files, generated scenes, MOTChallenge folders)
  mot --write-seq DIR                write the panning scenes as MOTChallenge folders
  slam (--sim CONFIG|default | --input ASL_DIR --gt TUM) --json FILE   stereo EKF SLAM against ground truth
  planar (--seq DIR ... | --synth [--frames N]) [--delay N] [--only M] [--trace F] [--plot DIR] --json FILE   SAR planar tracking
  planar --synth [--frames N] --write DIR                        write the generated POT sequences
  calib-rotation (--images DIR [--rotations FILE] [--K-true FILE] | --synth [--write DIR]) --json FILE
                                     pure-rotation self-calibration against OpenCV calibrateRotatingCamera
  calib-chessboard --images 'DIR/left*.jpg' [--board 9x6] --json FILE   chessboard calibration against OpenCV
)";

const char* const kStereoMethods[] = {"ocellus_wta", "ocellus_sgm4", "ocellus_sgm8", "ocellus_sgm4_nolr",
    "ocellus_sgm4_half", "cv_bm", "cv_sgbm", "cv_sgbm_3way", "cv_binary_sgbm"};

int eval_monitor(const std::string& input, const std::string& json_path)
{
    using namespace ocellus;
    ReplayOptions options;
    options.input = input;
    std::string why;
    std::unique_ptr<Camera> camera = open_replay_camera(options, &why);
    if (!camera) {
        std::fprintf(stderr, "ocellus-eval monitor: %s\n", why.c_str());
        return 1;
    }
    FrameStats stats;
    TextureTiles tiles;
    const TextureTilesParams tp;
    if (!stats.configure({}, &why) || !tiles.configure(tp, &why) || camera->start() < 0) {
        std::fprintf(stderr, "ocellus-eval monitor: %s\n", why.empty() ? camera->last_error().c_str() : why.c_str());
        return 1;
    }
    double max_mean_err = 0.0;
    double max_focus_rel_err = 0.0;
    int tile_disagreements = 0;
    int tiles_total = 0;
    int frames = 0;
    cv::Mat grey;
    cv::Mat lap;
    cv::Mat eig;
    Capture capture;
    while (camera->next(capture, 1000) == 0) {
        const ImageView& v = capture.frames[0].view();
        const FrameStatsResult r = stats.process(v);
        const TextureTilesResult t = tiles.process(v);
        to_grey(v, grey);
        // Reference focus: variance of the 4-neighbour Laplacian over the interior.
        cv::Laplacian(grey, lap, CV_64F, 1, 1.0, 0.0, cv::BORDER_DEFAULT);
        cv::Scalar mean;
        cv::Scalar sd;
        cv::meanStdDev(lap(cv::Rect(1, 1, grey.cols - 2, grey.rows - 2)), mean, sd);
        const double ref_focus = sd[0] * sd[0];
        max_mean_err = std::max(max_mean_err, std::abs(cv::mean(grey)[0] - r.mean_level));
        if (ref_focus > 0) {
            max_focus_rel_err = std::max(max_focus_rel_err, std::abs(ref_focus - r.focus) / ref_focus);
        }
        // Reference texture: the mean of OpenCV's per-pixel minimum eigenvalue over each tile
        // (box window 1, Sobel aperture 3 scaled to central differences) is not the same statistic as
        // the eigenvalue of the tile's summed tensor, so compare the decisions, not the numbers.
        int ref_textured = 0;
        const int tile = tp.tile_px;
        for (int ty = 0; ty < (grey.rows - 2) / tile; ++ty) {
            for (int tx = 0; tx < (grey.cols - 2) / tile; ++tx) {
                cv::Mat roi = grey(cv::Rect(1 + tx * tile, 1 + ty * tile, tile, tile));
                cv::Mat gx;
                cv::Mat gy;
                cv::Sobel(roi, gx, CV_64F, 1, 0, 1, 0.5);
                cv::Sobel(roi, gy, CV_64F, 0, 1, 1, 0.5);
                const double sxx = cv::mean(gx.mul(gx))[0];
                const double syy = cv::mean(gy.mul(gy))[0];
                const double sxy = cv::mean(gx.mul(gy))[0];
                const double ht = 0.5 * (sxx + syy);
                const double min_eig = ht - std::sqrt(std::max(0.0, ht * ht - (sxx * syy - sxy * sxy)));
                ref_textured += min_eig >= tp.min_eigenvalue;
            }
        }
        tile_disagreements += std::abs(ref_textured - t.textured_tiles);
        tiles_total += t.tiles;
        ++frames;
        capture.reset();
    }
    nlohmann::json doc = tool_document("monitor", input);
    doc["methods"]["ocellus"] = {{"frames", frames}, {"mean_level_max_abs_err", max_mean_err},
        {"focus_max_rel_err", max_focus_rel_err},
        {"texture_tile_disagreement_rate",
            tiles_total > 0 ? static_cast<double>(tile_disagreements) / tiles_total : 0.0}};
    return ocellus::write_tool_json(json_path, doc) ? 0 : 1;
}

struct StereoOptions {
    std::string left;
    std::string right;
    std::string gt;
    std::string mask;
    double gt_scale = 1.0;
    int max_disp = 0;
    int repeat = 5;
    std::string only; // one method (for tuning); empty: all
    std::vector<cv::Size> sizes;
    std::string plot_dir; // empty: no pictures
};

int eval_stereo(const StereoOptions& o, const std::string& json_path)
{
    using namespace ocellus;
    cv::setNumThreads(1);
    StereoOptions opt = o;
    if (opt.left.empty()) {
        opt.left = tools::kAloeLeft;
        opt.right = tools::kAloeRight;
        opt.gt = tools::kAloeGt;
        opt.gt_scale = tools::kAloeGtScale;
        if (opt.sizes.empty()) {
            opt.sizes = {cv::Size(640, 480), cv::Size(320, 240)};
        }
    }
    if (opt.right.empty() || opt.gt.empty()) {
        std::fprintf(stderr, "ocellus-eval stereo: --left needs --right and --gt\n");
        return kExitUsage;
    }
    if (opt.sizes.empty()) {
        opt.sizes = {cv::Size()};
    }
    nlohmann::json doc = tool_document("stereo", opt.left + " " + opt.right + " " + opt.gt);
    doc["simd_target"] = StereoMatcher::simd_target();
    doc["threads"] = 1;
    for (std::size_t si = 0; si < opt.sizes.size(); ++si) {
        tools::StereoCase c;
        std::string why;
        if (!tools::load_stereo_case(opt.left, opt.right, opt.gt, opt.gt_scale, opt.mask, opt.sizes[si], &c, &why)) {
            std::fprintf(stderr, "ocellus-eval stereo: %s\n", why.c_str());
            return 1;
        }
        int nd = opt.max_disp;
        if (nd <= 0) {
            // 112 at 640 px width (Aloe's range), scaled with the width, a multiple of 16.
            double gmax = 0;
            cv::minMaxLoc(c.gt_px, nullptr, &gmax);
            nd = std::max(16, static_cast<int>(std::ceil((gmax + 1) / 16.0)) * 16);
        }
        nlohmann::json sizes_entry = {{"size", c.size_name}, {"num_disparities", nd}};
        if (!opt.plot_dir.empty() &&
            !tools::write_ground_truth_plot(c, nd, opt.plot_dir + "/stereo_" + c.size_name, &why)) {
            std::fprintf(stderr, "ocellus-eval stereo: --plot: %s\n", why.c_str());
            return 1;
        }
        for (const char* name : kStereoMethods) {
            if (!opt.only.empty() && opt.only != name) {
                continue;
            }
            std::unique_ptr<tools::StereoMethod> m =
                tools::make_stereo_method(name, c.left.cols, c.left.rows, nd, &why);
            if (!m) {
                std::fprintf(stderr, "ocellus-eval stereo: %s: %s\n", name, why.c_str());
                return 1;
            }
            const tools::MethodTimes times = tools::time_method_ms(*m, c.left, c.right, opt.repeat);
            const double ms = times.median_ms;
            cv::Mat d;
            m->disparity_px(d);
            const tools::StereoScore s = tools::score_disparity(d, c);
            const std::string key = si == 0 ? std::string(name) : std::string(name) + "@" + c.size_name;
            if (!opt.plot_dir.empty() &&
                !tools::write_disparity_plots(d, c, nd, opt.plot_dir + "/stereo_" + c.size_name + "_" + name, &why)) {
                std::fprintf(stderr, "ocellus-eval stereo: --plot: %s\n", why.c_str());
                return 1;
            }
            doc["methods"][key] = {{"bad1_all", s.bad1_all}, {"bad2_all", s.bad2_all}, {"bad4_all", s.bad4_all},
                {"bad2_valid", s.bad2_valid}, {"avg_err_px", s.avg_err_px}, {"density", s.density}, {"ms_median", ms},
                {"ms_min", times.min_ms}, {"size", c.size_name}, {"num_disparities", nd}};
            std::fprintf(stderr, "%-24s %-8s bad2_all %6.2f %%  density %.3f  %8.2f ms\n", name, c.size_name.c_str(),
                s.bad2_all, s.density, ms);
        }
        doc["sizes"].push_back(sizes_entry);
    }
    return write_tool_json(json_path, doc) ? 0 : 1;
}

bool parse_size(const std::string& s, cv::Size* out)
{
    int w = 0;
    int h = 0;
    if (std::sscanf(s.c_str(), "%dx%d", &w, &h) != 2 || w <= 0 || h <= 0) {
        return false;
    }
    *out = cv::Size(w, h);
    return true;
}

} // namespace

namespace ocellus {
int eval_agv_scene(const std::string& json_path); // eval_agv.cpp
int eval_mot(const std::vector<std::string>& args); // eval_mot.cpp
int eval_slam(const std::vector<std::string>& args); // eval_slam.cpp
int eval_planar(const std::vector<std::string>& args); // eval_planar.cpp
int eval_calib(const std::vector<std::string>& args); // eval_calib.cpp
}

namespace {

int run(int argc, char** argv)
{
    std::vector<std::string> args(argv + 1, argv + argc);
    if (args.empty()) {
        std::fputs(kUsage, stderr);
        return kExitUsage;
    }
    if (args[0] == "mot") {
        return ocellus::eval_mot(args);
    }
    if (args[0] == "slam") {
        return ocellus::eval_slam(args);
    }
    if (args[0] == "planar") {
        return ocellus::eval_planar(args);
    }
    if (args[0] == "calib-rotation" || args[0] == "calib-chessboard") {
        return ocellus::eval_calib(args);
    }
    std::string input;
    std::string json = "-";
    StereoOptions so;
    for (std::size_t i = 1; i < args.size(); ++i) {
        const bool has_value = i + 1 < args.size();
        if (args[0] == "stereo" && has_value &&
            (args[i] == "--left" || args[i] == "--right" || args[i] == "--gt" || args[i] == "--mask")) {
            std::string& field = args[i] == "--left" ? so.left
                : args[i] == "--right"               ? so.right
                : args[i] == "--gt"                  ? so.gt
                                                     : so.mask;
            field = args[++i];
        } else if (args[0] == "stereo" && has_value && args[i] == "--gt-scale") {
            so.gt_scale = std::atof(args[++i].c_str());
            if (!(so.gt_scale > 0)) {
                std::fprintf(stderr, "ocellus-eval: --gt-scale must be > 0\n");
                return kExitUsage;
            }
        } else if (args[0] == "stereo" && has_value && (args[i] == "--max-disp" || args[i] == "--repeat")) {
            const int v = std::atoi(args[i + 1].c_str());
            if (v <= 0 || (args[i] == "--max-disp" && v > 256)) {
                std::fprintf(stderr, "ocellus-eval: %s wants a positive integer%s\n", args[i].c_str(),
                    args[i] == "--max-disp" ? " up to 256" : "");
                return kExitUsage;
            }
            (args[i] == "--max-disp" ? so.max_disp : so.repeat) = v;
            ++i;
        } else if (args[0] == "stereo" && has_value && args[i] == "--only") {
            so.only = args[++i];
        } else if (args[0] == "stereo" && has_value && args[i] == "--plot") {
            so.plot_dir = args[++i];
            std::error_code ec;
            std::filesystem::create_directories(so.plot_dir, ec);
            if (ec) {
                std::fprintf(stderr, "ocellus-eval: --plot %s: %s\n", so.plot_dir.c_str(), ec.message().c_str());
                return 1;
            }
        } else if (args[0] == "stereo" && has_value && args[i] == "--size") {
            cv::Size sz;
            if (!parse_size(args[++i], &sz)) {
                std::fprintf(stderr, "ocellus-eval: --size wants WxH, not %s\n", args[i].c_str());
                return kExitUsage;
            }
            so.sizes.push_back(sz);
        } else if (args[i] == "--input" && i + 1 < args.size()) {
            input = args[++i];
        } else if (args[i] == "--json" && i + 1 < args.size()) {
            json = args[++i];
        } else {
            std::fprintf(stderr, "ocellus-eval: unknown argument %s\n%s", args[i].c_str(), kUsage);
            return kExitUsage;
        }
    }
    if (args[0] == "stereo") {
        return eval_stereo(so, json);
    }
    if (args[0] == "agv-scene") {
        return ocellus::eval_agv_scene(json);
    }
    if (args[0] == "monitor" && !input.empty()) {
        return eval_monitor(input, json);
    }
    std::fputs(kUsage, stderr);
    return kExitUsage;
}

} // namespace

int main(int argc, char** argv)
{
    // Anything thrown (out of memory, a library's exception) ends the tool with a message, not an abort.
    try {
        return run(argc, argv);
    } catch (const std::exception& e) {
        std::fprintf(stderr, "ocellus-eval: %s\n", e.what());
    } catch (...) {
        std::fprintf(stderr, "ocellus-eval: unknown exception\n");
    }
    return 1;
}
