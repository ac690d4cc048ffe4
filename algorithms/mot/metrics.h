#pragma once
// Multi-object tracking scores on MOTChallenge files, as pure functions.
//
// CLEAR-MOT (Bernardin & Stiefelhagen, 2008) with the MOTChallenge conventions: in each frame a ground
// truth box and a result box may match when their IoU is at least `iou_threshold` (0.5); a pair matched
// in the previous frame that still qualifies is kept, and the remaining boxes are matched one-to-one by
// the Hungarian method maximising total IoU. MOTA = 1 - (FN + FP + IDSW) / GT boxes; MOTP here is the
// mean IoU of the matched pairs (1 is perfect). An identity switch is a ground-truth track matched to a
// result id other than the one it was last matched to; a fragmentation is a ground-truth track becoming
// matched again after having been matched and then unmatched. MT / PT / ML count ground-truth tracks
// matched in >= 80 %, between, and <= 20 % of their frames.
//
// IDF1 / IDP / IDR (Ristani et al., ECCV 2016 workshops): a single one-to-one matching of ground-truth
// identities to result identities over the whole sequence, maximising the number of frames in which
// the two boxes overlap with IoU >= threshold (equivalently minimising IDFN + IDFP); IDTP is that
// number, IDFN = GT boxes - IDTP, IDFP = result boxes - IDTP.
//
// Files: one box per line, comma-separated, `frame,id,left,top,width,height[,conf_or_flag,...]`
// (pixels, 1-based frames). In ground truth the 7th column is the MOTChallenge "consider" flag: rows
// with flag 0 are dropped (as the MOT16/17 devkit ignores them). Limits: the devkit's removal of
// result boxes that match distractor classes (class column) is not done; boxes of ignored rows are
// simply absent, so a tracker that follows them is charged false positives.
// Errors follow the algorithms/ convention: bool with a message naming file:line.

#include <string>
#include <string_view>
#include <vector>

namespace ocellus::mot {

struct MotBox {
    int frame = 0; // 1-based
    int id = 0;
    double left_px = 0;
    double top_px = 0;
    double width_px = 0;
    double height_px = 0;
    double confidence = 1; // result/detection files: score; ground truth: the consider flag
};

enum class MotFileKind { GroundTruth, Result, Detections };

// Parses the text of one file; `name` is used in messages ("gt.txt:12: ..."). Detections may repeat
// the id (-1); ground truth and results may not repeat an id within a frame.
bool parse_mot_text(
    std::string_view text, const std::string& name, MotFileKind kind, std::vector<MotBox>* out, std::string* why);
bool read_mot_file(const std::string& path, MotFileKind kind, std::vector<MotBox>* out, std::string* why);

double box_iou(const MotBox& a, const MotBox& b);

struct MotMetricsParams {
    double iou_threshold = 0.5;
    double mostly_tracked_ratio = 0.8;
    double mostly_lost_ratio = 0.2;
    bool valid(std::string* why) const;
};

struct MotScores {
    double mota = 0;
    double motp = 0; // mean IoU of matches
    double idf1 = 0;
    double idp = 0;
    double idr = 0;
    int id_switches = 0;
    int fragmentations = 0;
    int mt = 0;
    int pt = 0;
    int ml = 0;
    int gt_boxes = 0;
    int result_boxes = 0;
    int matches = 0; // CLEAR-MOT true positives
    int false_positives = 0;
    int false_negatives = 0;
    int gt_tracks = 0;
    int result_tracks = 0;
    int idtp = 0;
    int idfp = 0;
    int idfn = 0;
};

// One ground-truth box's fate in the CLEAR-MOT matching: the result track it was matched to (-1 when
// missed), and whether that match is an identity switch.
struct MotMatch {
    int frame = 0;
    int gt_id = 0;
    int result_id = -1;
    bool id_switch = false;
};

// With `matches`, also every ground-truth box's match, in frame order (for identity timelines).
MotScores score_mot(const std::vector<MotBox>& gt, const std::vector<MotBox>& result, const MotMetricsParams& params,
    std::vector<MotMatch>* matches = nullptr);

} // namespace ocellus::mot
