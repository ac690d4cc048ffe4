// ocellus-eval agv-scene: the AGV navigation of Cucchiara et al. scored on synthetic stereo floor scenes
// with exact ground truth (tests/agv/scene_renderer.h). Three runs, all seeded:
//   1. obstacles: rooms with three boxes each (5 cm to 1 m high, 1 to 6 m away); recall (boxes of 10 cm
//      and more, and the 5 cm ones apart), precision (a detection whose pixels lie mostly on the floor is
//      false) and the error of the nearest distance, by range bin;
//   2. landmarks: one self-similar landmark per frame on a wall (0.8 to 6 m) or on the floor (1 to 3 m);
//      rate of frames where it is found with the right ID and a range within 10 %, by range bin;
//   3. path correction: a 2 x 2 m square driven three times at 0.3 m/s with drifting wheel odometry (+1 %
//      speed, +1.5 % and +0.0003 rad/s yaw rate) with frames at 5 Hz, landmarks on the walls, lines on the floor; the
//      end position and heading errors with the corrections and with odometry alone.
// Runs 1 and 2 use two disparities: the Ocellus census SGM matcher on the rendered pair (`ocellus_agv`)
// and the renderer's exact one
// (`ocellus_agv_gt_disparity`). Run 3 uses the exact disparity plus 0.25 px of Gaussian noise.

#include "../../tests/agv/scene_renderer.h"
#include "agv/navigator.h"
#include "config/config.h"
#include "core/latency.h"
#include "modes/agv.h"
#include "stereo/stereo_matcher.h"
#include "tools/json_out.h"

#include <opencv2/calib3d.hpp>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <map>
#include <numbers>
#include <random>
#include <string>
#include <vector>

namespace ocellus {

namespace {

using namespace ocellus::agv;

constexpr double kPi = std::numbers::pi;
constexpr int kObstacleScenes = 32;
constexpr int kLandmarkScenes = 72;
constexpr int kMinBoxPixels = 150; // a box must show this many pixels to be scored
constexpr double kLowBoxHeight_m = 0.075; // boxes below: "low" (5 cm), above: scored for recall

// The stereo matcher behind the evaluation: the Ocellus census SGM with the agv mode's default settings
// (agv_stereo_params of the default agv.* keys on the scene camera), as `ocellus run` matches.
class DisparitySource {
public:
    explicit DisparitySource(const StereoCamera& camera) : camera_(camera) { }

    bool compute_disparity(const cv::Mat& left, const cv::Mat& right, cv::Mat* disparity_q4, cv::Mat* valid)
    {
        std::string why;
        if (matcher_.disparity_q4().size() != left.size()) {
            if (!matcher_.configure(agv_stereo_params(AgvConfig {}, camera_), left.cols, left.rows, &why)) {
                std::fprintf(stderr, "ocellus-eval agv-scene: stereo: %s\n", why.c_str());
                return false;
            }
        }
        if (!matcher_.compute(view_of(left, 0), view_of(right, 0), &why)) {
            std::fprintf(stderr, "ocellus-eval agv-scene: stereo: %s\n", why.c_str());
            return false;
        }
        matcher_.disparity_q4().copyTo(*disparity_q4);
        matcher_.validity().copyTo(*valid);
        return true;
    }

private:
    StereoCamera camera_;
    StereoMatcher matcher_;
};

StereoCamera vga_camera()
{
    return StereoCamera {};
}

StereoCamera qvga_camera()
{
    StereoCamera c;
    c.width_px = 320;
    c.height_px = 240;
    c.f_px = 262.5;
    c.cx_px = 159.5;
    c.cy_px = 119.5;
    return c;
}

double median(std::vector<double> v)
{
    if (v.empty()) {
        return 0.0;
    }
    std::nth_element(v.begin(), v.begin() + static_cast<std::ptrdiff_t>(v.size() / 2), v.end());
    return v[v.size() / 2];
}

struct Bin {
    const char* name;
    double lo;
    double hi;
};

struct Ratio {
    int hit = 0;
    int total = 0;
    double value() const { return total > 0 ? static_cast<double>(hit) / total : 0.0; }
};

// ---- 1. obstacles -------------------------------------------------------------------------------------

struct ObstacleScores {
    std::map<std::string, Ratio> recall;
    std::map<std::string, std::vector<double>> dist_err;
    Ratio low_recall;
    Ratio precision;
    std::vector<double> ms;
};

sim::Scene obstacle_scene(std::mt19937& rng, int index)
{
    std::uniform_real_distribution<double> uni(0.0, 1.0);
    const double heights[] = {0.05, 0.1, 0.2, 0.4, 0.7, 1.0};
    sim::Scene s;
    s.seed = 1000 + static_cast<uint32_t>(index);
    s.min_x_m = -1.0;
    s.max_x_m = 9.0;
    s.min_y_m = -5.0;
    s.max_y_m = 5.0;
    // Three boxes in three lateral lanes, so they rarely hide one another.
    for (int lane = 0; lane < 3; ++lane) {
        const double x = 1.0 + 5.0 * uni(rng);
        const double half_fov = 0.45 * x; // stay well inside the 63 degree view
        const double y = (lane - 1) * half_fov * 0.8 + 0.1 * (uni(rng) - 0.5);
        sim::SceneBox b;
        b.size_m = {0.25 + 0.3 * uni(rng), 0.25 + 0.3 * uni(rng), heights[static_cast<std::size_t>(rng() % 6)]};
        b.centre_m = {x + 0.5 * b.size_m[0], y};
        b.yaw_rad = 0.4 * (uni(rng) - 0.5);
        b.brightness = 90 + static_cast<int>(rng() % 100);
        s.boxes.push_back(b);
    }
    return s;
}

void score_obstacles(const StereoCamera& cam, const sim::Scene& scene, const sim::RenderedPair& gt,
    const cv::Mat& disparity_q4, const cv::Mat& valid, ObstacleDetector& det, const Bin* bins, int n_bins,
    ObstacleScores* sc)
{
    const auto t0 = std::chrono::steady_clock::now();
    const auto obstacles = det.process(disparity_q4, valid);
    sc->ms.push_back(ms_since(t0));
    // Dominant ground-truth id of each detection.
    std::vector<int> dominant(obstacles.size(), sim::kIdNone);
    const auto cells = det.cells();
    for (std::size_t i = 0; i < obstacles.size(); ++i) {
        std::map<int, int> votes;
        for (int k = 0; k < obstacles[i].area_cells; ++k) {
            const cv::Point px =
                det.cell_pixel(cells[static_cast<std::size_t>(obstacles[i].first_cell) + static_cast<std::size_t>(k)]);
            ++votes[gt.object_id.at<int32_t>(px)];
        }
        int best = 0;
        for (const auto& [id, n] : votes) {
            if (n > best) {
                best = n;
                dominant[i] = id;
            }
        }
        ++sc->precision.total;
        if (dominant[i] == sim::kIdWall || dominant[i] >= sim::kIdFirstBox) {
            ++sc->precision.hit;
        }
    }
    for (std::size_t b = 0; b < scene.boxes.size(); ++b) {
        const int id = sim::kIdFirstBox + static_cast<int>(b);
        std::vector<double> xs;
        for (int v = 0; v < cam.height_px; ++v) {
            for (int u = 0; u < cam.width_px; ++u) {
                if (gt.object_id.at<int32_t>(v, u) == id) {
                    xs.push_back(cam.cam_to_vehicle(cam.pixel_to_cam(u, v, gt.disparity_px.at<float>(v, u)))[0]);
                }
            }
        }
        if (static_cast<int>(xs.size()) < kMinBoxPixels) {
            continue;
        }
        std::sort(xs.begin(), xs.end());
        const double gt_x = xs[xs.size() / 20];
        const Obstacle* match = nullptr;
        for (std::size_t i = 0; i < obstacles.size(); ++i) {
            if (dominant[i] == id && (!match || obstacles[i].area_cells > match->area_cells)) {
                match = &obstacles[i];
            }
        }
        if (scene.boxes[b].size_m[2] < kLowBoxHeight_m) {
            ++sc->low_recall.total;
            sc->low_recall.hit += match ? 1 : 0;
            continue;
        }
        for (int k = 0; k < n_bins; ++k) {
            if (gt_x >= bins[k].lo && gt_x < bins[k].hi) {
                Ratio& r = sc->recall[bins[k].name];
                ++r.total;
                if (match) {
                    ++r.hit;
                    sc->dist_err[bins[k].name].push_back(std::abs(match->nearest_x_m - gt_x));
                }
            }
        }
    }
}

// ---- 2. landmarks ---------------------------------------------------------------------------------------

struct LandmarkScores {
    std::map<std::string, Ratio> rate;
    int false_detections = 0;
    int frames = 0;
    std::vector<double> ms;
};

void score_landmark(const sim::Scene& scene, const char* bin, const cv::Mat& left, const cv::Mat& disparity_q4,
    const cv::Mat& valid, LandmarkDetector& det, LandmarkScores* sc)
{
    const MapLandmark& lm = scene.map.landmarks.front();
    const auto t0 = std::chrono::steady_clock::now();
    const auto found = det.process(left, disparity_q4, valid);
    sc->ms.push_back(ms_since(t0));
    const double range = std::hypot(lm.position_m[0], lm.position_m[1]);
    bool ok = false;
    for (const LandmarkDetection& d : found) {
        if (d.id == lm.id && std::abs(d.range_m - range) < 0.1 * range) {
            ok = true;
        } else {
            ++sc->false_detections;
        }
    }
    Ratio& r = sc->rate[bin];
    ++r.total;
    r.hit += ok ? 1 : 0;
    ++sc->frames;
}

// ---- 3. path correction -------------------------------------------------------------------------------------

struct PathResult {
    double end_error_m_corrected = 0.0;
    double end_error_m_uncorrected = 0.0;
    double end_heading_deg_corrected = 0.0;
    double end_heading_deg_uncorrected = 0.0;
    double max_error_m_corrected = 0.0;
    double max_error_m_uncorrected = 0.0;
    int accepted = 0;
    int rejected = 0;
    int frames = 0;
    double ms_median = 0.0;
};

sim::Scene path_scene()
{
    sim::Scene s;
    s.seed = 77;
    s.min_x_m = -2.5;
    s.max_x_m = 2.5;
    s.min_y_m = -2.5;
    s.max_y_m = 2.5;
    const double h = 0.5;
    s.map.landmarks = {sim::wall_landmark(1, 2.5, -1.4, h, kPi), sim::wall_landmark(2, 2.5, -0.4, h, kPi),
        sim::wall_landmark(3, 1.4, 2.5, h, -0.5 * kPi), sim::wall_landmark(4, 0.4, 2.5, h, -0.5 * kPi),
        sim::wall_landmark(5, -2.5, 1.4, h, 0.0), sim::wall_landmark(6, -2.5, 0.4, h, 0.0),
        sim::wall_landmark(7, -1.4, -2.5, h, 0.5 * kPi), sim::wall_landmark(8, -0.4, -2.5, h, 0.5 * kPi)};
    s.map.lines = {{{-2.0, -1.5}, {2.0, -1.5}, 0.05}, {{-2.0, 1.5}, {2.0, 1.5}, 0.05},
        {{-1.5, -2.0}, {-1.5, 2.0}, 0.05}, {{1.5, -2.0}, {1.5, 2.0}, 0.05}};
    return s;
}

PathResult run_path()
{
    constexpr double kSpeed_mps = 0.3;
    constexpr double kTurn_radps = 0.5;
    constexpr double kSide_m = 2.0;
    constexpr int kLoops = 3;
    constexpr int64_t kOdoStep_ns = 20'000'000; // 50 Hz
    constexpr int kOdoPerFrame = 10; // 5 Hz frames, as the paper's 3 to 5.5 fps
    constexpr double kSpeedScale = 1.01;
    constexpr double kYawScale = 1.015;
    constexpr double kYawBias_radps = 0.0003;
    constexpr double kDisparityNoise_px = 0.25;
    const sim::Scene scene = path_scene();
    const StereoCamera cam = qvga_camera();
    AgvParams params;
    params.camera = cam;
    params.landmarks.min_window_px = 16;
    AgvNavigator nav;
    std::string why;
    PathResult res;
    if (!nav.configure(params, scene.map, &why)) {
        std::fprintf(stderr, "agv-scene: %s\n", why.c_str());
        return res;
    }
    PoseFilter dead_reckoning;
    dead_reckoning.configure(params.pose, &why);
    const Pose2D start {-1.0, -1.0, 0.0};
    nav.reset_pose(start, 0);
    dead_reckoning.reset(start, 0);
    // The commanded motion: straight, turn left, four times a loop.
    struct Segment {
        double v;
        double w;
        double duration_s;
    };
    std::vector<Segment> plan;
    for (int l = 0; l < kLoops * 4; ++l) {
        plan.push_back({kSpeed_mps, 0.0, kSide_m / kSpeed_mps});
        plan.push_back({0.0, kTurn_radps, 0.5 * kPi / kTurn_radps});
    }
    Pose2D truth = start;
    std::mt19937 rng(5);
    std::normal_distribution<float> noise(0.0F, static_cast<float>(kDisparityNoise_px * 16.0));
    sim::RenderedPair r;
    cv::Mat noisy;
    std::vector<OdometrySample> batch;
    std::vector<double> ms;
    AgvOutput out;
    int64_t t_ns = 0;
    int step = 0;
    std::size_t seg = 0;
    double seg_left_s = plan[0].duration_s;
    while (seg < plan.size()) {
        // The speeds over the next step, then the truth advances exactly.
        const Segment& s = plan[seg];
        const double dt = std::min(seg_left_s, kOdoStep_ns / 1e9);
        const OdometrySample measured {t_ns, s.v * kSpeedScale, s.w * kYawScale + kYawBias_radps};
        batch.push_back(measured);
        dead_reckoning.predict(measured);
        if (s.w != 0.0) {
            truth.yaw_rad = wrap_angle_rad(truth.yaw_rad + s.w * dt);
        } else {
            truth.x_m += s.v * dt * std::cos(truth.yaw_rad);
            truth.y_m += s.v * dt * std::sin(truth.yaw_rad);
        }
        t_ns += static_cast<int64_t>(std::lround(dt * 1e9));
        seg_left_s -= dt;
        if (seg_left_s <= 1e-9) {
            ++seg;
            if (seg < plan.size()) {
                seg_left_s = plan[seg].duration_s;
            }
        }
        if (++step % kOdoPerFrame != 0) {
            continue;
        }
        sim::render(scene, cam, truth, false, &r);
        r.disparity_q4.copyTo(noisy);
        for (int v = 0; v < noisy.rows; ++v) {
            int16_t* d = noisy.ptr<int16_t>(v);
            for (int u = 0; u < noisy.cols; ++u) {
                if (d[u] > 0) {
                    d[u] = static_cast<int16_t>(std::max(1L, std::lround(d[u] + noise(rng))));
                }
            }
        }
        const auto t0 = std::chrono::steady_clock::now();
        nav.process(t_ns, r.left, noisy, r.valid, batch, &out, &why);
        ms.push_back(ms_since(t0));
        batch.clear();
        ++res.frames;
        const Pose2D& dr = dead_reckoning.pose();
        res.max_error_m_corrected =
            std::max(res.max_error_m_corrected, std::hypot(out.pose.x_m - truth.x_m, out.pose.y_m - truth.y_m));
        res.max_error_m_uncorrected =
            std::max(res.max_error_m_uncorrected, std::hypot(dr.x_m - truth.x_m, dr.y_m - truth.y_m));
    }
    // Let the filters take the last odometry sample.
    const OdometrySample last {t_ns, 0.0, 0.0};
    dead_reckoning.predict(last);
    const OdometrySample tail[] = {last};
    nav.process(t_ns, r.left, noisy, r.valid, tail, &out, &why);
    const Pose2D& dr = dead_reckoning.pose();
    const double to_deg = 180.0 / kPi;
    res.end_error_m_corrected = std::hypot(out.pose.x_m - truth.x_m, out.pose.y_m - truth.y_m);
    res.end_error_m_uncorrected = std::hypot(dr.x_m - truth.x_m, dr.y_m - truth.y_m);
    res.end_heading_deg_corrected = std::abs(wrap_angle_rad(out.pose.yaw_rad - truth.yaw_rad)) * to_deg;
    res.end_heading_deg_uncorrected = std::abs(wrap_angle_rad(dr.yaw_rad - truth.yaw_rad)) * to_deg;
    res.accepted = nav.pose_filter().accepted();
    res.rejected = nav.pose_filter().rejected();
    res.ms_median = median(ms);
    return res;
}

} // namespace

int eval_agv_scene(const std::string& json_path)
{
    const auto t_start = std::chrono::steady_clock::now();
    const StereoCamera cam = vga_camera();
    std::string why;
    ObstacleDetector det_stereo;
    ObstacleDetector det_gt;
    LandmarkDetector lm_stereo;
    LandmarkDetector lm_gt;
    FloorLineDetector lines;
    // The agv mode's settings for the default agv.* keys, as for the stereo matcher.
    const AgvParams ap = agv_params(AgvConfig {}, cam);
    if (!det_stereo.configure(cam, ap.floor, ap.obstacles, &why) ||
        !det_gt.configure(cam, ap.floor, ap.obstacles, &why) || !lm_stereo.configure(cam, ap.landmarks, &why) ||
        !lm_gt.configure(cam, ap.landmarks, &why) || !lines.configure(cam, ap.lines, &why)) {
        std::fprintf(stderr, "ocellus-eval agv-scene: %s\n", why.c_str());
        return 1;
    }
    DisparitySource stereo(cam);
    cv::Mat disp;
    cv::Mat valid;
    sim::RenderedPair r;
    // 1. obstacles
    const Bin obstacle_bins[] = {{"1_2m", 1.0, 2.0}, {"2_3m", 2.0, 3.0}, {"3_4m", 3.0, 4.0}, {"4_6m", 4.0, 6.2}};
    ObstacleScores ob_stereo;
    ObstacleScores ob_gt;
    std::vector<double> ms_stereo;
    std::vector<double> ms_lines;
    std::mt19937 rng(2024);
    for (int i = 0; i < kObstacleScenes; ++i) {
        const sim::Scene scene = obstacle_scene(rng, i);
        sim::render(scene, cam, Pose2D {}, true, &r);
        const auto t0 = std::chrono::steady_clock::now();
        if (!stereo.compute_disparity(r.left, r.right, &disp, &valid)) {
            return 1;
        }
        ms_stereo.push_back(ms_since(t0));
        score_obstacles(cam, scene, r, disp, valid, det_stereo, obstacle_bins, 4, &ob_stereo);
        score_obstacles(cam, scene, r, r.disparity_q4, r.valid, det_gt, obstacle_bins, 4, &ob_gt);
        const auto t1 = std::chrono::steady_clock::now();
        const FloorFit floor = det_stereo.floor();
        lines.process(r.left, disp, valid, &floor);
        ms_lines.push_back(ms_since(t1));
    }
    // 2. landmarks
    LandmarkScores lm_s;
    LandmarkScores lm_g;
    std::uniform_real_distribution<double> uni(0.0, 1.0);
    int skipped = 0;
    for (int i = 0; i < kLandmarkScenes; ++i) {
        sim::Scene scene;
        scene.seed = 5000 + static_cast<uint32_t>(i);
        scene.min_x_m = -1.0;
        scene.min_y_m = -5.0;
        scene.max_y_m = 5.0;
        const int id = static_cast<int>(rng() % kLandmarkIds);
        const char* bin = nullptr;
        if (i % 3 != 2) {
            const double range = 0.8 + 5.2 * uni(rng);
            scene.max_x_m = range;
            const double lateral = (uni(rng) - 0.5) * 0.5 * range;
            scene.map.landmarks = {sim::wall_landmark(id, range, lateral, 0.5, kPi)};
            bin = range < 2.0 ? "wall_0_8_2m" : range < 4.0 ? "wall_2_4m" : "wall_4_6m";
        } else {
            const double range = 1.0 + 2.0 * uni(rng);
            scene.max_x_m = 8.0;
            const double lateral = (uni(rng) - 0.5) * 0.4 * range;
            scene.map.landmarks = {sim::floor_landmark(id, range, lateral, kPi)};
            bin = range < 2.0 ? "floor_1_2m" : "floor_2_3m";
        }
        sim::render(scene, cam, Pose2D {}, true, &r);
        if (!sim::landmark_visible(scene, cam, Pose2D {}, scene.map.landmarks.front(), r, nullptr)) {
            ++skipped;
            continue;
        }
        if (!stereo.compute_disparity(r.left, r.right, &disp, &valid)) {
            return 1;
        }
        score_landmark(scene, bin, r.left, disp, valid, lm_stereo, &lm_s);
        score_landmark(scene, bin, r.left, r.disparity_q4, r.valid, lm_gt, &lm_g);
    }
    // 3. path
    const PathResult path = run_path();

    nlohmann::json doc = tool_document("agv-scene", "synthetic stereo floor scenes (tests/agv/scene_renderer), seeded");
    auto fill = [&](const ObstacleScores& ob, const LandmarkScores& lm) {
        nlohmann::json m;
        for (const Bin& b : obstacle_bins) {
            const auto it = ob.recall.find(b.name);
            m[std::string("obstacle_recall_") + b.name] = it == ob.recall.end() ? 0.0 : it->second.value();
            m[std::string("obstacles_scored_") + b.name] = it == ob.recall.end() ? 0 : it->second.total;
            const auto e = ob.dist_err.find(b.name);
            m[std::string("obstacle_dist_err_m_") + b.name] = e == ob.dist_err.end() ? 0.0 : median(e->second);
        }
        m["obstacle_recall_low_5cm"] = ob.low_recall.value();
        m["obstacles_scored_low_5cm"] = ob.low_recall.total;
        m["obstacle_precision"] = ob.precision.value();
        m["obstacle_detections"] = ob.precision.total;
        m["ms_obstacles_640x480"] = median(ob.ms);
        for (const char* b : {"wall_0_8_2m", "wall_2_4m", "wall_4_6m", "floor_1_2m", "floor_2_3m"}) {
            const auto it = lm.rate.find(b);
            m[std::string("landmark_rate_") + b] = it == lm.rate.end() ? 0.0 : it->second.value();
            m[std::string("landmarks_scored_") + b] = it == lm.rate.end() ? 0 : it->second.total;
        }
        m["landmark_false_per_frame"] = lm.frames > 0 ? static_cast<double>(lm.false_detections) / lm.frames : 0.0;
        m["ms_landmarks_640x480"] = median(lm.ms);
        return m;
    };
    nlohmann::json agv = fill(ob_stereo, lm_s);
    agv["ms_stereo_640x480"] = median(ms_stereo);
    agv["ms_lines_640x480"] = median(ms_lines);
    agv["path_end_error_m_corrected"] = path.end_error_m_corrected;
    agv["path_end_error_m_uncorrected"] = path.end_error_m_uncorrected;
    agv["path_end_heading_deg_corrected"] = path.end_heading_deg_corrected;
    agv["path_end_heading_deg_uncorrected"] = path.end_heading_deg_uncorrected;
    agv["path_max_error_m_corrected"] = path.max_error_m_corrected;
    agv["path_max_error_m_uncorrected"] = path.max_error_m_uncorrected;
    agv["path_corrections_accepted"] = path.accepted;
    agv["path_corrections_rejected"] = path.rejected;
    agv["path_frames"] = path.frames;
    agv["ms_navigator_320x240"] = path.ms_median;
    doc["methods"]["ocellus_agv"] = agv;
    doc["methods"]["ocellus_agv_gt_disparity"] = fill(ob_gt, lm_g);
    doc["landmark_scenes_not_visible"] = skipped;
    doc["seconds"] = ms_since(t_start) / 1000.0;
    return write_tool_json(json_path, doc) ? 0 : 1;
}

} // namespace ocellus
