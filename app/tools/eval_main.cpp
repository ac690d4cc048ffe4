// ocellus-eval: scores Ocellus against ground truth. Each task writes
// {"task", "input", "methods": {name: {metric: value}}}.
//
//   ocellus-eval monitor --input PATH --json FILE
//       the monitor mode's image measures against independent OpenCV reference computations
//       (cv::mean, cv::Laplacian + cv::meanStdDev, cv::cornerMinEigenVal per tile) on every frame.

#include "camera/replay_camera.h"
#include "core/frame_stats.h"
#include "tools/json_out.h"

#include <opencv2/imgproc.hpp>

#include <cmath>
#include <cstdio>
#include <string>
#include <vector>

namespace {

constexpr int kExitUsage = 2;

const char* const kUsage = R"(usage: ocellus-eval <task> [options]
tasks:
  monitor --input PATH --json FILE   image measures against OpenCV reference computations
  agv-scene --json FILE              AGV obstacles, landmarks and path correction on synthetic scenes
)";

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

} // namespace

namespace ocellus {
int eval_agv_scene(const std::string& json_path); // eval_agv.cpp
}

int main(int argc, char** argv)
{
    std::vector<std::string> args(argv + 1, argv + argc);
    if (args.empty()) {
        std::fputs(kUsage, stderr);
        return kExitUsage;
    }
    std::string input;
    std::string json = "-";
    for (std::size_t i = 1; i < args.size(); ++i) {
        if (args[i] == "--input" && i + 1 < args.size()) {
            input = args[++i];
        } else if (args[i] == "--json" && i + 1 < args.size()) {
            json = args[++i];
        } else {
            std::fprintf(stderr, "ocellus-eval: unknown argument %s\n%s", args[i].c_str(), kUsage);
            return kExitUsage;
        }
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
