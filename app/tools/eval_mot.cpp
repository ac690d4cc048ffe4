// ocellus-eval mot: MOTChallenge scores of any tracker's output.
//
//   ocellus-eval mot --gt FILE --res FILE [--name NAME] [--iou T] [--plot DIR] --json FILE
//       CLEAR-MOT (MOTA, MOTP as mean IoU, identity switches, fragmentations, MT/PT/ML) and IDF1/IDP/IDR
//       of a result file against a gt.txt (algorithms/mot/metrics.h). The method is keyed by --name,
//       by default the result file's name without directory and extension.
//
//   ocellus-eval mot --synth [--seeds N] [--scenes crossing,crowd,pan] [--plot DIR] --json FILE
//       the tracker on N generated crossing sequences, N crowd scenes (keys <method>@crowd) and the four
//       300-frame panning-camera scenes, each tracked with N tracker seeds (keys <method>@pan, also each
//       particle filter without camera-motion compensation, <method>_no_motion_compensation@pan)
//       (tests/mot/synth_sequence.h, seeds 1..N) with their noisy detections, as methods `ocellus` (mean-shift, the
//       paper's nearest gated association), `ocellus_hungarian` (one-to-one association), `bpf_no_meanshift` (Okuma et
//       al.'s boosted particle filter) and `sort_like` (Kalman + Hungarian on IoU, sort_tracker.h). Scores are summed
//       over the sequences (MOTA, IDF1 from the summed counts, MOTP weighted by matches); fps is the
//       tracker alone, single thread.
//
//   ocellus-eval mot --seq DIR [--seq DIR ...] [--plot DIR] --json FILE
//       the same methods (with and without motion compensation) on MOTChallenge folders (seqinfo.ini, img1/,
//       gt/gt.txt, det/det.txt), scores summed over the folders. A `groundHomography=h11,...,h33` line in
//       seqinfo.ini gives the image-to-ground homography (decimetres); without it the tracker runs on the
//       image plane with its pixel defaults.
//
//   ocellus-eval mot --video FILE [--frames N] [--detect-scale S] [--res-dir DIR] --json FILE
//       a video without ground truth (e.g. opencv-doc's vtest.avi): OpenCV's HOG people detector on every
//       frame (timed apart, `detect_ms`), then `ocellus`, `bpf_no_meanshift` and `sort_like` on the same
//       detections in the image plane. Per method: `tracks` (identities used), `mean_track_frames`,
//       `id_changes` (a track that starts within 25 frames of another's end and within one box width
//       of where that one was last seen: the same person under a new identity) and `fps` (the tracker
//       alone). --res-dir writes each method's tracks as a MOTChallenge result file (<method>.txt).
//
//   ocellus-eval mot --write-seq DIR
//       writes the four panning scenes in that layout (PNG frames, exact gt.txt, the noisy det.txt).
//
//   --per-sequence (with --synth or --seq) adds each sequence's scores, "sequences": {<sequence>[#run]: {<method>:
//   scores}}, to find the sequences where two methods differ; --plot then draws every sequence.
//
//   --plot DIR writes an identity timeline per method (and, with --synth, per scene's first sequence):
//   one row per ground-truth track, one column per frame, coloured by the result track it was matched
//   to (one colour per result id), grey where it was missed, white where the target is absent, and a
//   red tick at each identity switch.

#include "../../tests/mot/synth_sequence.h"
#include "mot/detector.h"
#include "mot/metrics.h"
#include "mot/sort_tracker.h"
#include "mot/tracker.h"
#include "tools/cli_args.h"
#include "tools/json_out.h"

#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>
#include <opencv2/videoio.hpp>

#include <algorithm>
#include <chrono>
#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <map>
#include <span>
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

// Creates the folder an option names (`flag` in the message).
bool make_dir(const char* flag, const std::string& dir, std::string* why)
{
    std::error_code ec;
    std::filesystem::create_directories(dir, ec);
    if (ec) {
        *why = std::string(flag) + " " + dir + ": " + ec.message();
        return false;
    }
    return true;
}

// One scored sequence as the tracker sees it: Bgr8 frames, ground truth, detections per frame and the
// image-to-ground homography of the first frame (identity: the image plane).
struct EvalSequence {
    std::string name;
    std::vector<cv::Mat> frames;
    std::vector<mot::MotBox> gt;
    std::vector<std::vector<mot::Detection>> detections;
    cv::Matx33d H_ground_from_image = cv::Matx33d::eye();
    bool ground_plane = false; // H is a metric ground plane (decimetres), else pixels
};

struct Method {
    const char* name;
    mot::Association association;
    bool meanshift;
    bool sort; // the SORT-like baseline instead of the particle filters
    bool motion_compensation;
};

// The tracker's settings for the evaluation: the ground units of the generated scenes are decimetres;
// on the image plane (a MOTChallenge folder without a homography) the library's pixel defaults.
mot::TrackerParams eval_params(const EvalSequence& seq, const Method& m, uint64_t seed)
{
    mot::TrackerParams p;
    p.image_width = seq.frames.empty() ? 0 : seq.frames[0].cols;
    p.image_height = seq.frames.empty() ? 0 : seq.frames[0].rows;
    p.H_ground_from_image = seq.H_ground_from_image;
    p.particles = 60;
    p.colour.pixel_step = 2;
    if (seq.ground_plane) {
        p.dynamics_sigma = 0.5;
        p.damping = 0.5; // the velocity decays when no detection holds it (through an occlusion)
        p.detection_sigma = 2.0;
        p.gate = 12;
        p.max_spread = 8;
    }
    p.use_meanshift = m.meanshift;
    p.association = m.association;
    p.motion_compensation = m.motion_compensation;
    p.seed = seed;
    return p;
}

// One frame through the method (the SORT-like baseline or a particle filter), its time added to *seconds;
// false with the tracker's reason when it refuses the frame. The tracks are then method_tracks().
bool track_frame(const Method& m, const cv::Mat& img, const std::vector<mot::Detection>& d,
    mot::MultiTargetTracker& tracker, mot::SortTracker& sort, double* seconds, std::string* why)
{
    const auto t0 = std::chrono::steady_clock::now();
    if (m.sort) {
        sort.process(d.data(), static_cast<int>(d.size()));
    } else if (!tracker.process(view_of(img, 0), d.data(), static_cast<int>(d.size()), why)) {
        return false;
    }
    *seconds += std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
    return true;
}

std::span<const mot::TrackOutput> method_tracks(
    const Method& m, const mot::MultiTargetTracker& tracker, const mot::SortTracker& sort)
{
    return {m.sort ? sort.tracks() : tracker.tracks(),
        static_cast<std::size_t>(m.sort ? sort.track_count() : tracker.track_count())};
}

// Runs every method on every sequence, `runs` times with other tracker seeds (a fixed scene set scored over
// several random streams), sums the scores per method and adds them to doc["methods"] as <method><suffix>.
// With per_sequence each sequence's scores also go to doc["sequences"][<sequence>[#run]][<method>], and
// --plot draws every sequence's first run, not only the first sequence's.
int run_methods(const std::vector<EvalSequence>& seqs, int runs, const std::vector<Method>& methods,
    const std::string& suffix, const std::string& plot_dir, bool per_sequence, nlohmann::json* doc)
{
    for (const Method& m : methods) {
        mot::MotScores total;
        double iou_sum = 0;
        double seconds = 0;
        int frames = 0;
        int mc_failures = 0;
        for (std::size_t run = 0; run < seqs.size() * static_cast<std::size_t>(runs); ++run) {
            const std::size_t k = run % seqs.size();
            const EvalSequence& seq = seqs[k];
            const mot::TrackerParams p = eval_params(seq, m, run + 1);
            mot::MultiTargetTracker tracker;
            mot::SortTracker sort;
            std::string why;
            if (!tracker.configure(p, &why) || !sort.configure(mot::SortParams {}, &why)) {
                std::fprintf(stderr, "ocellus-eval mot: %s: %s\n", seq.name.c_str(), why.c_str());
                return 1;
            }
            std::vector<mot::MotBox> out;
            for (std::size_t f = 0; f < seq.frames.size(); ++f) {
                if (!track_frame(m, seq.frames[f], seq.detections[f], tracker, sort, &seconds, &why)) {
                    std::fprintf(stderr, "ocellus-eval mot: %s frame %zu: %s\n", seq.name.c_str(), f + 1, why.c_str());
                    return 1;
                }
                ++frames;
                for (const mot::TrackOutput& t : method_tracks(m, tracker, sort)) {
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
            if (!m.sort && m.motion_compensation) {
                mc_failures += tracker.camera_motion().failures();
            }
            std::vector<mot::MotMatch> matches;
            const mot::MotScores sc =
                mot::score_mot(seq.gt, out, mot::MotMetricsParams {}, plot_dir.empty() ? nullptr : &matches);
            accumulate(sc, &total, &iou_sum);
            if (per_sequence) {
                const std::string key =
                    seq.name + suffix + (runs > 1 ? "#" + std::to_string(run / seqs.size() + 1) : "");
                (*doc)["sequences"][key][m.name] = scores_json(sc);
            }
            if (!plot_dir.empty() && (run == 0 || (per_sequence && run < seqs.size()))) {
                const std::string title = std::string(m.name) + " on " + seq.name;
                const std::string path = plot_dir + "/mot_" + m.name + "_" + seq.name + ".png";
                if (!write_identity_timeline(matches, title, path, &why)) {
                    std::fprintf(stderr, "ocellus-eval mot: --plot: %s\n", why.c_str());
                    return 1;
                }
            }
        }
        nlohmann::json j = scores_json(total);
        j["fps"] = seconds > 0 ? frames / seconds : 0.0;
        j["frames"] = frames;
        j["sequences"] = seqs.size();
        j["tracker_runs"] = runs;
        if (!m.sort) {
            j["motion_compensation"] = m.motion_compensation;
            if (m.motion_compensation) {
                j["motion_failed_frames"] = mc_failures;
            }
        }
        const std::string key = std::string(m.name) + suffix;
        (*doc)["methods"][key] = j;
        std::fprintf(stderr, "%-40s MOTA %6.3f  MOTP %5.3f  IDF1 %5.3f  IDSW %d  FM %d  MT %d PT %d ML %d  %.1f fps\n",
            key.c_str(), total.mota, total.motp, total.idf1, total.id_switches, total.fragmentations, total.mt, total.pt,
            total.ml, j["fps"].get<double>());
    }
    return 0;
}

EvalSequence from_synth(const mot::synth::SynthParams& sp, const std::string& name)
{
    mot::synth::SynthSequence s = mot::synth::make_sequence(sp);
    EvalSequence e;
    e.name = name;
    e.frames = std::move(s.frames);
    e.gt = std::move(s.gt);
    e.detections = std::move(s.detections);
    e.H_ground_from_image = s.H_ground_from_image;
    e.ground_plane = true;
    return e;
}

const std::vector<Method>& particle_methods()
{
    static const std::vector<Method> m = {{"ocellus", mot::Association::NearestGated, true, false, true},
        {"ocellus_hungarian", mot::Association::Hungarian, true, false, true},
        {"bpf_no_meanshift", mot::Association::NearestGated, false, false, true},
        {"sort_like", mot::Association::Hungarian, false, true, false}};
    return m;
}

// The panning scenes also run without camera-motion compensation.
std::vector<Method> with_and_without_motion_compensation()
{
    std::vector<Method> m = particle_methods();
    m.push_back({"ocellus_no_motion_compensation", mot::Association::NearestGated, true, false, false});
    m.push_back({"ocellus_hungarian_no_motion_compensation", mot::Association::Hungarian, true, false, false});
    m.push_back({"bpf_no_meanshift_no_motion_compensation", mot::Association::NearestGated, false, false, false});
    return m;
}

std::vector<EvalSequence> panning_sequences()
{
    std::vector<EvalSequence> seqs;
    seqs.reserve(mot::synth::kPanningScenes);
    for (int v = 0; v < mot::synth::kPanningScenes; ++v) {
        seqs.push_back(from_synth(mot::synth::panning_scene(v), "pan" + std::to_string(v + 1)));
    }
    return seqs;
}

bool has_scene(const std::string& list, const char* scene)
{
    std::size_t start = 0;
    while (start <= list.size()) {
        const std::size_t comma = std::min(list.find(',', start), list.size());
        if (list.compare(start, comma - start, scene) == 0) {
            return true;
        }
        start = comma + 1;
    }
    return false;
}

int eval_synth(
    int seeds, const std::string& scenes, const std::string& json, const std::string& plot_dir, bool per_sequence)
{
    nlohmann::json doc = tool_document("mot", "synthetic sequences (" + scenes + "), seeds 1.." + std::to_string(seeds));
    struct Scene {
        const char* name = "";
        const char* suffix = "";
        mot::synth::SynthParams params;
    };
    const Scene scenes_seeded[] = {
        {"crossing", "", mot::synth::crossing_pair()}, {"crowd", "@crowd", mot::synth::crowd_scene()}};
    for (const Scene& scene : scenes_seeded) {
        if (!has_scene(scenes, scene.name)) {
            continue;
        }
        std::vector<EvalSequence> seqs;
        mot::synth::SynthParams sp = scene.params;
        for (int seed = 1; seed <= seeds; ++seed) {
            sp.seed = static_cast<uint64_t>(seed);
            seqs.push_back(from_synth(sp, std::string(scene.name) + "_seed" + std::to_string(seed)));
        }
        if (run_methods(seqs, 1, particle_methods(), scene.suffix, plot_dir, per_sequence, &doc) != 0) {
            return 1;
        }
        doc["image_size"] = std::to_string(sp.width) + "x" + std::to_string(sp.height);
    }
    if (has_scene(scenes, "pan")) {
        const std::vector<EvalSequence> seqs = panning_sequences();
        // The four scenes are fixed: --seeds sets how many tracker seeds each is run with.
        if (run_methods(seqs, seeds, with_and_without_motion_compensation(), "@pan", plot_dir, per_sequence, &doc) !=
            0) {
            return 1;
        }
        doc["pan_sequences"] = {{"count", seqs.size()}, {"tracker_runs", seeds}, {"frames_each", seqs[0].frames.size()},
            {"image_size", std::to_string(seqs[0].frames[0].cols) + "x" + std::to_string(seqs[0].frames[0].rows)}};
    }
    return write_tool_json(json, doc) ? 0 : 1;
}

std::string homography_text(const cv::Matx33d& H)
{
    std::string s;
    char buf[32];
    for (int i = 0; i < 9; ++i) {
        std::snprintf(buf, sizeof(buf), "%s%.17g", i ? "," : "", H.val[i]);
        s += buf;
    }
    return s;
}

bool write_text(const std::filesystem::path& path, const std::string& text, std::string* why)
{
    std::FILE* f = std::fopen(path.c_str(), "w");
    if (!f) {
        *why = path.string() + ": cannot write";
        return false;
    }
    const bool written = std::fwrite(text.data(), 1, text.size(), f) == text.size();
    const bool closed = std::fclose(f) == 0;
    if (!written || !closed) {
        *why = path.string() + ": write failed";
        return false;
    }
    return true;
}

// The panning sequences in the MOTChallenge layout: DIR/<name>/{seqinfo.ini, img1/NNNNNN.png, gt/gt.txt,
// det/det.txt}; seqinfo.ini also carries the first frame's image-to-ground homography (groundHomography).
int write_sequences(const std::string& dir)
{
    std::string why;
    for (const EvalSequence& seq : panning_sequences()) {
        const std::filesystem::path root = std::filesystem::path(dir) / ("ocellus-" + seq.name);
        std::error_code ec;
        for (const char* sub : {"img1", "gt", "det"}) {
            std::filesystem::create_directories(root / sub, ec);
            if (ec) {
                std::fprintf(stderr, "ocellus-eval mot: %s: %s\n", (root / sub).c_str(), ec.message().c_str());
                return 1;
            }
        }
        const cv::Mat& f0 = seq.frames[0];
        const std::string ini = "[Sequence]\nname=ocellus-" + seq.name + "\nimDir=img1\nframeRate=25\nseqLength=" +
            std::to_string(seq.frames.size()) + "\nimWidth=" + std::to_string(f0.cols) + "\nimHeight=" +
            std::to_string(f0.rows) + "\nimExt=.png\ngroundHomography=" + homography_text(seq.H_ground_from_image) +
            "\n";
        std::string gt;
        char line[160];
        for (const mot::MotBox& b : seq.gt) {
            std::snprintf(line, sizeof(line), "%d,%d,%.3f,%.3f,%.3f,%.3f,1,1,1\n", b.frame, b.id, b.left_px, b.top_px,
                b.width_px, b.height_px);
            gt += line;
        }
        std::string det;
        for (std::size_t f = 0; f < seq.detections.size(); ++f) {
            for (const mot::Detection& d : seq.detections[f]) {
                std::snprintf(line, sizeof(line), "%zu,-1,%.3f,%.3f,%.3f,%.3f,%.3f,-1,-1,-1\n", f + 1, d.left_px,
                    d.top_px, d.width_px, d.height_px, d.score);
                det += line;
            }
        }
        if (!write_text(root / "seqinfo.ini", ini, &why) || !write_text(root / "gt" / "gt.txt", gt, &why) ||
            !write_text(root / "det" / "det.txt", det, &why)) {
            std::fprintf(stderr, "ocellus-eval mot: %s\n", why.c_str());
            return 1;
        }
        for (std::size_t f = 0; f < seq.frames.size(); ++f) {
            std::snprintf(line, sizeof(line), "%06zu.png", f + 1);
            if (!cv::imwrite((root / "img1" / line).string(), seq.frames[f])) {
                std::fprintf(stderr, "ocellus-eval mot: %s: cannot write\n", (root / "img1" / line).c_str());
                return 1;
            }
        }
        std::fprintf(stderr, "wrote %s (%zu frames)\n", root.c_str(), seq.frames.size());
    }
    return 0;
}

// A MOTChallenge folder: seqinfo.ini (imDir, imExt, seqLength, optional groundHomography), the images,
// gt/gt.txt and det/det.txt.
bool read_sequence(const std::string& dir, EvalSequence* seq, std::string* why)
{
    const std::filesystem::path root(dir);
    std::FILE* f = std::fopen((root / "seqinfo.ini").c_str(), "r");
    if (!f) {
        *why = (root / "seqinfo.ini").string() + ": cannot open";
        return false;
    }
    std::map<std::string, std::string> ini;
    char line[1024];
    while (std::fgets(line, sizeof(line), f)) {
        std::string l(line);
        while (!l.empty() && (l.back() == '\n' || l.back() == '\r' || l.back() == ' ')) {
            l.pop_back();
        }
        const std::size_t eq = l.find('=');
        if (eq != std::string::npos) {
            ini[l.substr(0, eq)] = l.substr(eq + 1);
        }
    }
    (void)std::fclose(f);
    // seqLength must be there; imWidth and imHeight, when there, must be what the images are.
    const auto positive = [&](const char* key, int* out) {
        const auto it = ini.find(key);
        if (it == ini.end()) {
            return true;
        }
        if (!tools::parse_int(it->second, 1, 1000000, out)) {
            *why = (root / "seqinfo.ini").string() + ": " + key + " = \"" + it->second + "\" is not a positive whole number";
            return false;
        }
        return true;
    };
    int length = 0;
    int width = 0;
    int height = 0;
    if (!positive("seqLength", &length) || !positive("imWidth", &width) || !positive("imHeight", &height)) {
        return false;
    }
    if (length < 1) {
        *why = (root / "seqinfo.ini").string() + ": seqLength missing";
        return false;
    }
    const std::string im_dir = ini.count("imDir") ? ini["imDir"] : "img1";
    const std::string im_ext = ini.count("imExt") ? ini["imExt"] : ".jpg";
    seq->name = ini.count("name") ? ini["name"] : root.filename().string();
    if (ini.count("groundHomography")) {
        const std::string& h = ini["groundHomography"];
        int n = 0;
        const char* c = h.c_str();
        char* end = nullptr;
        for (; n < 9; ++n) {
            seq->H_ground_from_image.val[n] = std::strtod(c, &end);
            if (end == c) {
                break;
            }
            c = *end == ',' ? end + 1 : end;
        }
        if (n != 9) {
            *why = (root / "seqinfo.ini").string() + ": groundHomography wants 9 comma-separated numbers";
            return false;
        }
        seq->ground_plane = true;
    }
    for (int i = 1; i <= length; ++i) {
        std::snprintf(line, sizeof(line), "%06d", i);
        const std::filesystem::path img_path = root / im_dir / (std::string(line) + im_ext);
        cv::Mat img = cv::imread(img_path.string(), cv::IMREAD_COLOR);
        if (img.empty()) {
            *why = img_path.string() + ": cannot read the image";
            return false;
        }
        if (!seq->frames.empty() && img.size() != seq->frames[0].size()) {
            *why = img_path.string() + ": size differs from the first frame";
            return false;
        }
        if ((width > 0 && img.cols != width) || (height > 0 && img.rows != height)) {
            *why = img_path.string() + ": " + std::to_string(img.cols) + "x" + std::to_string(img.rows) +
                ", but seqinfo.ini says imWidth=" + std::to_string(width) + " imHeight=" + std::to_string(height);
            return false;
        }
        seq->frames.push_back(img);
    }
    std::vector<mot::MotBox> dets;
    if (!mot::read_mot_file((root / "gt" / "gt.txt").string(), mot::MotFileKind::GroundTruth, &seq->gt, why) ||
        !mot::read_mot_file((root / "det" / "det.txt").string(), mot::MotFileKind::Detections, &dets, why)) {
        return false;
    }
    seq->detections.assign(length, {});
    for (const mot::MotBox& b : dets) {
        if (b.frame >= 1 && b.frame <= length) {
            mot::Detection d;
            d.left_px = b.left_px;
            d.top_px = b.top_px;
            d.width_px = b.width_px;
            d.height_px = b.height_px;
            d.score = b.confidence;
            seq->detections[b.frame - 1].push_back(d);
        }
    }
    return true;
}

int eval_sequences(
    const std::vector<std::string>& dirs, const std::string& json, const std::string& plot_dir, bool per_sequence)
{
    std::vector<EvalSequence> seqs(dirs.size());
    std::string why;
    std::string input;
    for (std::size_t i = 0; i < dirs.size(); ++i) {
        if (!read_sequence(dirs[i], &seqs[i], &why)) {
            std::fprintf(stderr, "ocellus-eval mot: --seq: %s\n", why.c_str());
            return 1;
        }
        input += (i ? " " : "") + dirs[i];
    }
    nlohmann::json doc = tool_document("mot", input);
    if (run_methods(seqs, 1, with_and_without_motion_compensation(), "", plot_dir, per_sequence, &doc) != 0) {
        return 1;
    }
    return write_tool_json(json, doc) ? 0 : 1;
}

// Identity changes seen without ground truth: a track that starts within kRebirthFrames of another's last
// frame, its first box centre within one box width of that one's last, is counted once (each ended track
// explains at most one later start, the nearest in time).
constexpr int kRebirthFrames = 25;

struct TrackSpan {
    mot::MotBox first_box; // its frame is the track's first
    mot::MotBox last_box;
    bool used = false; // this track's end already explains a start
};

int count_id_changes(std::map<int, TrackSpan>& spans)
{
    std::vector<TrackSpan*> order;
    order.reserve(spans.size());
    for (auto& [id, span] : spans) {
        order.push_back(&span);
    }
    std::sort(order.begin(), order.end(),
        [](const TrackSpan* a, const TrackSpan* b) { return a->first_box.frame < b->first_box.frame; });
    int changes = 0;
    for (TrackSpan* born : order) {
        TrackSpan* best = nullptr;
        for (TrackSpan* ended : order) {
            const int gap = born->first_box.frame - ended->last_box.frame;
            if (ended == born || ended->used || gap <= 0 || gap > kRebirthFrames) {
                continue;
            }
            const double dx = (born->first_box.left_px + 0.5 * born->first_box.width_px) -
                (ended->last_box.left_px + 0.5 * ended->last_box.width_px);
            const double dy = (born->first_box.top_px + 0.5 * born->first_box.height_px) -
                (ended->last_box.top_px + 0.5 * ended->last_box.height_px);
            const double reach = std::max(born->first_box.width_px, ended->last_box.width_px);
            if (std::hypot(dx, dy) < reach && (!best || ended->last_box.frame > best->last_box.frame)) {
                best = ended;
            }
        }
        if (best) {
            best->used = true;
            ++changes;
        }
    }
    return changes;
}

int eval_video(
    const std::string& path, int max_frames, double detect_scale, const std::string& res_dir, const std::string& json)
{
    cv::VideoCapture cap(path);
    if (!cap.isOpened()) {
        std::fprintf(stderr, "ocellus-eval mot: --video %s: cannot open\n", path.c_str());
        return 1;
    }
    mot::DetectorParams dp;
    dp.scale = detect_scale;
    mot::PersonDetector detector;
    std::string why;
    if (!dp.valid(&why) || !detector.configure(dp, &why)) {
        std::fprintf(stderr, "ocellus-eval mot: detector: %s\n", why.c_str());
        return kExitUsage;
    }
    EvalSequence seq;
    seq.name = file_stem(path);
    double detect_seconds = 0;
    cv::Mat frame;
    while ((max_frames <= 0 || static_cast<int>(seq.frames.size()) < max_frames) && cap.read(frame)) {
        if (frame.type() != CV_8UC3 || (!seq.frames.empty() && frame.size() != seq.frames[0].size())) {
            std::fprintf(stderr, "ocellus-eval mot: --video %s: frame %zu is not 8-bit BGR of the first frame's size\n",
                path.c_str(), seq.frames.size() + 1);
            return 1;
        }
        seq.frames.push_back(frame.clone());
        std::vector<mot::Detection> d;
        const auto t0 = std::chrono::steady_clock::now();
        detector.detect(seq.frames.back(), &d);
        detect_seconds += std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
        seq.detections.push_back(std::move(d));
    }
    if (seq.frames.size() < 2) {
        std::fprintf(stderr, "ocellus-eval mot: --video %s: fewer than two frames\n", path.c_str());
        return 1;
    }
    if (!res_dir.empty() && !make_dir("--res-dir", res_dir, &why)) {
        std::fprintf(stderr, "ocellus-eval mot: %s\n", why.c_str());
        return 1;
    }
    const std::size_t n = seq.frames.size();
    std::size_t det_count = 0;
    for (const auto& d : seq.detections) {
        det_count += d.size();
    }
    nlohmann::json doc = tool_document("mot", path + " (" + std::to_string(n) + " frames, no ground truth)");
    doc["frames"] = n;
    doc["image_size"] = std::to_string(seq.frames[0].cols) + "x" + std::to_string(seq.frames[0].rows);
    doc["detector"] = {{"kind", "hog"}, {"scale", detect_scale}, {"detect_ms", 1000.0 * detect_seconds / n},
        {"detections_per_frame", static_cast<double>(det_count) / n}};
    const std::vector<Method>& all = particle_methods();
    for (const Method& m : all) {
        if (std::string(m.name) == "ocellus_hungarian") {
            continue;
        }
        mot::MultiTargetTracker tracker;
        mot::SortTracker sort;
        if (!tracker.configure(eval_params(seq, m, 1), &why) || !sort.configure(mot::SortParams {}, &why)) {
            std::fprintf(stderr, "ocellus-eval mot: %s: %s\n", seq.name.c_str(), why.c_str());
            return 1;
        }
        std::map<int, TrackSpan> spans;
        std::string res;
        double seconds = 0;
        for (std::size_t f = 0; f < n; ++f) {
            if (!track_frame(m, seq.frames[f], seq.detections[f], tracker, sort, &seconds, &why)) {
                std::fprintf(stderr, "ocellus-eval mot: %s frame %zu: %s\n", seq.name.c_str(), f + 1, why.c_str());
                return 1;
            }
            for (const mot::TrackOutput& t : method_tracks(m, tracker, sort)) {
                const mot::MotBox b {static_cast<int>(f) + 1, t.id, t.left_px, t.top_px, t.width_px, t.height_px, 1};
                auto [it, fresh] = spans.try_emplace(t.id);
                if (fresh) {
                    it->second.first_box = b;
                }
                it->second.last_box = b;
                char line[160];
                std::snprintf(line, sizeof(line), "%d,%d,%.3f,%.3f,%.3f,%.3f,1,-1,-1,-1\n", b.frame, b.id, b.left_px,
                    b.top_px, b.width_px, b.height_px);
                res += line;
            }
        }
        double frames_sum = 0;
        for (const auto& [id, span] : spans) {
            frames_sum += span.last_box.frame - span.first_box.frame + 1;
        }
        const int changes = count_id_changes(spans);
        nlohmann::json j;
        j["tracks"] = spans.size();
        j["mean_track_frames"] = spans.empty() ? 0.0 : frames_sum / static_cast<double>(spans.size());
        j["id_changes"] = changes;
        j["fps"] = seconds > 0 ? static_cast<double>(n) / seconds : 0.0;
        doc["methods"][m.name] = j;
        std::fprintf(stderr, "%-20s tracks %4zu  mean length %6.1f frames  id changes %3d  %.1f fps\n", m.name,
            spans.size(), j["mean_track_frames"].get<double>(), changes, j["fps"].get<double>());
        if (!res_dir.empty() &&
            !write_text(std::filesystem::path(res_dir) / (std::string(m.name) + ".txt"), res, &why)) {
            std::fprintf(stderr, "ocellus-eval mot: %s\n", why.c_str());
            return 1;
        }
    }
    std::fprintf(stderr, "detector (HOG, scale %.2f): %.1f ms a frame, %.2f detections a frame\n", detect_scale,
        1000.0 * detect_seconds / n, static_cast<double>(det_count) / n);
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
    std::string scenes = "crossing,crowd,pan";
    std::string write_dir;
    std::vector<std::string> seq_dirs;
    std::string plot_dir;
    bool per_sequence = false;
    std::string video;
    std::string res_dir;
    int video_frames = 0;
    double detect_scale = 1.0;
    for (std::size_t i = 1; i < args.size(); ++i) {
        const bool has_value = i + 1 < args.size();
        if (has_value && args[i] == "--video") {
            video = args[++i];
        } else if (has_value && args[i] == "--res-dir") {
            res_dir = args[++i];
        } else if (has_value && args[i] == "--frames") {
            if (!tools::parse_int(args[i + 1], 2, 1000000, &video_frames)) {
                std::fprintf(stderr, "ocellus-eval mot: --frames wants a whole number 2..1000000, not %s\n",
                    args[i + 1].c_str());
                return kExitUsage;
            }
            ++i;
        } else if (has_value && args[i] == "--detect-scale") {
            char* end = nullptr;
            detect_scale = std::strtod(args[i + 1].c_str(), &end);
            if (end == args[i + 1].c_str() || *end != '\0') {
                std::fprintf(stderr, "ocellus-eval mot: --detect-scale wants a number, not %s\n", args[i + 1].c_str());
                return kExitUsage;
            }
            ++i;
        } else if (has_value && args[i] == "--gt") {
            gt_path = args[++i];
        } else if (has_value && args[i] == "--res") {
            res_path = args[++i];
        } else if (has_value && args[i] == "--name") {
            name = args[++i];
        } else if (args[i] == "--synth") {
            synth = true;
        } else if (has_value && args[i] == "--scenes") {
            scenes = args[++i];
        } else if (has_value && args[i] == "--seq") {
            seq_dirs.push_back(args[++i]);
        } else if (has_value && args[i] == "--write-seq") {
            write_dir = args[++i];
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
        } else if (args[i] == "--per-sequence") {
            per_sequence = true;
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
    if (!plot_dir.empty() && !make_dir("--plot", plot_dir, &why)) {
        std::fprintf(stderr, "ocellus-eval mot: %s\n", why.c_str());
        return 1;
    }
    if (!write_dir.empty()) {
        return write_sequences(write_dir);
    }
    if (!video.empty()) {
        return eval_video(video, video_frames, detect_scale, res_dir, json);
    }
    if (!seq_dirs.empty()) {
        return eval_sequences(seq_dirs, json, plot_dir, per_sequence);
    }
    if (synth) {
        if (!has_scene(scenes, "crossing") && !has_scene(scenes, "crowd") && !has_scene(scenes, "pan")) {
            std::fprintf(stderr, "ocellus-eval mot: --scenes wants a comma-separated list of crossing, crowd, pan\n");
            return kExitUsage;
        }
        return eval_synth(seeds, scenes, json, plot_dir, per_sequence);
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
