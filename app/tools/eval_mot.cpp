// ocellus-eval mot: MOTChallenge scores of any tracker's output.
//
//   ocellus-eval mot --gt FILE --res FILE [--name NAME] [--iou T] --json FILE
//       CLEAR-MOT (MOTA, MOTP as mean IoU, identity switches, fragmentations, MT/PT/ML) and IDF1/IDP/IDR
//       of a result file against a gt.txt (algorithms/mot/metrics.h). The method is keyed by --name,
//       by default the result file's name without directory and extension.

#include "mot/metrics.h"
#include "tools/json_out.h"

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
        {"id_switches", s.id_switches}, {"fragmentations", s.fragmentations}, {"mt", s.mt}, {"pt", s.pt},
        {"ml", s.ml}, {"gt_boxes", s.gt_boxes}, {"result_boxes", s.result_boxes}, {"matches", s.matches},
        {"false_positives", s.false_positives}, {"false_negatives", s.false_negatives},
        {"gt_tracks", s.gt_tracks}, {"result_tracks", s.result_tracks}, {"idtp", s.idtp}};
}

} // namespace

int eval_mot(const std::vector<std::string>& args)
{
    std::string gt_path;
    std::string res_path;
    std::string name;
    std::string json = "-";
    mot::MotMetricsParams params;
    for (std::size_t i = 1; i < args.size(); ++i) {
        const bool has_value = i + 1 < args.size();
        if (has_value && args[i] == "--gt") {
            gt_path = args[++i];
        } else if (has_value && args[i] == "--res") {
            res_path = args[++i];
        } else if (has_value && args[i] == "--name") {
            name = args[++i];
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
