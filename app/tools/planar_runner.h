#pragma once
// The planar-tracking evaluation shared by `ocellus-eval planar` and `ocellus-bench planar`: a POT-style
// sequence in memory (grey frames, corners per frame, optional K and occlusion fractions), the methods of
// the comparison (the SAR tracker with each threshold method, without the filter, with a fixed
// threshold, and ORB detection on every frame), and their scores. The detection step runs in the same
// thread and its result is handed to the tracker `detection_delay_frames` later, which is what the
// live worker thread does, made reproducible; its time is reported apart (detect_ms), never inside
// the tracking step's time. The trackers' detector verifies up to `verified_points` model corners by
// the ORB fit (detection.h) and searches detection_quad(); orb_every_frame is ORB alone on the whole
// frame, the paper's baseline. Tracker methods also record per-frame state for --trace.

#include "sar/planar_tracker.h"

#include <nlohmann/json.hpp>

#include <opencv2/core/mat.hpp>

#include <array>
#include <string>
#include <vector>

namespace ocellus::tools {

struct PlanarInput {
    std::string name;
    cv::Mat object; // the object image (BGR or grey)
    double world_per_object_px = 1.0;
    bool have_K = false;
    cv::Matx33d K = cv::Matx33d::eye();
    std::vector<cv::Mat> grey; // frames
    std::vector<std::array<cv::Point2f, 4>> gt; // TL, TR, BR, BL per frame
    std::vector<double> occluded; // per frame, may be empty
};

// Reads a POT-format folder: img/*.png|*.jpg (name order), groundtruth.txt, optional object.png (else
// the first frame rectified by its ground-truth quad) and K.yaml (node K, optional object_width_m).
bool read_pot_folder(const std::string& dir, PlanarInput* out, std::string* why);

// Renders the generated sequence `index` of the default specs into memory; `disturbances` false
// switches the occluders, overlay, lighting steps and blur off (the benchmark's steady state).
bool make_synth_input(int index, int frames, PlanarInput* out, std::string* why, bool disturbances = true);
int synth_count();

struct PlanarRunOptions {
    int detection_delay_frames = 5;
    int max_features = 600;
    int min_tracked = 100; // detection is due below this many tracked features
    int scene_features = 1500; // ORB features per detection frame
    int verified_points = 600; // the tracker's detections: model corners verified into a result (0: ORB only)
    bool render = true;
};

const std::vector<std::string>& planar_methods();

// Per-frame records of one method on one sequence.
struct MethodRecord {
    std::vector<double> corner_err_px; // per frame; negative: no estimate yet
    std::vector<double> pose_t_err; // world units, frames with a pose and K
    std::vector<double> pose_r_err_deg;
    std::vector<double> track_ms;
    std::vector<double> track_cpu_ms;
    std::vector<double> lk_ms, threshold_ms, filter_ms, pnp_ms, render_ms, detect_ms;
    std::vector<double> features;
    std::vector<double> t_nor;
    std::vector<double> occluded;
    // Per-frame tracker state (empty for orb_every_frame), for --trace.
    std::vector<int> tracking, lk_lost, outliers, added, duplicates, detection_started;
    std::vector<double> threshold_px;
};

// Runs `method` on `in`; false with a reason when it cannot be set up.
bool run_planar_method(const PlanarInput& in, const std::string& method, const PlanarRunOptions& opt,
    MethodRecord* rec, std::string* why);

void append_record(MethodRecord* into, const MethodRecord& from);
nlohmann::json score_record(const MethodRecord& rec, bool have_K);

} // namespace ocellus::tools
