// ocellus-eval mot: MOTChallenge scores of any tracker's output.
//
//   ocellus-eval mot --gt FILE --res FILE [--name NAME] [--iou T] [--plot DIR] --json FILE
//       CLEAR-MOT (MOTA, MOTP as mean IoU, identity switches, fragmentations, MT/PT/ML) and IDF1/IDP/IDR
//       of a result file against a gt.txt (algorithms/mot/metrics.h). The method is keyed by --name,
//       by default the result file's name without directory and extension.
//
//   ocellus-eval mot --synth [--seeds N] [--plot DIR] --json FILE
//       the tracker on N generated crossing sequences and N crowd scenes (keys <method>@crowd)
//       (tests/mot/synth_sequence.h, seeds 1..N) with their noisy detections, as methods `ocellus` (mean-shift, the
//       paper's nearest gated association), `ocellus_hungarian` (one-to-one association), `bpf_no_meanshift` (Okuma et
//       al.'s boosted particle filter) and `sort_like` (Kalman + Hungarian on IoU, sort_tracker.h). Scores are summed
//       over the sequences (MOTA, IDF1 from the summed counts, MOTP weighted by matches); fps is the
//       tracker alone, single thread.
//
//   --plot DIR writes an identity timeline per method (and, with --synth, per scene's first sequence):
//   one row per ground-truth track, one column per frame, coloured by the result track it was matched
//   to (one colour per result id), grey where it was missed, white where the target is absent, and a
//   red tick at each identity switch.

#include "../../tests/mot/synth_sequence.h"
#include "mot/metrics.h"
#include "mot/sort_tracker.h"
#include "mot/tracker.h"
#include "tools/json_out.h"

#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>

#include <algorithm>
#include <chrono>
#include <filesystem>
#include <map>
#include <cstdio>
#include <cstdlib>
#include <string>
#include <vector>

namespace ocellus {

namespace {

constexpr int kExitUsage = 2;

std::string file_stem(const std::string& path)
{
    const std::size_t slash = path.find_last_of('/');
    std::string name = slash == std::string::npos ? path : path.substr(slash + 1);
    const std::size_t dot = name.find_last_of('.');
    if (dot != std::string::npos && dot > 0) {
        name.resize(dot);
    }
    return name;
}

nlohmann::json scores_json(const mot::MotScores& s)
{
    return {{"mota", s.mota}, {"motp", s.motp}, {"idf1", s.idf1}, {"idp", s.idp}, {"idr", s.idr},
        {"id_switches", s.id_switches}, {"fragmentations", s.fragmentations}, {"mt", s.mt}, {"pt", s.pt}, {"ml", s.ml},
        {"gt_boxes", s.gt_boxes}, {"result_boxes", s.result_boxes}, {"matches", s.matches},
        {"false_positives", s.false_positives}, {"false_negatives", s.false_negatives}, {"gt_tracks", s.gt_tracks},
        {"result_tracks", s.result_tracks}, {"idtp", s.idtp}};
}

// Sums the counts of several sequences and recomputes the ratios.
void accumulate(const mot::MotScores& s, mot::MotScores* total, double* iou_sum)
{
    total->id_switches += s.id_switches;
    total->fragmentations += s.fragmentations;
    total->mt += s.mt;
    total->pt += s.pt;
    total->ml += s.ml;
    total->gt_boxes += s.gt_boxes;
    total->result_boxes += s.result_boxes;
    total->matches += s.matches;
    total->false_positives += s.false_positives;
    total->false_negatives += s.false_negatives;
    total->gt_tracks += s.gt_tracks;
    total->result_tracks += s.result_tracks;
    total->idtp += s.idtp;
    *iou_sum += s.motp * s.matches;
    total->mota = 1.0 -
        static_cast<double>(total->false_negatives + total->false_positives + total->id_switches) /
            std::max(1, total->gt_boxes);
    total->motp = total->matches > 0 ? *iou_sum / total->matches : 0.0;
    total->idp = static_cast<double>(total->idtp) / std::max(1, total->result_boxes);
    total->idr = static_cast<double>(total->idtp) / std::max(1, total->gt_boxes);
    total->idf1 = 2.0 * total->idtp / std::max(1, total->gt_boxes + total->result_boxes);
}

// The identity timeline of one scored sequence as a PNG image.
bool write_identity_timeline(const std::vector<mot::MotMatch>& matches, const std::string& title,
    const std::string& path, std::string* why)
{
    constexpr int kRowPx = 10;
    constexpr int kMarginPx = 46;
    constexpr int kTitlePx = 22;
    constexpr int kMaxWidthPx = 1400;
    std::map<int, int> rows; // gt id -> row
    int last_frame = 1;
    for (const mot::MotMatch& m : matches) {
        rows.emplace(m.gt_id, 0);
        last_frame = std::max(last_frame, m.frame);
    }
    int r = 0;
    for (auto& [id, row] : rows) {
        row = r++;
    }
    const int px_per_frame = std::max(1, (kMaxWidthPx - kMarginPx) / last_frame);
    cv::Mat img(kTitlePx + std::max(1, r) * kRowPx + 4, kMarginPx + last_frame * px_per_frame, CV_8UC3,
        cv::Scalar::all(255));
    cv::putText(img, title, {4, 15}, cv::FONT_HERSHEY_SIMPLEX, 0.45, cv::Scalar::all(0), 1, cv::LINE_AA);
    for (const auto& [id, row] : rows) {
        cv::putText(img, std::to_string(id), {4, kTitlePx + row * kRowPx + kRowPx - 1}, cv::FONT_HERSHEY_PLAIN, 0.8,
            cv::Scalar::all(0), 1);
    }
    for (const mot::MotMatch& m : matches) {
        const int y = kTitlePx + rows[m.gt_id] * kRowPx;
        const int x = kMarginPx + (m.frame - 1) * px_per_frame;
        cv::Scalar colour(170, 170, 170);
        if (m.result_id >= 0) {
            // A colour per result id: hues spread by the golden angle.
            cv::Mat hsv(1, 1, CV_8UC3,
                cv::Scalar((static_cast<unsigned>(m.result_id) * 47U) % 180U, 200, 210));
            cv::Mat bgr;
            cv::cvtColor(hsv, bgr, cv::COLOR_HSV2BGR);
            const cv::Vec3b c = bgr.at<cv::Vec3b>(0, 0);
            colour = cv::Scalar(c[0], c[1], c[2]);
        }
        cv::rectangle(img, cv::Rect(x, y + 1, px_per_frame, kRowPx - 2), colour, cv::FILLED);
        if (m.id_switch) {
            cv::rectangle(img, cv::Rect(x, y - 1, std::max(2, px_per_frame), kRowPx + 2), cv::Scalar(0, 0, 230),
                cv::FILLED);
        }
    }
    bool ok = false;
    try {
        ok = cv::imwrite(path, img);
    } catch (const cv::Exception&) {
        ok = false;
    }
    if (!ok) {
        *why = path + ": cannot write the image";
    }
    return ok;
}

bool make_plot_dir(const std::string& dir, std::string* why)
{
    std::error_code ec;
    std::filesystem::create_directories(dir, ec);
    if (ec) {
        *why = "--plot " + dir + ": " + ec.message();
        return false;
    }
    return true;
}

int eval_synth(int seeds, const std::string& json, const std::string& plot_dir)
{
    struct Method {
        const char* name;
        mot::Association association;
        bool meanshift;
        bool sort; // the SORT-like baseline instead of the particle filters
    };
    const Method methods[] = {{"ocellus", mot::Association::NearestGated, true, false},
        {"ocellus_hungarian", mot::Association::Hungarian, true, false},
        {"bpf_no_meanshift", mot::Association::NearestGated, false, false},
        {"sort_like", mot::Association::Hungarian, false, true}};
    nlohmann::json doc = tool_document("mot", "synthetic crossing sequences, seeds 1.." + std::to_string(seeds));
    struct Scene {
        const char* suffix = "";
        mot::synth::SynthParams params;
    };
    const Scene scenes[] = {{"", mot::synth::crossing_pair()}, {"@crowd", mot::synth::crowd_scene()}};
    for (const Scene& scene : scenes) {
        std::vector<mot::synth::SynthSequence> seqs;
        mot::synth::SynthParams sp = scene.params;
        for (int seed = 1; seed <= seeds; ++seed) {
            sp.seed = static_cast<uint64_t>(seed);
            seqs.push_back(mot::synth::make_sequence(sp));
        }
        for (const Method& m : methods) {
            mot::MotScores total;
            double iou_sum = 0;
            double seconds = 0;
            int frames = 0;
            for (std::size_t k = 0; k < seqs.size(); ++k) {
                const mot::synth::SynthSequence& seq = seqs[k];
                mot::TrackerParams p;
                p.image_width = sp.width;
                p.image_height = sp.height;
                p.H_ground_from_image = seq.H_ground_from_image;
                p.particles = 60;
                p.colour.pixel_step = 2;
                p.dynamics_sigma = 1.0;
                p.detection_sigma = 2.0;
                p.gate = 12;
                p.max_spread = 8;
                p.use_meanshift = m.meanshift;
                p.association = m.association;
                p.seed = k + 1;
                mot::MultiTargetTracker tracker;
                mot::SortTracker sort;
                std::string why;
                if (!tracker.configure(p, &why) || !sort.configure(mot::SortParams {}, &why)) {
                    std::fprintf(stderr, "ocellus-eval mot: %s\n", why.c_str());
                    return 1;
                }
                std::vector<mot::MotBox> out;
                for (std::size_t f = 0; f < seq.frames.size(); ++f) {
                    const cv::Mat& img = seq.frames[f];
                    ImageView v;
                    v.data = img.data;
                    v.stride_bytes = static_cast<int>(img.step);
                    v.width = img.cols;
                    v.height = img.rows;
                    v.format = PixelFormat::Bgr8;
                    const std::vector<mot::Detection>& d = seq.detections[f];
                    const auto t0 = std::chrono::steady_clock::now();
                    if (m.sort) {
                        sort.process(d.data(), static_cast<int>(d.size()));
                    } else if (!tracker.process(v, d.data(), static_cast<int>(d.size()), &why)) {
                        std::fprintf(stderr, "ocellus-eval mot: %s\n", why.c_str());
                        return 1;
                    }
                    seconds += std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
                    ++frames;
                    const int count = m.sort ? sort.track_count() : tracker.track_count();
                    for (int i = 0; i < count; ++i) {
                        const mot::TrackOutput& t = m.sort ? sort.tracks()[i] : tracker.tracks()[i];
                        mot::MotBox b;
                        b.frame = static_cast<int>(f) + 1;
                        b.id = t.id;
                        b.left_px = t.left_px;
                        b.top_px = t.top_px;
                        b.width_px = t.width_px;
                        b.height_px = t.height_px;
                        out.push_back(b);
                    }
                }
                std::vector<mot::MotMatch> matches;
                accumulate(mot::score_mot(seq.gt, out, mot::MotMetricsParams {}, plot_dir.empty() ? nullptr : &matches),
                    &total, &iou_sum);
                if (!plot_dir.empty() && k == 0) {
                    const std::string scene_name = scene.suffix[0] != '\0' ? scene.suffix + 1 : "crossing";
                    const std::string title = std::string(m.name) + " on " + scene_name + ", seed 1";
                    std::string path = plot_dir;
                    path += "/mot_";
                    path += m.name;
                    path += "_";
                    path += scene_name;
                    path += ".png";
                    if (!write_identity_timeline(matches, title, path, &why)) {
                        std::fprintf(stderr, "ocellus-eval mot: --plot: %s\n", why.c_str());
                        return 1;
                    }
                }
            }
            nlohmann::json j = scores_json(total);
            j["fps"] = seconds > 0 ? frames / seconds : 0.0;
            j["frames"] = frames;
            const std::string key = std::string(m.name) + scene.suffix;
            doc["methods"][key] = j;
            std::fprintf(stderr,
                "%-26s MOTA %6.3f  MOTP %5.3f  IDF1 %5.3f  IDSW %d  FM %d  MT %d PT %d ML %d  %.1f fps\n", key.c_str(),
                total.mota, total.motp, total.idf1, total.id_switches, total.fragmentations, total.mt, total.pt,
                total.ml, j["fps"].get<double>());
        }
        doc["image_size"] = std::to_string(sp.width) + "x" + std::to_string(sp.height);
    }
    return write_tool_json(json, doc) ? 0 : 1;
}

} // namespace

int eval_mot(const std::vector<std::string>& args)
{
    std::string gt_path;
    std::string res_path;
    std::string name;
    std::string json = "-";
    mot::MotMetricsParams params;
    bool synth = false;
    int seeds = 4;
    std::string plot_dir;
    for (std::size_t i = 1; i < args.size(); ++i) {
        const bool has_value = i + 1 < args.size();
        if (has_value && args[i] == "--gt") {
            gt_path = args[++i];
        } else if (has_value && args[i] == "--res") {
            res_path = args[++i];
        } else if (has_value && args[i] == "--name") {
            name = args[++i];
        } else if (args[i] == "--synth") {
            synth = true;
        } else if (has_value && args[i] == "--seeds") {
            seeds = std::atoi(args[++i].c_str());
            if (seeds < 1 || seeds > 100) {
                std::fprintf(stderr, "ocellus-eval mot: --seeds wants 1..100\n");
                return kExitUsage;
            }
        } else if (has_value && args[i] == "--json") {
            json = args[++i];
        } else if (has_value && args[i] == "--plot") {
            plot_dir = args[++i];
        } else if (has_value && args[i] == "--iou") {
            char* end = nullptr;
            params.iou_threshold = std::strtod(args[i + 1].c_str(), &end);
            if (end == args[i + 1].c_str() || *end != '\0') {
                std::fprintf(stderr, "ocellus-eval mot: --iou wants a number, not %s\n", args[i + 1].c_str());
                return kExitUsage;
            }
            ++i;
        } else {
            std::fprintf(stderr, "ocellus-eval mot: unknown argument %s\n", args[i].c_str());
            return kExitUsage;
        }
    }
    std::string why;
    if (!plot_dir.empty() && !make_plot_dir(plot_dir, &why)) {
        std::fprintf(stderr, "ocellus-eval mot: %s\n", why.c_str());
        return 1;
    }
    if (synth) {
        return eval_synth(seeds, json, plot_dir);
    }
    if (gt_path.empty() || res_path.empty()) {
        std::fprintf(stderr, "ocellus-eval mot: needs --gt FILE and --res FILE\n");
        return kExitUsage;
    }
    if (!params.valid(&why)) {
        std::fprintf(stderr, "ocellus-eval mot: --iou: %s\n", why.c_str());
        return kExitUsage;
    }
    std::vector<mot::MotBox> gt;
    std::vector<mot::MotBox> res;
    if (!mot::read_mot_file(gt_path, mot::MotFileKind::GroundTruth, &gt, &why) ||
        !mot::read_mot_file(res_path, mot::MotFileKind::Result, &res, &why)) {
        std::fprintf(stderr, "ocellus-eval mot: %s\n", why.c_str());
        return 1;
    }
    if (name.empty()) {
        name = file_stem(res_path);
    }
    std::vector<mot::MotMatch> matches;
    const mot::MotScores s = mot::score_mot(gt, res, params, plot_dir.empty() ? nullptr : &matches);
    if (!plot_dir.empty() &&
        !write_identity_timeline(matches, name + " on " + gt_path, plot_dir + "/mot_" + name + ".png", &why)) {
        std::fprintf(stderr, "ocellus-eval mot: --plot: %s\n", why.c_str());
        return 1;
    }
    nlohmann::json doc = tool_document("mot", gt_path + " " + res_path);
    doc["iou_threshold"] = params.iou_threshold;
    doc["methods"][name] = scores_json(s);
    std::fprintf(stderr, "%-20s MOTA %6.3f  MOTP %5.3f  IDF1 %5.3f  IDSW %d  FM %d  MT %d PT %d ML %d\n", name.c_str(),
        s.mota, s.motp, s.idf1, s.id_switches, s.fragmentations, s.mt, s.pt, s.ml);
    return write_tool_json(json, doc) ? 0 : 1;
}

} // namespace ocellus
