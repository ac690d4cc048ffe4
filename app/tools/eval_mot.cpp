// ocellus-eval mot: MOTChallenge scores of any tracker's output.
//
//   ocellus-eval mot --gt FILE --res FILE [--name NAME] [--iou T] --json FILE
//       CLEAR-MOT (MOTA, MOTP as mean IoU, identity switches, fragmentations, MT/PT/ML) and IDF1/IDP/IDR
//       of a result file against a gt.txt (algorithms/mot/metrics.h). The method is keyed by --name,
//       by default the result file's name without directory and extension.
//
//   ocellus-eval mot --synth [--seeds N] --json FILE
//       the tracker on N generated crossing sequences and N crowd scenes (keys <method>@crowd)
//       (tests/mot/synth_sequence.h, seeds 1..N) with their noisy detections, as methods `ocellus` (mean-shift, the
//       paper's nearest gated association), `ocellus_hungarian` (one-to-one association), `bpf_no_meanshift` (Okuma et
//       al.'s boosted particle filter) and `sort_like` (Kalman + Hungarian on IoU, sort_tracker.h). Scores are summed
//       over the sequences (MOTA, IDF1 from the summed counts, MOTP weighted by matches); fps is the
//       tracker alone, single thread.

#include "../../tests/mot/synth_sequence.h"
#include "mot/metrics.h"
#include "mot/sort_tracker.h"
#include "mot/tracker.h"
#include "tools/json_out.h"

#include <algorithm>
#include <chrono>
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

int eval_synth(int seeds, const std::string& json)
{
    struct Method {
        const char* name;
        bool meanshift;
        mot::Association association;
        bool sort; // the SORT-like baseline instead of the particle filters
    };
    const Method methods[] = {{"ocellus", true, mot::Association::NearestGated, false},
        {"ocellus_hungarian", true, mot::Association::Hungarian, false},
        {"bpf_no_meanshift", false, mot::Association::NearestGated, false},
        {"sort_like", false, mot::Association::Hungarian, true}};
    nlohmann::json doc = tool_document("mot", "synthetic crossing sequences, seeds 1.." + std::to_string(seeds));
    struct Scene {
        const char* suffix;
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
                accumulate(mot::score_mot(seq.gt, out, mot::MotMetricsParams {}), &total, &iou_sum);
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
    if (synth) {
        return eval_synth(seeds, json);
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
    const mot::MotScores s = mot::score_mot(gt, res, params);
    nlohmann::json doc = tool_document("mot", gt_path + " " + res_path);
    doc["iou_threshold"] = params.iou_threshold;
    doc["methods"][name] = scores_json(s);
    std::fprintf(stderr, "%-20s MOTA %6.3f  MOTP %5.3f  IDF1 %5.3f  IDSW %d  FM %d  MT %d PT %d ML %d\n", name.c_str(),
        s.mota, s.motp, s.idf1, s.id_switches, s.fragmentations, s.mt, s.pt, s.ml);
    return write_tool_json(json, doc) ? 0 : 1;
}

} // namespace ocellus
