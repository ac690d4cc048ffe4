// CLEAR-MOT and identity scores; see metrics.h for the definitions followed.

#include "mot/metrics.h"

#include "mot/assignment.h"

#include <algorithm>
#include <cerrno>
#include <charconv>
#include <cmath>
#include <cstring>
#include <fstream>
#include <map>
#include <sstream>
#include <system_error>
#include <unordered_map>
#include <utility>

namespace ocellus::mot {

namespace {

constexpr int kMinColumns = 6;
constexpr int kFlagColumn = 6; // 0-based index of the ground truth "consider" flag / result confidence

bool fail(std::string* why, const std::string& msg)
{
    if (why) {
        *why = msg;
    }
    return false;
}

std::string_view trim(std::string_view s)
{
    while (!s.empty() && (s.front() == ' ' || s.front() == '\t' || s.front() == '\r')) {
        s.remove_prefix(1);
    }
    while (!s.empty() && (s.back() == ' ' || s.back() == '\t' || s.back() == '\r')) {
        s.remove_suffix(1);
    }
    return s;
}

bool parse_double(std::string_view s, double* out)
{
    s = trim(s);
    if (s.empty()) {
        return false;
    }
    // std::from_chars for double is in libstdc++ 11+; strtod needs a terminated copy.
    char buf[64];
    if (s.size() >= sizeof buf) {
        return false;
    }
    std::memcpy(buf, s.data(), s.size());
    buf[s.size()] = '\0';
    char* end = nullptr;
    errno = 0;
    const double v = std::strtod(buf, &end);
    if (end != buf + s.size() || errno == ERANGE || !std::isfinite(v)) {
        return false;
    }
    *out = v;
    return true;
}

} // namespace

bool parse_mot_text(
    std::string_view text, const std::string& name, MotFileKind kind, std::vector<MotBox>* out, std::string* why)
{
    out->clear();
    std::map<std::pair<int, int>, int> first_line; // (frame, id) -> line
    int line_no = 0;
    std::size_t pos = 0;
    while (pos <= text.size()) {
        const std::size_t nl = text.find('\n', pos);
        const std::string_view line = trim(text.substr(pos, nl == std::string_view::npos ? text.npos : nl - pos));
        pos = nl == std::string_view::npos ? text.size() + 1 : nl + 1;
        ++line_no;
        if (line.empty() || line.front() == '#') {
            continue;
        }
        const std::string where = name + ":" + std::to_string(line_no) + ": ";
        double v[10] = {};
        int n = 0;
        std::size_t start = 0;
        while (true) {
            const std::size_t comma = line.find(',', start);
            const std::string_view field = line.substr(start, comma == line.npos ? line.npos : comma - start);
            if (n < 10) {
                if (!parse_double(field, &v[n])) {
                    return fail(why,
                        where + "column " + std::to_string(n + 1) + " is not a number: '" + std::string(trim(field)) +
                            "'");
                }
            }
            ++n;
            if (comma == line.npos) {
                break;
            }
            start = comma + 1;
        }
        if (n < kMinColumns) {
            return fail(why,
                where + "expected at least 6 comma-separated columns (frame,id,left,top,width,height), got " +
                    std::to_string(n));
        }
        if (v[0] != std::floor(v[0]) || v[0] < 1 || v[0] > 1e9) {
            return fail(why, where + "frame must be a positive integer");
        }
        if (v[1] != std::floor(v[1]) || std::abs(v[1]) > 1e9) {
            return fail(why, where + "id must be an integer");
        }
        if (kind != MotFileKind::Detections && v[1] < 0) {
            return fail(why, where + "id must be >= 0 in ground truth and results");
        }
        if (v[4] < 0 || v[5] < 0) {
            return fail(why, where + "width and height must be >= 0");
        }
        MotBox b;
        b.frame = static_cast<int>(v[0]);
        b.id = static_cast<int>(v[1]);
        b.left_px = v[2];
        b.top_px = v[3];
        b.width_px = v[4];
        b.height_px = v[5];
        b.confidence = n > kFlagColumn ? v[kFlagColumn] : 1.0;
        if (kind == MotFileKind::GroundTruth && n > kFlagColumn && b.confidence == 0.0) {
            continue;
        }
        if (kind != MotFileKind::Detections) {
            const auto [it, inserted] = first_line.emplace(std::make_pair(b.frame, b.id), line_no);
            if (!inserted) {
                return fail(why,
                    where + "id " + std::to_string(b.id) + " appears twice in frame " + std::to_string(b.frame) +
                        " (first at line " + std::to_string(it->second) + ")");
            }
        }
        out->push_back(b);
    }
    return true;
}

bool read_mot_file(const std::string& path, MotFileKind kind, std::vector<MotBox>* out, std::string* why)
{
    std::ifstream in(path, std::ios::binary);
    if (!in) {
        return fail(why, path + ": cannot open: " + std::generic_category().message(errno));
    }
    std::ostringstream ss;
    ss << in.rdbuf();
    return parse_mot_text(ss.str(), path, kind, out, why);
}

double box_iou(const MotBox& a, const MotBox& b)
{
    const double x0 = std::max(a.left_px, b.left_px);
    const double y0 = std::max(a.top_px, b.top_px);
    const double x1 = std::min(a.left_px + a.width_px, b.left_px + b.width_px);
    const double y1 = std::min(a.top_px + a.height_px, b.top_px + b.height_px);
    const double inter = std::max(0.0, x1 - x0) * std::max(0.0, y1 - y0);
    const double uni = a.width_px * a.height_px + b.width_px * b.height_px - inter;
    return uni > 0 ? inter / uni : 0.0;
}

bool MotMetricsParams::valid(std::string* why) const
{
    if (!(iou_threshold > 0 && iou_threshold <= 1)) {
        return fail(why, "iou_threshold must be in (0, 1]");
    }
    if (!(mostly_lost_ratio >= 0 && mostly_lost_ratio < mostly_tracked_ratio && mostly_tracked_ratio <= 1)) {
        return fail(why, "need 0 <= mostly_lost_ratio < mostly_tracked_ratio <= 1");
    }
    return true;
}

namespace {

struct Indexed {
    std::vector<int> dense_id; // per box
    int count = 0;
};

Indexed index_ids(const std::vector<MotBox>& boxes)
{
    Indexed ix;
    std::unordered_map<int, int> map;
    ix.dense_id.reserve(boxes.size());
    for (const MotBox& b : boxes) {
        const auto [it, inserted] = map.emplace(b.id, ix.count);
        ix.count += inserted;
        ix.dense_id.push_back(it->second);
    }
    return ix;
}

// Box indices grouped by frame, frames ascending.
std::map<int, std::vector<int>> by_frame(const std::vector<MotBox>& boxes)
{
    std::map<int, std::vector<int>> m;
    for (int i = 0; i < static_cast<int>(boxes.size()); ++i) {
        m[boxes[i].frame].push_back(i);
    }
    return m;
}

} // namespace

MotScores score_mot(const std::vector<MotBox>& gt, const std::vector<MotBox>& result, const MotMetricsParams& params,
    std::vector<MotMatch>* matches)
{
    if (matches != nullptr) {
        matches->clear();
    }
    MotScores s;
    const double thr = params.iou_threshold;
    const Indexed gix = index_ids(gt);
    const Indexed rix = index_ids(result);
    const int G = gix.count;
    const int R = rix.count;
    s.gt_boxes = static_cast<int>(gt.size());
    s.result_boxes = static_cast<int>(result.size());
    s.gt_tracks = G;
    s.result_tracks = R;

    const std::map<int, std::vector<int>> gt_frames = by_frame(gt);
    const std::map<int, std::vector<int>> res_frames = by_frame(result);
    const std::vector<int> empty;

    std::vector<int> last_match(G, -1); // result dense id a gt track was last matched to
    std::vector<char> matched_prev(G, 0); // matched in the track's previous present frame
    std::vector<char> ever_matched(G, 0);
    std::vector<int> frames_present(G, 0);
    std::vector<int> frames_matched(G, 0);
    std::vector<int> overlap(static_cast<std::size_t>(G) * R, 0); // frames with IoU >= thr per (gt, res)

    Assignment solver;
    std::vector<double> iou;
    std::vector<double> cost;
    std::vector<int> gt_match;
    std::vector<char> res_taken;
    std::vector<int> free_g;
    std::vector<int> free_r;
    std::vector<int> row_to_col;
    double iou_sum = 0;

    for (const auto& [frame, gidx] : gt_frames) {
        const auto rit = res_frames.find(frame);
        const std::vector<int>& ridx = rit == res_frames.end() ? empty : rit->second;
        const int ng = static_cast<int>(gidx.size());
        const int nr = static_cast<int>(ridx.size());
        iou.assign(static_cast<std::size_t>(ng) * nr, 0.0);
        for (int a = 0; a < ng; ++a) {
            for (int b = 0; b < nr; ++b) {
                const double o = box_iou(gt[gidx[a]], result[ridx[b]]);
                iou[static_cast<std::size_t>(a) * nr + b] = o;
                if (o >= thr) {
                    ++overlap[static_cast<std::size_t>(gix.dense_id[gidx[a]]) * R + rix.dense_id[ridx[b]]];
                }
            }
        }
        gt_match.assign(ng, -1);
        res_taken.assign(nr, 0);
        // Keep previous correspondences that still qualify.
        for (int a = 0; a < ng; ++a) {
            const int g = gix.dense_id[gidx[a]];
            if (last_match[g] < 0) {
                continue;
            }
            for (int b = 0; b < nr; ++b) {
                if (!res_taken[b] && rix.dense_id[ridx[b]] == last_match[g] &&
                    iou[static_cast<std::size_t>(a) * nr + b] >= thr) {
                    gt_match[a] = b;
                    res_taken[b] = 1;
                    break;
                }
            }
        }
        // Hungarian on the rest, maximising IoU.
        free_g.clear();
        free_r.clear();
        for (int a = 0; a < ng; ++a) {
            if (gt_match[a] < 0) {
                free_g.push_back(a);
            }
        }
        for (int b = 0; b < nr; ++b) {
            if (!res_taken[b]) {
                free_r.push_back(b);
            }
        }
        if (!free_g.empty() && !free_r.empty()) {
            const int fg = static_cast<int>(free_g.size());
            const int fr = static_cast<int>(free_r.size());
            cost.assign(static_cast<std::size_t>(fg) * fr, Assignment::kForbidden);
            for (int i = 0; i < fg; ++i) {
                for (int j = 0; j < fr; ++j) {
                    const double o = iou[static_cast<std::size_t>(free_g[i]) * nr + free_r[j]];
                    if (o >= thr) {
                        cost[static_cast<std::size_t>(i) * fr + j] = 1.0 - o;
                    }
                }
            }
            row_to_col.assign(fg, -1);
            solver.solve(cost.data(), fg, fr, row_to_col.data());
            for (int i = 0; i < fg; ++i) {
                if (row_to_col[i] >= 0) {
                    gt_match[free_g[i]] = free_r[row_to_col[i]];
                    res_taken[free_r[row_to_col[i]]] = 1;
                }
            }
        }
        int frame_matches = 0;
        for (int a = 0; a < ng; ++a) {
            const int g = gix.dense_id[gidx[a]];
            ++frames_present[g];
            const int b = gt_match[a];
            if (b < 0) {
                matched_prev[g] = 0;
                if (matches != nullptr) {
                    matches->push_back({frame, gt[gidx[a]].id, -1, false});
                }
                continue;
            }
            ++frame_matches;
            ++frames_matched[g];
            iou_sum += iou[static_cast<std::size_t>(a) * nr + b];
            const int r = rix.dense_id[ridx[b]];
            const bool id_switch = last_match[g] >= 0 && last_match[g] != r;
            s.id_switches += id_switch ? 1 : 0;
            if (matches != nullptr) {
                matches->push_back({frame, gt[gidx[a]].id, result[ridx[b]].id, id_switch});
            }
            if (ever_matched[g] && !matched_prev[g]) {
                ++s.fragmentations;
            }
            last_match[g] = r;
            ever_matched[g] = 1;
            matched_prev[g] = 1;
        }
        s.matches += frame_matches;
        s.false_negatives += ng - frame_matches;
        s.false_positives += nr - frame_matches;
    }
    // Result boxes in frames without any ground truth are all false positives.
    for (const auto& [frame, ridx] : res_frames) {
        if (gt_frames.find(frame) == gt_frames.end()) {
            s.false_positives += static_cast<int>(ridx.size());
        }
    }
    for (int g = 0; g < G; ++g) {
        const double ratio = frames_present[g] > 0 ? static_cast<double>(frames_matched[g]) / frames_present[g] : 0.0;
        if (ratio >= params.mostly_tracked_ratio) {
            ++s.mt;
        } else if (ratio <= params.mostly_lost_ratio) {
            ++s.ml;
        } else {
            ++s.pt;
        }
    }
    s.mota = s.gt_boxes > 0
        ? 1.0 - static_cast<double>(s.false_negatives + s.false_positives + s.id_switches) / s.gt_boxes
        : 0.0;
    s.motp = s.matches > 0 ? iou_sum / s.matches : 0.0;

    // Identity matching over the whole sequence.
    if (G > 0 && R > 0) {
        // Pairs that never overlap cost 0 rather than being forbidden: forbidding them would make the
        // solver maximise the number of overlapping pairs first and their frame counts only second.
        cost.assign(static_cast<std::size_t>(G) * R, 0.0);
        for (std::size_t k = 0; k < cost.size(); ++k) {
            cost[k] = -static_cast<double>(overlap[k]);
        }
        row_to_col.assign(G, -1);
        solver.solve(cost.data(), G, R, row_to_col.data());
        for (int g = 0; g < G; ++g) {
            if (row_to_col[g] >= 0) {
                s.idtp += overlap[static_cast<std::size_t>(g) * R + row_to_col[g]];
            }
        }
    }
    s.idfn = s.gt_boxes - s.idtp;
    s.idfp = s.result_boxes - s.idtp;
    s.idp = s.result_boxes > 0 ? static_cast<double>(s.idtp) / s.result_boxes : 0.0;
    s.idr = s.gt_boxes > 0 ? static_cast<double>(s.idtp) / s.gt_boxes : 0.0;
    s.idf1 = s.gt_boxes + s.result_boxes > 0 ? 2.0 * s.idtp / (s.gt_boxes + s.result_boxes) : 0.0;
    return s;
}

} // namespace ocellus::mot
