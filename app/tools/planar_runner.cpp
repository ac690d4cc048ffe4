// Planar-tracking evaluation shared by ocellus-eval and ocellus-bench; see planar_runner.h.

#include "tools/planar_runner.h"

#include "../../tests/sar/planar_sequence.h"
#include "core/latency.h"
#include "core/yaml_subset.h"
#include "sar/outlier_filter.h"

#include <opencv2/calib3d.hpp>
#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <ctime>
#include <filesystem>
#include <fstream>
#include <numeric>
#include <sstream>

namespace ocellus::tools {

namespace {

constexpr double kFailurePx = 10.0;
constexpr double kOccludedFraction = 0.2; // frames at least this occluded count as occlusion frames
constexpr double kProjectorBaseline = 0.4; // projector beside the camera, in object widths
constexpr double kRadToDeg = 57.29577951308232;
constexpr std::size_t kMinOrbInliers = 8; // as the tracker's minimum

double cpu_ms()
{
    timespec ts{};
    clock_gettime(CLOCK_THREAD_CPUTIME_ID, &ts);
    return ts.tv_sec * 1e3 + ts.tv_nsec * 1e-6;
}

double percentile(std::vector<double> v, double q)
{
    if (v.empty()) {
        return 0;
    }
    std::sort(v.begin(), v.end());
    const double pos = q * static_cast<double>(v.size() - 1);
    const auto lo = static_cast<std::size_t>(std::floor(pos));
    const std::size_t hi = std::min(v.size() - 1, lo + 1);
    return v[lo] + (pos - static_cast<double>(lo)) * (v[hi] - v[lo]);
}

double rms(const std::vector<double>& v)
{
    if (v.empty()) {
        return 0;
    }
    double s = 0;
    for (double x : v) {
        s += x * x;
    }
    return std::sqrt(s / static_cast<double>(v.size()));
}

double corner_error(const std::array<cv::Point2f, 4>& a, const std::array<cv::Point2f, 4>& b)
{
    double s = 0;
    for (std::size_t i = 0; i < 4; ++i) {
        const double dx = a[i].x - b[i].x;
        const double dy = a[i].y - b[i].y;
        s += dx * dx + dy * dy;
    }
    return std::sqrt(s / 4.0);
}

bool gt_pose(const PlanarInput& in, const std::array<cv::Point2f, 4>& corners, sar::RigidTransform* T)
{
    const double w = 0.5 * in.object.cols * in.world_per_object_px;
    const double h = 0.5 * in.object.rows * in.world_per_object_px;
    const std::vector<cv::Point3f> obj = {{static_cast<float>(-w), static_cast<float>(-h), 0},
        {static_cast<float>(w), static_cast<float>(-h), 0}, {static_cast<float>(w), static_cast<float>(h), 0},
        {static_cast<float>(-w), static_cast<float>(h), 0}};
    const std::vector<cv::Point2f> img(corners.begin(), corners.end());
    cv::Mat rvec;
    cv::Mat tvec;
    if (!cv::solvePnP(obj, img, cv::Mat(in.K), cv::Mat(), rvec, tvec, false, cv::SOLVEPNP_IPPE)) {
        return false;
    }
    cv::Matx33d R;
    cv::Rodrigues(rvec, R);
    T->R = R;
    T->t = cv::Vec3d(tvec.at<double>(0), tvec.at<double>(1), tvec.at<double>(2));
    return true;
}

void pose_errors(const sar::RigidTransform& est, const sar::RigidTransform& gt, double* t_err, double* r_err_deg)
{
    *t_err = cv::norm(est.t - gt.t);
    const cv::Matx33d dR = est.R * gt.R.t();
    const double c = std::clamp(0.5 * (dR(0, 0) + dR(1, 1) + dR(2, 2) - 1.0), -1.0, 1.0);
    *r_err_deg = std::acos(c) * kRadToDeg;
}

bool parse_tracker_method(const std::string& m, sar::PlanarTrackerParams* p)
{
    p->filter = sar::FilterMode::Adaptive;
    p->threshold.histogram.method = sar::ThresholdMethod::Otsu;
    if (m == "ocellus") {
        return true;
    }
    if (m == "no_filter") {
        p->filter = sar::FilterMode::None;
        return true;
    }
    if (m == "fixed_threshold") {
        p->filter = sar::FilterMode::Fixed;
        return true;
    }
    const std::string prefix = "ocellus_";
    return m.rfind(prefix, 0) == 0 &&
        sar::parse_threshold_method(m.substr(prefix.size()), &p->threshold.histogram.method);
}

} // namespace

const std::vector<std::string>& planar_methods()
{
    static const std::vector<std::string> m = {"ocellus", "ocellus_intermodes", "ocellus_isodata",
        "ocellus_moments", "ocellus_percentile", "no_filter", "fixed_threshold", "orb_every_frame"};
    return m;
}

bool read_pot_folder(const std::string& dir, PlanarInput* out, std::string* why)
{
    namespace fs = std::filesystem;
    const fs::path root(dir);
    std::vector<fs::path> files;
    std::error_code ec;
    for (const fs::directory_entry& e : fs::directory_iterator(root / "img", ec)) {
        const std::string ext = e.path().extension().string();
        if (ext == ".png" || ext == ".jpg" || ext == ".jpeg") {
            files.push_back(e.path());
        }
    }
    if (ec || files.empty()) {
        *why = dir + "/img holds no .png or .jpg frames";
        return false;
    }
    std::sort(files.begin(), files.end());
    std::ifstream gt(root / "groundtruth.txt");
    if (!gt) {
        *why = "cannot read " + dir + "/groundtruth.txt";
        return false;
    }
    out->name = root.filename().string();
    out->gt.clear();
    std::string line;
    int line_no = 0;
    while (std::getline(gt, line)) {
        ++line_no;
        if (line.find_first_not_of(" \t\r") == std::string::npos) {
            continue;
        }
        std::replace(line.begin(), line.end(), ',', ' ');
        std::istringstream ss(line);
        std::array<cv::Point2f, 4> c{};
        for (cv::Point2f& p : c) {
            ss >> p.x >> p.y;
        }
        if (!ss) {
            *why = dir + "/groundtruth.txt line " + std::to_string(line_no) + ": wants 8 numbers x1 y1 ... x4 y4";
            return false;
        }
        out->gt.push_back(c);
    }
    if (out->gt.size() != files.size()) {
        *why = dir + ": groundtruth.txt has " + std::to_string(out->gt.size()) + " lines for " +
            std::to_string(files.size()) + " frames";
        return false;
    }
    out->grey.clear();
    for (const fs::path& f : files) {
        cv::Mat g = cv::imread(f.string(), cv::IMREAD_GRAYSCALE);
        if (g.empty()) {
            *why = "cannot decode frame " + f.string();
            return false;
        }
        if (!out->grey.empty() && g.size() != out->grey.front().size()) {
            *why = "frame " + f.string() + " differs in size from the first frame";
            return false;
        }
        out->grey.push_back(g);
    }
    const std::array<cv::Point2f, 4>& c0 = out->gt.front();
    out->object = cv::imread((root / "object.png").string(), cv::IMREAD_COLOR);
    if (out->object.empty()) {
        // The first frame defines the object: rectify its quad.
        const double w = 0.5 * (cv::norm(c0[1] - c0[0]) + cv::norm(c0[2] - c0[3]));
        const double h = 0.5 * (cv::norm(c0[3] - c0[0]) + cv::norm(c0[2] - c0[1]));
        if (!(w >= 8 && h >= 8)) {
            *why = dir + ": the first frame's object is smaller than 8 px";
            return false;
        }
        const cv::Point2f dst[4] = {{0, 0}, {static_cast<float>(w), 0}, {static_cast<float>(w), static_cast<float>(h)},
            {0, static_cast<float>(h)}};
        const cv::Mat H = cv::getPerspectiveTransform(c0.data(), dst);
        cv::warpPerspective(out->grey.front(), out->object, H, cv::Size(cvRound(w), cvRound(h)));
    }
    out->world_per_object_px = 1.0 / out->object.cols; // object widths, unless K.yaml says metres
    out->have_K = false;
    if (fs::exists(root / "K.yaml")) {
        cv::FileStorage fsK;
        if (!yaml::open_file_storage((root / "K.yaml").string(), &fsK, why)) {
            return false;
        }
        cv::Mat K;
        fsK["K"] >> K;
        if (K.rows != 3 || K.cols != 3) {
            *why = dir + "/K.yaml: wants a 3x3 matrix named K";
            return false;
        }
        K.convertTo(K, CV_64F);
        out->K = cv::Matx33d(K);
        out->have_K = true;
        double width_m = 0;
        fsK["object_width_m"] >> width_m;
        if (width_m > 0) {
            out->world_per_object_px = width_m / out->object.cols;
        }
    }
    out->occluded.clear();
    std::ifstream occ(root / "occlusion.txt");
    for (double v = 0; occ >> v;) {
        out->occluded.push_back(v);
    }
    if (out->occluded.size() != out->grey.size()) {
        out->occluded.clear();
    }
    return true;
}

int synth_count()
{
    return static_cast<int>(sar::synth::default_specs().size());
}

bool make_synth_input(int index, int frames, PlanarInput* out, std::string* why, bool disturbances)
{
    std::vector<sar::synth::PlanarSequenceSpec> specs = sar::synth::default_specs(frames);
    for (sar::synth::PlanarSequenceSpec& s : specs) {
        s.occluders = s.overlay = s.lighting = s.blur = disturbances;
    }
    if (index < 0 || index >= static_cast<int>(specs.size())) {
        *why = "no generated sequence " + std::to_string(index);
        return false;
    }
    sar::synth::PlanarSequenceRenderer r;
    if (!r.configure(specs[static_cast<std::size_t>(index)], why)) {
        return false;
    }
    out->name = specs[static_cast<std::size_t>(index)].name;
    out->object = r.object().clone();
    out->world_per_object_px = r.world_per_object_px();
    out->have_K = true;
    out->K = r.K();
    out->grey.clear();
    out->gt.clear();
    out->occluded.clear();
    cv::Mat bgr;
    sar::synth::PlanarFrameTruth t;
    for (int i = 0; i < frames; ++i) {
        r.render(i, bgr, &t);
        cv::Mat g;
        cv::cvtColor(bgr, g, cv::COLOR_BGR2GRAY);
        out->grey.push_back(g);
        out->gt.push_back(t.corners_px);
        out->occluded.push_back(t.occluded_fraction);
    }
    return true;
}

bool run_planar_method(const PlanarInput& in, const std::string& method, const PlanarRunOptions& opt,
    MethodRecord* rec, std::string* why)
{
    using clock = std::chrono::steady_clock;
    *rec = {};
    if (in.grey.empty() || in.gt.size() != in.grey.size()) {
        *why = "sequence " + in.name + " has no frames or no ground truth per frame";
        return false;
    }
    const cv::Size size = in.grey.front().size();
    sar::DetectorParams dp;
    dp.scene_features = opt.scene_features;
    sar::ObjectModel model;
    if (!sar::build_object_model(in.object, dp, &model, why)) {
        *why = in.name + ": " + *why;
        return false;
    }
    const bool orb = method == "orb_every_frame";
    // The tracker's detection step verifies model corners by the ORB fit (detection.h); ORB on every
    // frame stays the paper's baseline, ORB detection and matching alone.
    dp.verified_points = orb ? 0 : opt.verified_points;
    sar::Detector detector;
    if (!detector.configure(dp, &model, why)) {
        return false;
    }
    const cv::Matx33d K = in.have_K ? in.K
                                    : cv::Matx33d(size.width, 0, 0.5 * size.width, 0, size.width, 0.5 * size.height, 0, 0, 1);
    sar::PoseParams pp;
    pp.K_cam = K;
    pp.world_per_object_px = in.world_per_object_px;
    sar::RendererParams rp;
    rp.projector_width = size.width;
    rp.projector_height = size.height;
    rp.K_proj = K;
    rp.T_proj_from_cam.t = cv::Vec3d(-kProjectorBaseline * model.size_px.width * in.world_per_object_px, 0, 0);
    rp.object_px = model.size_px;
    rp.world_per_object_px = in.world_per_object_px;
    sar::ProjectionRenderer renderer;
    if (!renderer.configure(rp, why)) {
        return false;
    }
    cv::Mat content;
    if (in.object.channels() == 3) {
        content = in.object;
    } else {
        cv::cvtColor(in.object, content, cv::COLOR_GRAY2BGR);
    }
    sar::PlanarTrackerParams tp;
    tp.image_width = size.width;
    tp.image_height = size.height;
    tp.max_features = opt.max_features;
    tp.min_tracked = std::min(opt.min_tracked, opt.max_features);
    tp.threshold.max_features = std::max(tp.threshold.max_features, opt.max_features);
    tp.max_new_features = dp.scene_features + dp.verified_points;
    tp.pose = pp;
    if (!orb && !parse_tracker_method(method, &tp)) {
        *why = "unknown planar method " + method;
        return false;
    }
    sar::PlanarTracker tracker;
    if (!orb && !tracker.configure(tp, &model, why)) {
        return false;
    }
    sar::PoseEstimator orb_pose;
    if (orb && !orb_pose.configure(pp, dp.scene_features, why)) {
        return false;
    }
    sar::DetectionResult pending;
    int64_t deliver_at = -1;
    sar::DetectionResult det;
    std::vector<cv::Point2f> det_obj;
    std::array<cv::Point2f, 4> last{};
    bool have_last = false;
    const std::vector<cv::Point2f> obj_corners = model.corners();
    for (std::size_t k = 0; k < in.grey.size(); ++k) {
        const ImageView view = view_of(in.grey[k], static_cast<int64_t>(k));
        bool pose_ok = false;
        sar::RigidTransform T;
        const double c0 = cpu_ms();
        const auto t0 = clock::now();
        if (orb) {
            detector.detect(in.grey[k], static_cast<int64_t>(k), {}, &det);
            const auto t1 = clock::now();
            rec->detect_ms.push_back(std::chrono::duration<double, std::milli>(t1 - t0).count());
            std::array<cv::Point2f, 4> c{};
            for (std::size_t i = 0; i < 4; ++i) {
                c[i] = sar::apply_homography(det.H_cam_from_obj, obj_corners[i]);
            }
            // The same outline test as the tracker's, without its frame-to-frame area ratio.
            if (det.ok() && det.points_px.size() >= kMinOrbInliers && sar::plausible_outline(c, 0.0, size)) {
                last = c;
                have_last = true;
                det_obj.clear();
                for (int j : det.object_index) {
                    det_obj.push_back(model.p_w[static_cast<std::size_t>(j)]);
                }
                pose_ok = orb_pose.estimate(det_obj, det.points_px, &T);
            }
            rec->pnp_ms.push_back(ms_since(t1));
            rec->features.push_back(static_cast<double>(det.points_px.size()));
        } else {
            const bool arrive = deliver_at == static_cast<int64_t>(k);
            const sar::TrackResult& r = tracker.track(view, arrive ? &pending : nullptr);
            if (r.tracking) {
                last = r.corners_px;
                have_last = true;
            }
            pose_ok = r.pose_ok;
            T = r.T_cam_from_world;
            rec->lk_ms.push_back(r.times.lk_ms);
            rec->threshold_ms.push_back(r.times.threshold_ms);
            rec->filter_ms.push_back(r.times.filter_ms + r.times.transfer_ms);
            rec->pnp_ms.push_back(r.times.pnp_ms);
            rec->features.push_back(r.features);
            rec->t_nor.push_back(r.t_nor);
            rec->tracking.push_back(r.tracking ? 1 : 0);
            rec->lk_lost.push_back(r.lk_lost);
            rec->outliers.push_back(r.outliers);
            rec->added.push_back(r.added);
            rec->duplicates.push_back(r.duplicates);
            rec->threshold_px.push_back(r.threshold_px);
        }
        double render_ms = 0;
        if (opt.render && pose_ok) {
            const auto tr = clock::now();
            renderer.render(content, T);
            render_ms = ms_since(tr);
        }
        rec->render_ms.push_back(render_ms);
        rec->track_ms.push_back(ms_since(t0));
        rec->track_cpu_ms.push_back(cpu_ms() - c0);
        const bool start_detection = !orb && tracker.detection_due();
        if (!orb) {
            rec->detection_started.push_back(start_detection ? 1 : 0);
        }
        if (start_detection) {
            // The detection step: computed now, handed over `delay` frames later (a worker thread's
            // latency, made reproducible). Not part of the tracking step's time.
            const auto td = clock::now();
            detector.detect(tracker.grey(), static_cast<int64_t>(k), tracker.detection_quad(), &pending);
            rec->detect_ms.push_back(ms_since(td));
            tracker.detection_started();
            deliver_at = static_cast<int64_t>(k) + std::max(1, opt.detection_delay_frames);
        }
        rec->corner_err_px.push_back(have_last ? corner_error(last, in.gt[k]) : -1.0);
        rec->occluded.push_back(k < in.occluded.size() ? in.occluded[k] : 0.0);
        if (in.have_K && pose_ok) {
            sar::RigidTransform G;
            if (gt_pose(in, in.gt[k], &G)) {
                double te = 0;
                double re = 0;
                pose_errors(T, G, &te, &re);
                rec->pose_t_err.push_back(te);
                rec->pose_r_err_deg.push_back(re);
            }
        }
    }
    return true;
}

void append_record(MethodRecord* into, const MethodRecord& from)
{
    const auto cat = [](std::vector<double>& a, const std::vector<double>& b) { a.insert(a.end(), b.begin(), b.end()); };
    cat(into->corner_err_px, from.corner_err_px);
    cat(into->pose_t_err, from.pose_t_err);
    cat(into->pose_r_err_deg, from.pose_r_err_deg);
    cat(into->track_ms, from.track_ms);
    cat(into->track_cpu_ms, from.track_cpu_ms);
    cat(into->lk_ms, from.lk_ms);
    cat(into->threshold_ms, from.threshold_ms);
    cat(into->filter_ms, from.filter_ms);
    cat(into->pnp_ms, from.pnp_ms);
    cat(into->render_ms, from.render_ms);
    cat(into->detect_ms, from.detect_ms);
    cat(into->features, from.features);
    cat(into->t_nor, from.t_nor);
    cat(into->occluded, from.occluded);
    const auto cati = [](std::vector<int>& a, const std::vector<int>& b) { a.insert(a.end(), b.begin(), b.end()); };
    cati(into->tracking, from.tracking);
    cati(into->lk_lost, from.lk_lost);
    cati(into->outliers, from.outliers);
    cati(into->added, from.added);
    cati(into->duplicates, from.duplicates);
    cati(into->detection_started, from.detection_started);
    cat(into->threshold_px, from.threshold_px);
}

nlohmann::json score_record(const MethodRecord& rec, bool have_K)
{
    std::vector<double> err;
    std::vector<double> err_occ;
    int failures = 0;
    for (std::size_t i = 0; i < rec.corner_err_px.size(); ++i) {
        const double e = rec.corner_err_px[i];
        if (e < 0 || e > kFailurePx) {
            ++failures;
        }
        if (e >= 0) {
            err.push_back(e);
            if (i < rec.occluded.size() && rec.occluded[i] >= kOccludedFraction) {
                err_occ.push_back(e);
            }
        }
    }
    const double frames = static_cast<double>(rec.corner_err_px.size());
    nlohmann::json j = {{"frames", rec.corner_err_px.size()}, {"corner_rmse_px", rms(err)},
        {"corner_median_px", percentile(err, 0.5)}, {"corner_p95_px", percentile(err, 0.95)},
        {"failure_rate", frames > 0 ? failures / frames : 0.0}, {"occluded_frames", err_occ.size()},
        {"corner_rmse_occluded_px", rms(err_occ)}, {"track_p50_ms", percentile(rec.track_ms, 0.5)},
        {"track_p99_ms", percentile(rec.track_ms, 0.99)}, {"track_cpu_p50_ms", percentile(rec.track_cpu_ms, 0.5)},
        {"track_cpu_p99_ms", percentile(rec.track_cpu_ms, 0.99)}, {"lk_ms", percentile(rec.lk_ms, 0.5)},
        {"threshold_ms", percentile(rec.threshold_ms, 0.5)}, {"filter_ms", percentile(rec.filter_ms, 0.5)},
        {"pnp_ms", percentile(rec.pnp_ms, 0.5)}, {"render_ms", percentile(rec.render_ms, 0.5)},
        {"detect_ms", percentile(rec.detect_ms, 0.5)}, {"detections", rec.detect_ms.size()},
        {"features_mean", rec.features.empty() ? 0.0 : std::accumulate(rec.features.begin(), rec.features.end(), 0.0) /
                    static_cast<double>(rec.features.size())}};
    if (!rec.t_nor.empty()) {
        j["t_nor_final"] = rec.t_nor.back();
    }
    if (have_K) {
        j["pose_rmse"] = rms(rec.pose_t_err);
        j["pose_rot_rmse_deg"] = rms(rec.pose_r_err_deg);
    }
    return j;
}

} // namespace ocellus::tools
