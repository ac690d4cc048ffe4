// ocellus-eval slam: the stereo EKF SLAM (algorithms/slam/) against ground truth.
//
//   ocellus-eval slam --sim CONFIG|default [--frames image|features] [--max-landmarks N] [--ekf fej|standard]
//                     [--retire-after N] [--recycle-after N] [--plot PNG] [--steps CSV] --json FILE
//       the simulated office of tests/slam/slam_sim.h described by a TOML file (default:
//       tests/slam/default_world.toml). --frames features (the default) feeds the simulated front end's
//       measurements; --frames image renders every stereo pair and runs the real front end (census SGM +
//       KLT) on it.
//   ocellus-eval slam --sim CONFIG --write-asl DIR
//       renders the simulated run as an ASL recording (cam0, cam1, sensor.yaml with T_BS, odometry.csv)
//       with its ground truth DIR/gt.tum, then exits.
//   ocellus-eval slam --input ASL_DIR --gt TUM_FILE [--matcher census|sgbm] [--max-landmarks N] [--ekf fej|standard]
//                     [--retire-after N] [--recycle-after N] [--plot PNG] [--steps CSV] --json FILE
//       an ASL recording with odometry.csv; the ground truth is the body pose in TUM format
//       ("t x y z qx qy qz qw", t in seconds), associated with each frame by the nearest time (within 20 ms).
//
// Methods in one run: odometry (dead reckoning through the same filter), slam3d_batch (innovation gating,
// batch update), slam3d (feature validation of section IV.B), slam3d_loop (slam3d with the loop closure of
// section V). Keys per method: ate_rmse_m (planar position, no alignment: the filter starts at the true
// pose), final_err_m, nees_in_bound (share of frames whose pose NEES is inside the 95 % chi-square bound,
// 3 dof), loop_closures, update_ms_p50, landmarks. The PNG plots the x, y and heading errors of every method
// with their 2-sigma bounds (the paper's Figs. 5, 6 and 8), next to the JSON file unless --plot says where.
// --max-landmarks (default 400) bounds the map, and so the EKF's cost; past it no landmark is added.
// --ekf: fej (default) linearises with first-estimates Jacobians, standard as the paper's EKF does.
// --retire-after N (default 3, 0: never): landmarks the validation leaves out more than a fifth of the
// time, once offered N times, are no longer observed (slam3d and slam3d_loop; StereoSlamParams).
// --recycle-after N (default 40, 0: never): in a full map, a new landmark takes the place of a retired one or
// of the least observed one unseen for N frames (every method but odometry; StereoSlamParams).
// --steps writes every method's per-frame estimate, truth, pose variances, NEES and map size as CSV.

#include "../../tests/slam/slam_sim.h"
#include "recording/asl.h"
#include "slam/front_end.h"
#include "slam/stereo_slam.h"
#include "stereo/stereo_matcher.h"
#include "tools/cli_args.h"
#include "tools/json_out.h"

#include <Eigen/Cholesky>
#include <Eigen/Geometry>
#include <opencv2/core/utility.hpp>
#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <memory>
#include <sstream>
#include <string>
#include <vector>

namespace ocellus {

namespace {

using slam::Mat3;
using slam::Vec3;

constexpr int kExitUsage = 2;
constexpr double kChi2Pose95 = 7.815; // 3 dof
constexpr double kGtMaxSkewS = 0.02;
constexpr int kStereoDisparities = 64;
// The filter's noise model. Stereo: the front end's pixel and disparity noise, stated above what the
// simulated front end has (0.3, 0.3, 0.15 px), as a tuned filter states it; the paper's Table I has 1.0 and
// 0.5 for its camera. Odometry: the simulated (or, for recordings, assumed) noise inflated by 1.5 against
// the EKF's linearisation overconfidence in heading. Both chosen on seeds 1-3 of the default world.
constexpr double kSigmaUvPx = 0.8;
constexpr double kSigmaDPx = 0.4;
constexpr double kOdometryNoiseInflation = 1.5;
constexpr double kRecordingOdometrySigma = 0.03; // V (m/s) and omega (rad/s) when a recording does not say

const char* const kMethods[] = {"odometry", "slam3d_batch", "slam3d", "slam3d_loop"};

struct Step {
    double t_s = 0;
    Vec3 est = Vec3::Zero();
    Mat3 P = Mat3::Identity();
    Vec3 truth = Vec3::Zero();
    bool has_truth = false;
    int landmarks = 0;
    int observed = 0;
    int used = 0;
};

// The pose error (heading wrapped) and its NEES; false when P is not positive definite.
bool pose_nees(const Step& s, Vec3* e, double* nees)
{
    *e = s.est - s.truth;
    (*e)(2) = slam::wrap_angle((*e)(2));
    const Eigen::LLT<Mat3> llt(s.P);
    if (llt.info() != Eigen::Success) {
        return false;
    }
    *nees = e->dot(llt.solve(*e));
    return true;
}

struct MethodRun {
    std::string name;
    std::vector<Step> steps;
    std::vector<double> update_ms;
    int loop_closures = 0;
    int landmarks = 0;
};

// What the command line sets of the filter.
struct FilterOptions {
    int max_landmarks = 400;
    bool first_estimates = true; // --ekf fej (default) or standard
    int retire_after = 3; // --retire-after: StereoSlamParams::retire_min_observations (0: never)
    int recycle_after = 40; // --recycle-after: StereoSlamParams::recycle_unseen_frames (0: never)
};

// The filter settings of the evaluation.
slam::StereoSlamParams slam_params(
    const slam::StereoCamera& cam, int method_index, double sigma_v, double sigma_omega, const FilterOptions& filter)
{
    slam::StereoSlamParams p;
    p.camera = cam;
    p.noise.sigma_u_px = kSigmaUvPx;
    p.noise.sigma_v_px = kSigmaUvPx;
    p.noise.sigma_d_px = kSigmaDPx;
    p.ekf.sigma_v_mps = sigma_v * kOdometryNoiseInflation;
    p.ekf.sigma_omega_radps = sigma_omega * kOdometryNoiseInflation;
    p.ekf.max_landmarks = filter.max_landmarks;
    p.ekf.first_estimate_jacobians = filter.first_estimates;
    p.retire_min_observations = filter.retire_after;
    p.recycle_unseen_frames = filter.recycle_after;
    p.ekf.max_observations = 64;
    p.method = method_index == 0 ? slam::SlamMethod::Odometry
        : method_index == 1      ? slam::SlamMethod::Batch
                                 : slam::SlamMethod::Validated;
    p.loop.enabled = method_index == 3;
    return p;
}

double median(std::vector<double> v)
{
    if (v.empty()) {
        return 0.0;
    }
    std::nth_element(v.begin(), v.begin() + static_cast<std::ptrdiff_t>(v.size() / 2), v.end());
    return v[v.size() / 2];
}

nlohmann::json score(const MethodRun& r)
{
    double se = 0;
    int n = 0;
    int in_bound = 0;
    double final_err = 0;
    for (const Step& s : r.steps) {
        if (!s.has_truth) {
            continue;
        }
        Vec3 e;
        double nees = 0;
        const bool pd = pose_nees(s, &e, &nees);
        se += e.head<2>().squaredNorm();
        ++n;
        in_bound += pd && nees <= kChi2Pose95;
        final_err = e.head<2>().norm();
    }
    return {{"ate_rmse_m", n ? std::sqrt(se / n) : 0.0}, {"final_err_m", final_err},
        {"nees_in_bound", n ? static_cast<double>(in_bound) / n : 0.0}, {"loop_closures", r.loop_closures},
        {"update_ms_p50", median(r.update_ms)}, {"landmarks", r.landmarks}, {"frames", n}};
}

// x, y, heading errors with 2-sigma bounds, one column per method.
bool plot(const std::vector<MethodRun>& runs, const std::string& path)
{
    constexpr int kW = 320;
    constexpr int kH = 150;
    constexpr int kMargin = 24;
    const char* rows[] = {"x (m)", "y (m)", "heading (rad)"};
    cv::Mat img(3 * kH + kMargin, static_cast<int>(runs.size()) * kW, CV_8UC3, cv::Scalar(255, 255, 255));
    for (std::size_t c = 0; c < runs.size(); ++c) {
        const MethodRun& r = runs[c];
        cv::putText(img, r.name, cv::Point(static_cast<int>(c) * kW + 8, 16), cv::FONT_HERSHEY_SIMPLEX, 0.5,
            cv::Scalar(0, 0, 0), 1, cv::LINE_AA);
        const double t0 = r.steps.empty() ? 0 : r.steps.front().t_s;
        const double t1 = r.steps.empty() ? 1 : std::max(t0 + 1e-3, r.steps.back().t_s);
        for (int k = 0; k < 3; ++k) {
            double ymax = 1e-3;
            for (const Step& s : r.steps) {
                if (s.has_truth) {
                    const double e = k == 2 ? slam::wrap_angle(s.est(2) - s.truth(2)) : s.est(k) - s.truth(k);
                    ymax = std::max({ymax, std::abs(e), 2 * std::sqrt(s.P(k, k))});
                }
            }
            const cv::Rect box(static_cast<int>(c) * kW + 40, kMargin + k * kH + 6, kW - 50, kH - 18);
            cv::rectangle(img, box, cv::Scalar(160, 160, 160));
            const int mid = box.y + box.height / 2;
            cv::line(img, cv::Point(box.x, mid), cv::Point(box.x + box.width, mid), cv::Scalar(200, 200, 200));
            char label[64];
            std::snprintf(label, sizeof label, "%.2g", ymax);
            cv::putText(
                img, label, cv::Point(box.x - 38, box.y + 10), cv::FONT_HERSHEY_PLAIN, 0.8, cv::Scalar(0, 0, 0));
            cv::putText(
                img, rows[k], cv::Point(box.x + 4, box.y + 12), cv::FONT_HERSHEY_PLAIN, 0.9, cv::Scalar(0, 0, 0));
            std::vector<cv::Point> err;
            std::vector<cv::Point> hi;
            std::vector<cv::Point> lo;
            for (const Step& s : r.steps) {
                if (!s.has_truth) {
                    continue;
                }
                const int x = box.x + static_cast<int>((s.t_s - t0) / (t1 - t0) * box.width);
                const double e = k == 2 ? slam::wrap_angle(s.est(2) - s.truth(2)) : s.est(k) - s.truth(k);
                const double b = 2 * std::sqrt(s.P(k, k));
                const double half_height = 0.5 * box.height;
                auto y_of = [&](double val) { return mid - static_cast<int>(val / ymax * half_height); };
                err.emplace_back(x, y_of(e));
                hi.emplace_back(x, y_of(b));
                lo.emplace_back(x, y_of(-b));
            }
            cv::polylines(img, hi, false, cv::Scalar(0, 0, 220), 1, cv::LINE_AA);
            cv::polylines(img, lo, false, cv::Scalar(0, 0, 220), 1, cv::LINE_AA);
            cv::polylines(img, err, false, cv::Scalar(200, 80, 0), 1, cv::LINE_AA);
        }
    }
    cv::putText(img, "blue: error, red: 2-sigma bound; x axis: time", cv::Point(8, img.rows - 4),
        cv::FONT_HERSHEY_PLAIN, 0.9, cv::Scalar(0, 0, 0));
    return cv::imwrite(path, img);
}

std::string plot_path_for(const std::string& json, const std::string& plot_opt)
{
    if (!plot_opt.empty()) {
        return plot_opt;
    }
    if (json == "-") {
        return "slam_errors.png";
    }
    std::filesystem::path p(json);
    p.replace_extension(".png");
    return p.string();
}

// Every method's steps as CSV: estimate, truth, pose variances, NEES, map size, observations.
bool write_steps(const std::vector<MethodRun>& runs, const std::string& path)
{
    std::ofstream out(path);
    out << "method,t_s,x_m,y_m,phi_rad,x_true_m,y_true_m,phi_true_rad,P_xx,P_yy,P_phiphi,nees,landmarks,observed,"
           "used\n";
    char line[400];
    for (const MethodRun& r : runs) {
        for (const Step& s : r.steps) {
            if (!s.has_truth) {
                continue;
            }
            Vec3 e;
            double nees = -1;
            (void)pose_nees(s, &e, &nees);
            std::snprintf(line, sizeof line, "%s,%.3f,%.6f,%.6f,%.6f,%.6f,%.6f,%.6f,%.6g,%.6g,%.6g,%.4f,%d,%d,%d\n",
                r.name.c_str(), s.t_s, s.est.x(), s.est.y(), s.est.z(), s.truth.x(), s.truth.y(), s.truth.z(),
                s.P(0, 0), s.P(1, 1), s.P(2, 2), nees, s.landmarks, s.observed, s.used);
            out << line;
        }
    }
    return static_cast<bool>(out);
}

struct Outputs {
    std::string json;
    std::string plot; // empty: next to the JSON file
    std::string steps;
};

int finish(const std::string& task, const std::string& input, const std::vector<MethodRun>& runs,
    const Outputs& outputs, nlohmann::json extra)
{
    const std::string& json = outputs.json;
    const std::string& plot_opt = outputs.plot;
    if (!outputs.steps.empty() && !write_steps(runs, outputs.steps)) {
        std::fprintf(stderr, "ocellus-eval slam: cannot write %s\n", outputs.steps.c_str());
        return 1;
    }
    nlohmann::json doc = tool_document(task, input);
    for (const MethodRun& r : runs) {
        doc["methods"][r.name] = score(r);
        const nlohmann::json& m = doc["methods"][r.name];
        std::fprintf(stderr,
            "%-13s ate %.3f m  final %.3f m  nees_in_bound %.3f  loops %d  update p50 %.2f ms  landmarks %d\n",
            r.name.c_str(), m["ate_rmse_m"].get<double>(), m["final_err_m"].get<double>(),
            m["nees_in_bound"].get<double>(), r.loop_closures, m["update_ms_p50"].get<double>(), r.landmarks);
    }
    for (auto& [k, v] : extra.items()) {
        doc[k] = v;
    }
    const std::string png = plot_path_for(json, plot_opt);
    if (!plot(runs, png)) {
        std::fprintf(stderr, "ocellus-eval slam: cannot write %s\n", png.c_str());
        return 1;
    }
    doc["plot"] = png;
    return write_tool_json(json, doc) ? 0 : 1;
}

// The image path: disparity, front end and filter for one stereo pair.
class ImagePipeline {
public:
    bool configure(const slam::StereoSlamParams& p, int width, int height, const std::string& matcher, std::string* why)
    {
        if (matcher == "sgbm") {
            disparity_ = slam::make_sgbm_disparity(kStereoDisparities, 5);
        } else {
            StereoParams sp;
            sp.num_disparities = kStereoDisparities;
            disparity_ = slam::make_census_disparity(sp, width, height, why);
        }
        if (!disparity_) {
            return false;
        }
        slam::FrontEndParams fp;
        fp.f_px = p.camera.f_px;
        fp.baseline_m = p.camera.baseline_m;
        fp.max_depth_std_m = p.max_depth_std_m;
        return front_.configure(fp, width, height, why);
    }
    bool features(const cv::Mat& left, const cv::Mat& right, std::vector<slam::StereoFeature>* out, std::string* why)
    {
        return disparity_->compute(left, right, &disp_, why) && front_.process(left, disp_, out, why);
    }

private:
    std::unique_ptr<slam::DisparitySource> disparity_;
    slam::StereoFrontEnd front_;
    cv::Mat disp_;
};

struct ImageFrame {
    cv::Mat left;
    std::vector<slam::StereoFeature> features;
};

int run_sim(const std::string& config, const std::string& frames, const std::string& write_asl, const Outputs& outputs,
    const FilterOptions& filter_options)
{
    using namespace slam::sim;
    SimParams sp;
    std::string why;
    const std::string path = config == "default" ? std::string(OCELLUS_SLAM_DEFAULT_WORLD) : config;
    if (!load_sim_params(path, &sp, &why)) {
        std::fprintf(stderr, "ocellus-eval slam: %s\n", why.c_str());
        return 1;
    }
    SlamSim sim;
    if (!sim.build(sp, &why)) {
        std::fprintf(stderr, "ocellus-eval slam: %s\n", why.c_str());
        return 1;
    }
    if (!write_asl.empty()) {
        namespace fs = std::filesystem;
        std::error_code ec;
        for (const char* cam : {"cam0", "cam1"}) {
            fs::create_directories(fs::path(write_asl) / cam / "data", ec);
        }
        std::ofstream idx0(fs::path(write_asl) / "cam0" / "data.csv");
        std::ofstream idx1(fs::path(write_asl) / "cam1" / "data.csv");
        std::ofstream odo(fs::path(write_asl) / "odometry.csv");
        std::ofstream gt(fs::path(write_asl) / "gt.tum");
        if (ec || !idx0 || !idx1 || !odo || !gt) {
            std::fprintf(stderr, "ocellus-eval slam: cannot create the recording in %s\n", write_asl.c_str());
            return 1;
        }
        idx0 << asl::kIndexHeader << "\n";
        idx1 << asl::kIndexHeader << "\n";
        odo << asl::kOdometryHeader << "\n";
        gt << "# timestamp tx ty tz qx qy qz qw (body pose, rear-axle centre)\n";
        const slam::StereoCamera cam = sim.camera();
        for (int c = 0; c < 2; ++c) {
            asl::SensorInfo info;
            info.comment = std::string("simulated office stereo cam") + (c ? "1" : "0");
            info.width = sp.width;
            info.height = sp.height;
            info.rate_hz = sp.rate_hz;
            info.calibration.known = true;
            info.calibration.fx = info.calibration.fy = cam.f_px;
            info.calibration.cx = cam.cx_px;
            info.calibration.cy = cam.cy_px;
            Eigen::Matrix4d T = Eigen::Matrix4d::Identity();
            T.topLeftCorner<3, 3>() = cam.R_robot_from_cam;
            T.topRightCorner<3, 1>() = cam.t_robot_cam_m + cam.R_robot_from_cam * Vec3(c * cam.baseline_m, 0, 0);
            for (int i = 0; i < 16; ++i) {
                info.calibration.T_BS[i] = T(i / 4, i % 4);
            }
            std::ofstream y(fs::path(write_asl) / (c ? "cam1" : "cam0") / "sensor.yaml");
            y << asl::format_sensor_yaml(info);
        }
        cv::Mat left;
        cv::Mat right;
        for (int k = 0; k < sim.frames(); ++k) {
            const int64_t t = sim.t_ns(k);
            sim.render(k, &left, &right);
            const std::string name = asl::image_name(t);
            if (!cv::imwrite((fs::path(write_asl) / "cam0" / "data" / name).string(), left) ||
                !cv::imwrite((fs::path(write_asl) / "cam1" / "data" / name).string(), right)) {
                std::fprintf(stderr, "ocellus-eval slam: cannot write images in %s\n", write_asl.c_str());
                return 1;
            }
            idx0 << asl::format_index_line(t, name);
            idx1 << asl::format_index_line(t, name);
            // odometry.csv: the (V, omega) that drives this frame to the next, stamped at this frame.
            if (k + 1 < sim.frames()) {
                OdometrySample o = sim.odometry(k + 1);
                o.t_ns = t;
                odo << asl::format_odometry_line(o);
            }
            const Vec3& p = sim.true_pose(k);
            char line[160];
            std::snprintf(line, sizeof line, "%.9f %.6f %.6f 0 0 0 %.9f %.9f\n", static_cast<double>(t) * 1e-9, p.x(),
                p.y(), std::sin(p.z() / 2), std::cos(p.z() / 2));
            gt << line;
        }
        std::fprintf(stderr, "ocellus-eval slam: %d frames written to %s\n", sim.frames(), write_asl.c_str());
        return 0;
    }
    if (frames != "features" && frames != "image") {
        std::fprintf(stderr, "ocellus-eval slam: --frames wants features or image, not %s\n", frames.c_str());
        return kExitUsage;
    }
    std::vector<MethodRun> runs;
    // The image front end runs once per frame; every method then sees the same features and left image.
    std::vector<ImageFrame> rendered;
    if (frames == "image") {
        ImagePipeline images;
        const slam::StereoSlamParams p0 = slam_params(sim.camera(), 0, 1, 1, filter_options);
        if (!images.configure(p0, sp.width, sp.height, "census", &why)) {
            std::fprintf(stderr, "ocellus-eval slam: %s\n", why.c_str());
            return 1;
        }
        cv::Mat right;
        rendered.resize(static_cast<std::size_t>(sim.frames()));
        for (int k = 0; k < sim.frames(); ++k) {
            ImageFrame& fr = rendered[static_cast<std::size_t>(k)];
            sim.render(k, &fr.left, &right);
            if (!images.features(fr.left, right, &fr.features, &why)) {
                std::fprintf(stderr, "ocellus-eval slam: frame %d: %s\n", k, why.c_str());
                return 1;
            }
        }
    }
    for (int mi = 0; mi < 4; ++mi) {
        const slam::StereoSlamParams p =
            slam_params(sim.camera(), mi, sp.odo_sigma_v_mps, sp.odo_sigma_omega_radps, filter_options);
        slam::StereoSlam filter;
        if (!filter.configure(p, &why)) {
            std::fprintf(stderr, "ocellus-eval slam: %s\n", why.c_str());
            return 1;
        }
        const Vec3& p0 = sim.true_pose(0);
        filter.reset(p0, Vec3(1e-6, 1e-6, 1e-8).asDiagonal());
        MethodRun run;
        run.name = kMethods[mi];
        for (int k = 0; k < sim.frames(); ++k) {
            if (k > 0) {
                filter.predict(sim.odometry(k).v_mps, sim.odometry(k).omega_radps, sim.dt_s());
            }
            const slam::SlamStepStats* st = nullptr;
            if (frames == "image") {
                const ImageFrame& fr = rendered[static_cast<std::size_t>(k)];
                slam::MatWindows windows(fr.left);
                st = &filter.update(fr.features.data(), static_cast<int>(fr.features.size()), &windows);
            } else {
                SlamSim::Windows windows(sim, k);
                const std::vector<slam::StereoFeature>& f = sim.features(k);
                st = &filter.update(f.data(), static_cast<int>(f.size()), p.loop.enabled ? &windows : nullptr);
            }
            if (st->observed > 0 && mi > 0) {
                run.update_ms.push_back(st->update_ms);
            }
            Step s;
            s.t_s = k * sim.dt_s();
            s.est = filter.ekf().pose();
            s.P = filter.ekf().pose_covariance();
            s.truth = sim.true_pose(k);
            s.has_truth = true;
            s.landmarks = filter.ekf().num_landmarks();
            s.observed = st->observed;
            s.used = st->used;
            run.steps.push_back(s);
        }
        run.loop_closures = filter.loop_closures();
        run.landmarks = filter.ekf().num_landmarks();
        runs.push_back(std::move(run));
    }
    return finish("slam", path + (frames == "image" ? " (rendered images)" : " (simulated features)"), runs, outputs,
        {{"frames", sim.frames()}, {"seed", sp.seed}, {"front_end", frames}});
}

struct GtPose {
    double t_s;
    Vec3 pose;
};

bool read_tum(const std::string& path, std::vector<GtPose>* out, std::string* why)
{
    std::ifstream in(path);
    if (!in) {
        *why = path + ": cannot open";
        return false;
    }
    std::string line;
    int n = 0;
    while (std::getline(in, line)) {
        ++n;
        if (line.empty() || line[0] == '#') {
            continue;
        }
        std::istringstream ss(line);
        double t, x, y, z, qx, qy, qz, qw;
        if (!(ss >> t >> x >> y >> z >> qx >> qy >> qz >> qw)) {
            *why = path + ":" + std::to_string(n) + ": want 8 numbers (t x y z qx qy qz qw)";
            return false;
        }
        const double yaw = std::atan2(2 * (qw * qz + qx * qy), 1 - 2 * (qy * qy + qz * qz));
        out->push_back({t, Vec3(x, y, yaw)});
    }
    if (out->empty()) {
        *why = path + ": no poses";
        return false;
    }
    std::sort(out->begin(), out->end(), [](const GtPose& a, const GtPose& b) { return a.t_s < b.t_s; });
    return true;
}

bool nearest_gt(const std::vector<GtPose>& gt, double t_s, Vec3* out)
{
    const auto it = std::lower_bound(gt.begin(), gt.end(), t_s, [](const GtPose& g, double t) { return g.t_s < t; });
    double best = 1e9;
    for (auto c : {it, it == gt.begin() ? it : it - 1}) {
        if (c != gt.end() && std::abs(c->t_s - t_s) < best) {
            best = std::abs(c->t_s - t_s);
            *out = c->pose;
        }
    }
    return best <= kGtMaxSkewS;
}

bool load_sensor(
    const std::string& dir, const char* cam, asl::SensorInfo* info, asl::IndexFile* index, std::string* why)
{
    std::string text;
    if (!asl::read_text_file(dir + "/" + cam + "/sensor.yaml", &text, why) ||
        !asl::parse_sensor_yaml(text, std::string(cam) + "/sensor.yaml", info, why)) {
        return false;
    }
    if (!info->calibration.known) {
        *why = std::string(cam) + "/sensor.yaml: no intrinsics";
        return false;
    }
    if (!asl::read_text_file(dir + "/" + cam + "/data.csv", &text, why)) {
        return false;
    }
    *index = asl::parse_index(text, std::string(cam) + "/data.csv");
    if (!index->problems.empty()) {
        *why = index->problems.front().to_string();
        return false;
    }
    return true;
}

int run_asl(const std::string& dir, const std::string& gt_path, const std::string& matcher, const Outputs& outputs,
    const FilterOptions& filter_options)
{
    std::string why;
    asl::SensorInfo s0;
    asl::SensorInfo s1;
    asl::IndexFile i0;
    asl::IndexFile i1;
    std::vector<GtPose> gt;
    std::string odo_text;
    if (!load_sensor(dir, "cam0", &s0, &i0, &why) || !load_sensor(dir, "cam1", &s1, &i1, &why) ||
        !read_tum(gt_path, &gt, &why) || !asl::read_text_file(dir + "/odometry.csv", &odo_text, &why)) {
        std::fprintf(stderr, "ocellus-eval slam: %s\n", why.c_str());
        return 1;
    }
    const asl::OdometryFile odo = asl::parse_odometry(odo_text, "odometry.csv");
    if (!odo.problems.empty() || odo.samples.empty()) {
        std::fprintf(stderr, "ocellus-eval slam: %s\n",
            odo.problems.empty() ? "odometry.csv: no samples" : odo.problems.front().to_string().c_str());
        return 1;
    }
    // Camera model: cam0's intrinsics and mounting (T_BS: sensor in body frame), the baseline from cam1's.
    auto T_of = [](const asl::SensorInfo& s) {
        Eigen::Matrix4d T;
        for (int i = 0; i < 16; ++i) {
            T(i / 4, i % 4) = s.calibration.T_BS[i];
        }
        return T;
    };
    const Eigen::Matrix4d T0 = T_of(s0);
    const Eigen::Matrix4d T1 = T_of(s1);
    slam::StereoCamera cam;
    cam.f_px = s0.calibration.fx;
    cam.cx_px = s0.calibration.cx;
    cam.cy_px = s0.calibration.cy;
    cam.R_robot_from_cam = T0.topLeftCorner<3, 3>();
    cam.t_robot_cam_m = T0.topRightCorner<3, 1>();
    cam.baseline_m = (T1.topRightCorner<3, 1>() - T0.topRightCorner<3, 1>()).norm();
    if (!cam.valid(&why)) {
        std::fprintf(stderr, "ocellus-eval slam: cam0/cam1 sensor.yaml: %s\n", why.c_str());
        return 1;
    }
    const std::size_t frames = std::min(i0.entries.size(), i1.entries.size());
    std::vector<MethodRun> runs;
    // The front end runs once per frame; every method then sees the same features and left image.
    std::vector<ImageFrame> loaded(frames);
    {
        const slam::StereoSlamParams p0 = slam_params(cam, 0, 1, 1, filter_options);
        ImagePipeline images;
        cv::Mat probe = cv::imread(dir + "/cam0/data/" + i0.entries.front().filename, cv::IMREAD_GRAYSCALE);
        if (probe.empty()) {
            std::fprintf(stderr, "ocellus-eval slam: cannot read cam0/data/%s\n", i0.entries.front().filename.c_str());
            return 1;
        }
        if (!images.configure(p0, probe.cols, probe.rows, matcher, &why)) {
            std::fprintf(stderr, "ocellus-eval slam: %s\n", why.c_str());
            return 1;
        }
        for (std::size_t k = 0; k < frames; ++k) {
            if (i1.entries[k].t_ns != i0.entries[k].t_ns) {
                std::fprintf(stderr, "ocellus-eval slam: frame %zu: cam0 and cam1 timestamps differ\n", k);
                return 1;
            }
            loaded[k].left = cv::imread(dir + "/cam0/data/" + i0.entries[k].filename, cv::IMREAD_GRAYSCALE);
            const cv::Mat right = cv::imread(dir + "/cam1/data/" + i1.entries[k].filename, cv::IMREAD_GRAYSCALE);
            if (loaded[k].left.empty() || right.empty() || loaded[k].left.size() != probe.size() ||
                right.size() != probe.size()) {
                std::fprintf(stderr, "ocellus-eval slam: frame %zu (%s): images missing or of another size\n", k,
                    i0.entries[k].filename.c_str());
                return 1;
            }
            if (!images.features(loaded[k].left, right, &loaded[k].features, &why)) {
                std::fprintf(stderr, "ocellus-eval slam: frame %zu: %s\n", k, why.c_str());
                return 1;
            }
        }
    }
    for (int mi = 0; mi < 4; ++mi) {
        // Odometry noise model: the evaluation's defaults (the recording does not say).
        const slam::StereoSlamParams p =
            slam_params(cam, mi, kRecordingOdometrySigma, kRecordingOdometrySigma, filter_options);
        slam::StereoSlam filter;
        if (!filter.configure(p, &why)) {
            std::fprintf(stderr, "ocellus-eval slam: %s\n", why.c_str());
            return 1;
        }
        MethodRun run;
        run.name = kMethods[mi];
        const double t_first = static_cast<double>(i0.entries.front().t_ns) * 1e-9;
        Vec3 start = Vec3::Zero();
        nearest_gt(gt, t_first, &start);
        filter.reset(start, Vec3(1e-6, 1e-6, 1e-8).asDiagonal());
        std::size_t oi = 0;
        OdometrySample last {};
        int64_t t_cur = i0.entries.front().t_ns;
        while (oi < odo.samples.size() && odo.samples[oi].t_ns <= t_cur) {
            last = odo.samples[oi++];
        }
        for (std::size_t k = 0; k < frames; ++k) {
            const int64_t t = i0.entries[k].t_ns;
            while (oi < odo.samples.size() && odo.samples[oi].t_ns <= t) {
                filter.predict(last.v_mps, last.omega_radps, static_cast<double>(odo.samples[oi].t_ns - t_cur) * 1e-9);
                t_cur = odo.samples[oi].t_ns;
                last = odo.samples[oi++];
            }
            if (t > t_cur) {
                filter.predict(last.v_mps, last.omega_radps, static_cast<double>(t - t_cur) * 1e-9);
                t_cur = t;
            }
            slam::MatWindows windows(loaded[k].left);
            const std::vector<slam::StereoFeature>& feats = loaded[k].features;
            const slam::SlamStepStats& st = filter.update(feats.data(), static_cast<int>(feats.size()), &windows);
            if (st.observed > 0 && mi > 0) {
                run.update_ms.push_back(st.update_ms);
            }
            Step s;
            s.t_s = static_cast<double>(t) * 1e-9 - t_first;
            s.est = filter.ekf().pose();
            s.P = filter.ekf().pose_covariance();
            s.has_truth = nearest_gt(gt, static_cast<double>(t) * 1e-9, &s.truth);
            s.landmarks = filter.ekf().num_landmarks();
            s.observed = st.observed;
            s.used = st.used;
            run.steps.push_back(s);
        }
        run.loop_closures = filter.loop_closures();
        run.landmarks = filter.ekf().num_landmarks();
        runs.push_back(std::move(run));
    }
    return finish("slam", dir, runs, outputs, {{"frames", frames}, {"matcher", matcher}});
}

} // namespace

int eval_slam(const std::vector<std::string>& args)
{
    std::string sim;
    std::string input;
    std::string gt;
    std::string json = "-";
    std::string plot_path;
    std::string frames = "features";
    std::string write_asl;
    std::string matcher = "census";
    std::string max_landmarks = "400";
    std::string steps;
    std::string ekf = "fej";
    std::string retire_after = "3";
    std::string recycle_after = "40";
    for (std::size_t i = 1; i < args.size(); ++i) {
        const bool has = i + 1 < args.size();
        std::string* field = nullptr;
        if (args[i] == "--sim") {
            field = &sim;
        } else if (args[i] == "--input") {
            field = &input;
        } else if (args[i] == "--gt") {
            field = &gt;
        } else if (args[i] == "--json") {
            field = &json;
        } else if (args[i] == "--plot") {
            field = &plot_path;
        } else if (args[i] == "--frames") {
            field = &frames;
        } else if (args[i] == "--write-asl") {
            field = &write_asl;
        } else if (args[i] == "--matcher") {
            field = &matcher;
        } else if (args[i] == "--max-landmarks") {
            field = &max_landmarks;
        } else if (args[i] == "--steps") {
            field = &steps;
        } else if (args[i] == "--ekf") {
            field = &ekf;
        } else if (args[i] == "--retire-after") {
            field = &retire_after;
        } else if (args[i] == "--recycle-after") {
            field = &recycle_after;
        }
        if (!field || !has) {
            std::fprintf(stderr, "ocellus-eval slam: unknown argument or missing value: %s\n", args[i].c_str());
            return kExitUsage;
        }
        *field = args[++i];
    }
    cv::setNumThreads(1);
    int ml = 0;
    if (!tools::parse_int(max_landmarks, 1, 4000, &ml)) {
        std::fprintf(stderr, "ocellus-eval slam: --max-landmarks wants 1..4000, not %s\n", max_landmarks.c_str());
        return kExitUsage;
    }
    if (ekf != "fej" && ekf != "standard") {
        std::fprintf(stderr, "ocellus-eval slam: --ekf wants fej or standard, not %s\n", ekf.c_str());
        return kExitUsage;
    }
    int retire = 0;
    if (!tools::parse_int(retire_after, 0, 1000, &retire)) {
        std::fprintf(stderr, "ocellus-eval slam: --retire-after wants 0..1000, not %s\n", retire_after.c_str());
        return kExitUsage;
    }
    int recycle = 0;
    if (!tools::parse_int(recycle_after, 0, 1000000, &recycle)) {
        std::fprintf(stderr, "ocellus-eval slam: --recycle-after wants 0..1000000, not %s\n", recycle_after.c_str());
        return kExitUsage;
    }
    const FilterOptions filter_options {ml, ekf == "fej", retire, recycle};
    if (!sim.empty() && input.empty()) {
        return run_sim(sim, frames, write_asl, {json, plot_path, steps}, filter_options);
    }
    if (!input.empty() && !gt.empty() && sim.empty()) {
        if (matcher != "census" && matcher != "sgbm") {
            std::fprintf(stderr, "ocellus-eval slam: --matcher wants census or sgbm\n");
            return kExitUsage;
        }
        return run_asl(input, gt, matcher, {json, plot_path, steps}, filter_options);
    }
    std::fprintf(stderr,
        "usage: ocellus-eval slam (--sim CONFIG|default [--frames features|image] [--write-asl DIR] | "
        "--input ASL_DIR --gt TUM [--matcher census|sgbm]) [--max-landmarks N] [--ekf fej|standard] "
        "[--retire-after N] [--recycle-after N] [--plot PNG] [--steps CSV] --json FILE\n");
    return kExitUsage;
}

} // namespace ocellus
