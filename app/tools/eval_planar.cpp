// ocellus-eval planar: the SAR planar-object tracker (Lee and Jang, ETRI Journal 40(2), 2018) against
// ground truth in the POT format, next to its own variants and ORB on every frame.
//
//   ocellus-eval planar --seq DIR [--seq DIR ...] [--delay N] [--only METHOD] --json FILE
//       DIR holds img/*.png|*.jpg, groundtruth.txt (x1 y1 ... x4 y4 per frame), optional object.png,
//       K.yaml (K, object_width_m) and occlusion.txt.
//   ocellus-eval planar --synth [--frames N] [--delay N] [--only METHOD] [--sequence NAME ...] --json FILE
//       the generated sequences (tests/sar/planar_sequence.h), rendered in memory; --sequence keeps only
//       the named ones.
//   --trace FILE (either form) writes one CSV line per sequence, method and frame: corner error,
//       occluded fraction, tracking, features, LK losses, outliers, added, duplicates, threshold and
//       whether a detection started on that frame.
//   --plot DIR (either form) writes DIR/planar_<sequence>.png: every method's corner error over the
//       frames, the occluded fraction shaded behind them.
//   ocellus-eval planar --synth [--frames N] --write DIR
//       writes the generated sequences as POT folders DIR/<name>/.
// JSON: methods.<name> pooled over all sequences, sequences.<seq>.<name> per sequence, and goals.

#include "../../tests/sar/planar_sequence.h"
#include "tools/cli_args.h"
#include "tools/json_out.h"
#include "tools/planar_runner.h"

#include <opencv2/core/utility.hpp>
#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>

#include <algorithm>
#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <map>
#include <string>
#include <vector>

namespace ocellus {

namespace {

constexpr int kExitUsage = 2;
constexpr double kGoalP99Ms = 8.0;
constexpr double kGoalSpeedup = 10.0;

void write_trace(std::ofstream& out, const std::string& seq, const std::string& method, const tools::MethodRecord& r)
{
    const auto at = [](const auto& v, std::size_t i) { return i < v.size() ? v[i] : 0; };
    for (std::size_t i = 0; i < r.corner_err_px.size(); ++i) {
        out << seq << ',' << method << ',' << i << ',' << r.corner_err_px[i] << ',' << at(r.occluded, i) << ','
            << at(r.tracking, i) << ',' << at(r.features, i) << ',' << at(r.lk_lost, i) << ',' << at(r.outliers, i)
            << ',' << at(r.added, i) << ',' << at(r.duplicates, i) << ',' << at(r.threshold_px, i) << ','
            << at(r.detection_started, i) << '\n';
    }
}

// Corner error (px, clipped at kPlotMaxPx) over the frames, one line per method; the grey behind is
// the occluded fraction of the object, the dashed line the 5 px at which POT counts a frame as
// precise. Frames without an estimate are left out of a line.
bool plot_corner_errors(const std::string& sequence, const std::vector<std::pair<std::string, tools::MethodRecord>>& runs,
    const std::string& path)
{
    constexpr int kW = 900;
    constexpr int kH = 360;
    constexpr int kLeft = 44;
    constexpr int kTop = 24;
    constexpr int kBottom = 64;
    constexpr int kLegendWidth = 170;
    constexpr double kPlotMaxPx = 40.0;
    constexpr double kPrecisePx = 5.0;
    const cv::Scalar kColours[] = {cv::Scalar(200, 80, 0), cv::Scalar(40, 40, 220), cv::Scalar(40, 160, 40),
        cv::Scalar(160, 40, 160), cv::Scalar(0, 140, 220), cv::Scalar(140, 140, 0), cv::Scalar(0, 0, 0),
        cv::Scalar(120, 90, 200)};
    cv::Mat img(kH, kW, CV_8UC3, cv::Scalar(255, 255, 255));
    const cv::Rect box(kLeft, kTop, kW - kLeft - 10, kH - kTop - kBottom);
    std::size_t frames = 0;
    for (const auto& [name, r] : runs) {
        frames = std::max(frames, r.corner_err_px.size());
    }
    if (frames < 2) {
        return false;
    }
    const auto x_of = [&](std::size_t i) { return box.x + static_cast<int>(i * box.width / (frames - 1)); };
    const auto y_of = [&](double e) { return box.y + box.height - static_cast<int>(std::min(e, kPlotMaxPx) / kPlotMaxPx * box.height); };
    const std::vector<double>& occluded = runs.front().second.occluded;
    for (std::size_t i = 0; i + 1 < frames && i < occluded.size(); ++i) {
        const int shade = 255 - static_cast<int>(std::clamp(occluded[i], 0.0, 1.0) * 90.0);
        cv::rectangle(img, cv::Rect(x_of(i), box.y, std::max(1, x_of(i + 1) - x_of(i)), box.height),
            cv::Scalar(shade, shade, shade), cv::FILLED);
    }
    cv::rectangle(img, box, cv::Scalar(160, 160, 160));
    for (int x = box.x; x < box.x + box.width; x += 8) {
        cv::line(img, cv::Point(x, y_of(kPrecisePx)), cv::Point(x + 4, y_of(kPrecisePx)), cv::Scalar(120, 120, 120));
    }
    for (const double v : {0.0, kPrecisePx, 20.0, kPlotMaxPx}) {
        char label[16];
        std::snprintf(label, sizeof label, "%.0f", v);
        cv::putText(img, label, cv::Point(8, y_of(v) + 4), cv::FONT_HERSHEY_PLAIN, 0.9, cv::Scalar(0, 0, 0));
    }
    const std::string title = sequence + ": corner error (px) over " + std::to_string(frames) + " frames";
    for (std::size_t m = runs.size(); m-- > 0;) { // the first method drawn last, on top
        const cv::Scalar& colour = kColours[m % std::size(kColours)];
        const tools::MethodRecord& r = runs[m].second;
        std::vector<cv::Point> line;
        const auto flush = [&] {
            if (line.size() > 1) {
                cv::polylines(img, line, false, colour, 1, cv::LINE_AA);
            }
            line.clear();
        };
        for (std::size_t i = 0; i < r.corner_err_px.size(); ++i) {
            if (r.corner_err_px[i] < 0) {
                flush();
                continue;
            }
            line.emplace_back(x_of(i), y_of(r.corner_err_px[i]));
        }
        flush();
        const int per_row = (kW - kLeft) / kLegendWidth;
        const cv::Point at(kLeft + static_cast<int>(m) % per_row * kLegendWidth, kH - kBottom + 22 + static_cast<int>(m) / per_row * 16);
        cv::line(img, at + cv::Point(0, -4), at + cv::Point(16, -4), colour, 2);
        cv::putText(img, runs[m].first, at + cv::Point(20, 0), cv::FONT_HERSHEY_SIMPLEX, 0.42, colour, 1, cv::LINE_AA);
    }
    cv::putText(img, title, cv::Point(kLeft, 16), cv::FONT_HERSHEY_PLAIN, 0.9, cv::Scalar(0, 0, 0));
    cv::putText(img, "grey: occluded fraction; dashed: 5 px; errors above 40 px at the top", cv::Point(kLeft, kH - 6),
        cv::FONT_HERSHEY_PLAIN, 0.9, cv::Scalar(0, 0, 0));
    return cv::imwrite(path, img);
}

} // namespace

int eval_planar(const std::vector<std::string>& args)
{
    std::vector<std::string> seqs;
    std::string json = "-";
    std::string write_dir;
    std::string only;
    std::string trace_path;
    std::string plot_dir;
    std::vector<std::string> names;
    bool synth = false;
    int frames = 300;
    tools::PlanarRunOptions opt;
    for (std::size_t i = 1; i < args.size(); ++i) {
        const bool has_value = i + 1 < args.size();
        if (has_value && args[i] == "--seq") {
            seqs.push_back(args[++i]);
        } else if (args[i] == "--synth") {
            synth = true;
        } else if (has_value && args[i] == "--write") {
            write_dir = args[++i];
        } else if (has_value && args[i] == "--json") {
            json = args[++i];
        } else if (has_value && args[i] == "--sequence") {
            names.push_back(args[++i]);
        } else if (has_value && args[i] == "--trace") {
            trace_path = args[++i];
        } else if (has_value && args[i] == "--plot") {
            plot_dir = args[++i];
        } else if (has_value && args[i] == "--only") {
            only = args[++i];
        } else if (has_value && args[i] == "--frames") {
            if (!tools::parse_int(args[++i], 2, 100000, &frames)) {
                std::fprintf(stderr, "ocellus-eval planar: --frames wants 2..100000, not %s\n", args[i].c_str());
                return kExitUsage;
            }
        } else if (has_value && args[i] == "--delay") {
            if (!tools::parse_int(args[++i], 1, 1000, &opt.detection_delay_frames)) {
                std::fprintf(stderr, "ocellus-eval planar: --delay wants 1..1000 frames, not %s\n", args[i].c_str());
                return kExitUsage;
            }
        } else {
            std::fprintf(stderr, "ocellus-eval planar: unknown argument %s\n", args[i].c_str());
            return kExitUsage;
        }
    }
    if (synth == !seqs.empty()) {
        std::fprintf(stderr, "ocellus-eval planar: needs either --synth or --seq DIR\n");
        return kExitUsage;
    }
    std::string why;
    if (!write_dir.empty()) {
        if (!synth) {
            std::fprintf(stderr, "ocellus-eval planar: --write goes with --synth\n");
            return kExitUsage;
        }
        for (const sar::synth::PlanarSequenceSpec& s : sar::synth::default_specs(frames)) {
            if (!sar::synth::write_pot_folder(s, write_dir + "/" + s.name, &why)) {
                std::fprintf(stderr, "ocellus-eval planar: %s\n", why.c_str());
                return 1;
            }
            std::fprintf(stderr, "wrote %s/%s (%d frames)\n", write_dir.c_str(), s.name.c_str(), frames);
        }
        return 0;
    }
    std::vector<std::string> methods;
    for (const std::string& m : tools::planar_methods()) {
        if (only.empty() || m == only) {
            methods.push_back(m);
        }
    }
    if (methods.empty()) {
        std::fprintf(stderr, "ocellus-eval planar: unknown method %s\n", only.c_str());
        return kExitUsage;
    }
    cv::setNumThreads(1);
    const int count = synth ? tools::synth_count() : static_cast<int>(seqs.size());
    std::map<std::string, tools::MethodRecord> pooled;
    nlohmann::json doc = tool_document("planar", synth ? "generated planar sequences, " + std::to_string(frames) +
            " frames each" : seqs.front() + (seqs.size() > 1 ? " and more" : ""));
    std::ofstream trace;
    if (!trace_path.empty()) {
        trace.open(trace_path);
        if (!trace) {
            std::fprintf(stderr, "ocellus-eval planar: cannot write %s\n", trace_path.c_str());
            return 1;
        }
        trace << "sequence,method,frame,corner_err_px,occluded,tracking,features,lk_lost,outliers,added,duplicates,"
                 "threshold_px,detection_started\n";
    }
    if (!names.empty() && !synth) {
        std::fprintf(stderr, "ocellus-eval planar: --sequence goes with --synth\n");
        return kExitUsage;
    }
    for (const std::string& n : names) {
        const std::vector<sar::synth::PlanarSequenceSpec> specs = sar::synth::default_specs(frames);
        if (std::none_of(specs.begin(), specs.end(), [&n](const auto& sp) { return sp.name == n; })) {
            std::fprintf(stderr, "ocellus-eval planar: no generated sequence named %s\n", n.c_str());
            return kExitUsage;
        }
    }
    if (!plot_dir.empty()) {
        std::error_code ec;
        std::filesystem::create_directories(plot_dir, ec);
        if (ec) {
            std::fprintf(stderr, "ocellus-eval planar: --plot %s: %s\n", plot_dir.c_str(), ec.message().c_str());
            return 1;
        }
    }
    bool all_K = true;
    for (int s = 0; s < count; ++s) {
        if (synth && !names.empty()) {
            const std::string n = sar::synth::default_specs(frames)[static_cast<std::size_t>(s)].name;
            if (std::find(names.begin(), names.end(), n) == names.end()) {
                continue;
            }
        }
        tools::PlanarInput in;
        const bool ok = synth ? tools::make_synth_input(s, frames, &in, &why)
                              : tools::read_pot_folder(seqs[static_cast<std::size_t>(s)], &in, &why);
        if (!ok) {
            std::fprintf(stderr, "ocellus-eval planar: %s\n", why.c_str());
            return 1;
        }
        all_K = all_K && in.have_K;
        std::vector<std::pair<std::string, tools::MethodRecord>> plotted;
        for (const std::string& m : methods) {
            tools::MethodRecord rec;
            if (!tools::run_planar_method(in, m, opt, &rec, &why)) {
                std::fprintf(stderr, "ocellus-eval planar: %s\n", why.c_str());
                return 1;
            }
            doc["sequences"][in.name][m] = tools::score_record(rec, in.have_K);
            tools::append_record(&pooled[m], rec);
            if (trace.is_open()) {
                write_trace(trace, in.name, m, rec);
            }
            std::fprintf(stderr, "%s %s: corner rmse %.2f px, p99 %.2f ms\n", in.name.c_str(), m.c_str(),
                doc["sequences"][in.name][m]["corner_rmse_px"].get<double>(),
                doc["sequences"][in.name][m]["track_p99_ms"].get<double>());
            if (!plot_dir.empty()) {
                plotted.emplace_back(m, std::move(rec));
            }
        }
        if (!plot_dir.empty()) {
            const std::string png = plot_dir + "/planar_" + in.name + ".png";
            if (!plot_corner_errors(in.name, plotted, png)) {
                std::fprintf(stderr, "ocellus-eval planar: cannot write %s\n", png.c_str());
                return 1;
            }
            doc["plots"].push_back(png);
        }
    }
    for (const std::string& m : methods) {
        doc["methods"][m] = tools::score_record(pooled[m], all_K);
    }
    doc["detection_delay_frames"] = opt.detection_delay_frames;
    if (doc["methods"].contains("ocellus") && doc["methods"].contains("orb_every_frame") &&
        doc["methods"].contains("no_filter")) {
        const nlohmann::json& o = doc["methods"]["ocellus"];
        const nlohmann::json& b = doc["methods"]["orb_every_frame"];
        const nlohmann::json& n = doc["methods"]["no_filter"];
        const double speedup = b["track_p50_ms"].get<double>() / std::max(1e-9, o["track_p50_ms"].get<double>());
        doc["goals"] = {{"track_p99_ms", o["track_p99_ms"]}, {"track_p99_le_8ms", o["track_p99_ms"].get<double>() <= kGoalP99Ms},
            {"speedup_vs_orb_every_frame", speedup}, {"speedup_ge_10x", speedup >= kGoalSpeedup},
            {"occluded_rmse_below_no_filter",
                o["corner_rmse_occluded_px"].get<double>() < n["corner_rmse_occluded_px"].get<double>()},
            {"occluded_rmse_below_orb_every_frame",
                o["corner_rmse_occluded_px"].get<double>() < b["corner_rmse_occluded_px"].get<double>()}};
    }
    return write_tool_json(json, doc) ? 0 : 1;
}

} // namespace ocellus
