#include "modes/slam.h"

#include "modes/mode_util.h"
#include "recording/asl.h"
#include "runtime/log.h"
#include "stereo/stereo_matcher.h"

#include <chrono>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <fstream>

namespace ocellus {

namespace {
constexpr std::size_t kLiveResultCapacity = 10000;
constexpr int kSgbmBlockPx = 5;
constexpr double kNsPerS = 1e9;
constexpr double kRadToDeg = 180.0 / 3.14159265358979323846;
// Occupancy grid from stereo depth: one ray every kGridColumnStepPx image columns, to the nearest point of
// the column between these heights above the floor (lower is floor, higher is ceiling or overhang).
constexpr int kGridColumnStepPx = 4;
constexpr double kGridMinHeightM = 0.15;
constexpr double kGridMaxHeightM = 2.0;
constexpr int kGridBorderPx = 8; // the matcher's border columns and rows carry no disparity worth using
// Start of the map: the robot is where the map frame says, with (nearly) no uncertainty.
constexpr double kStartSigmaXyM = 1e-3;
constexpr double kStartSigmaPhiRad = 1e-4;
// A step longer than this between odometry samples is a gap in the odometry, not motion.
constexpr double kMaxPredictStepS = 1.0;
constexpr std::size_t kLiveOdometryKeep = 4096; // used live samples kept before the vector is compacted

slam::SlamMethod method_of(const std::string& name)
{
    return name == "odometry"    ? slam::SlamMethod::Odometry
        : name == "slam3d_batch" ? slam::SlamMethod::Batch
                                 : slam::SlamMethod::Validated;
}

// Creates `dir` and checks that a file can be written in it.
bool check_output_dir(const std::string& dir, std::string* why)
{
    std::error_code ec;
    std::filesystem::create_directories(dir, ec);
    if (ec) {
        *why = "slam.output_dir: cannot create " + dir + ": " + ec.message();
        return false;
    }
    const std::string probe = dir + "/.ocellus-write-test";
    {
        std::ofstream f(probe);
        f << "ok\n";
        f.close();
        if (!f) {
            *why = "slam.output_dir: cannot write in " + dir;
            return false;
        }
    }
    std::filesystem::remove(probe, ec);
    return true;
}

bool write_file(const std::string& path, const std::string& text, std::string* why)
{
    std::ofstream f(path, std::ios::binary | std::ios::trunc);
    f << text;
    f.close();
    if (!f) {
        *why = "slam.output_dir: cannot write " + path;
        return false;
    }
    return true;
}
} // namespace

bool SlamProcessor::configure(
    const Config& config, const CameraInfo& camera, const ProcessorContext& context, std::string* why)
{
    config_ = config;
    if (camera.cameras < 2) {
        *why = "slam mode needs a stereo camera (a recording with cam0 and cam1); " + camera.name + " has one view";
        return false;
    }
    if (camera.format != PixelFormat::Grey8) {
        *why = std::string("slam mode needs grey frames; ") + camera.name + " delivers " +
            std::string(to_string(camera.format));
        return false;
    }
    const CameraCalibration& c0 = camera.calibration[0];
    const CameraCalibration& c1 = camera.calibration[1];
    if (!c0.known || !c1.known) {
        *why = "slam mode needs the calibration of both cameras (sensor.yaml of cam0 and cam1 in " + camera.name +
            ", or camera.calibration for a live camera)";
        return false;
    }
    odometry_.clear();
    live_odometry_.reset();
    if (config.camera.backend != "replay") {
        // A live camera: the wheel drives' velocity TPDOs, heard listen-only on can.interface.
        auto listener = std::make_unique<WheelOdometry>();
        const bool ok = listen_bus_ != nullptr ? listener->configure(*listen_bus_, wheel_odometry_options(config), why)
                                               : listener->configure(config, why);
        if (!ok) {
            *why = "slam mode on a live camera (camera.backend = \"" + config.camera.backend + "\"): " + *why;
            return false;
        }
        live_odometry_ = std::move(listener);
    } else {
        const std::string odometry_path = config.camera.input + "/odometry.csv";
        if (!std::filesystem::is_regular_file(odometry_path)) {
            *why = "slam mode needs wheel odometry: " + odometry_path + " is missing (camera.input)";
            return false;
        }
        std::string text;
        if (!asl::read_text_file(odometry_path, &text, why)) {
            return false;
        }
        asl::OdometryFile file = asl::parse_odometry(text, odometry_path);
        if (!file.problems.empty() && config.replay.on_error == "fail") {
            *why = file.problems.front().to_string();
            return false;
        }
        if (file.samples.empty()) {
            *why = "slam mode needs wheel odometry: " + odometry_path + " has no samples";
            return false;
        }
        odometry_ = std::move(file.samples);
    }

    // The camera model: cam0's intrinsics and mounting, the baseline between the two T_BS translations.
    slam::StereoCamera cam;
    cam.f_px = c0.fx;
    cam.cx_px = c0.cx;
    cam.cy_px = c0.cy;
    for (int r = 0; r < 3; ++r) {
        for (int c = 0; c < 3; ++c) {
            cam.R_robot_from_cam(r, c) = c0.T_BS[r * 4 + c];
        }
        cam.t_robot_cam_m(r) = c0.T_BS[r * 4 + 3];
    }
    cam.baseline_m = std::hypot(c1.T_BS[3] - c0.T_BS[3], c1.T_BS[7] - c0.T_BS[7], c1.T_BS[11] - c0.T_BS[11]);
    std::string reason;
    if (!cam.valid(&reason)) {
        *why = "slam mode: the calibration of " + camera.name + " (cam0/cam1 sensor.yaml T_BS): " + reason;
        return false;
    }

    params_ = slam::StereoSlamParams {};
    params_.camera = cam;
    params_.noise.sigma_u_px = config.slam.sigma_u_px;
    params_.noise.sigma_v_px = config.slam.sigma_v_px;
    params_.noise.sigma_d_px = config.slam.sigma_d_px;
    params_.ekf.max_landmarks = config.slam.max_landmarks;
    params_.ekf.sigma_v_mps = config.slam.odometry_sigma_v_mps;
    params_.ekf.sigma_omega_radps = config.slam.odometry_sigma_omega_radps;
    params_.ekf.validation_gate_sigma = config.slam.gate_sigma;
    params_.ekf.validation_conform_fraction = config.slam.accept_fraction;
    params_.ekf.first_estimate_jacobians = config.slam.first_estimate_jacobians;
    params_.method = method_of(config.slam.method);
    params_.max_depth_std_m = config.slam.depth_std_max_m;
    params_.max_depth_m = config.slam.max_depth_m;
    params_.init_frames = config.slam.init_frames;
    params_.loop.enabled = config.slam.method == "slam3d_loop";
    params_.loop.bound_m = config.slam.loop_bound_m;
    params_.loop.max_dissimilarity = config.slam.loop_max_dissimilarity;
    params_.loop.min_unseen_frames = config.slam.loop_min_unseen_frames;
    params_.retire_min_observations = config.slam.retire_after;
    params_.retire_rejected_fraction = config.slam.retire_rejected_fraction;
    params_.recycle_unseen_frames = config.slam.recycle_unseen_frames;
    if (!slam_.configure(params_, &reason)) {
        *why = "slam filter (slam.*): " + reason;
        return false;
    }

    if (config.slam.matcher == "sgbm") {
        disparity_ = slam::make_sgbm_disparity(config.slam.max_disparity, kSgbmBlockPx);
    } else {
        StereoParams sp;
        sp.num_disparities = config.slam.max_disparity;
        disparity_ = slam::make_census_disparity(sp, camera.width, camera.height, &reason);
    }
    if (!disparity_) {
        *why = "slam.matcher = \"" + config.slam.matcher + "\": " + reason;
        return false;
    }
    slam::FrontEndParams fp;
    fp.features = config.slam.features;
    fp.f_px = cam.f_px;
    fp.baseline_m = cam.baseline_m;
    fp.max_depth_std_m = params_.max_depth_std_m;
    if (!front_end_.configure(fp, camera.width, camera.height, &reason)) {
        *why = "slam front end (slam.features): " + reason;
        return false;
    }
    features_.reserve(static_cast<std::size_t>(fp.features));

    slam::OccupancyGridParams gp;
    gp.resolution_m = config.slam.grid_resolution_m;
    gp.size_x_m = config.slam.grid_size_m;
    gp.size_y_m = config.slam.grid_size_m;
    gp.origin_x_m = -0.5 * config.slam.grid_size_m;
    gp.origin_y_m = -0.5 * config.slam.grid_size_m;
    if (!grid_.configure(gp, &reason)) {
        *why = "slam.grid_resolution_m/slam.grid_size_m: " + reason;
        return false;
    }

    if (!config.slam.output_dir.empty() && !check_output_dir(config.slam.output_dir, why)) {
        return false;
    }
    capacity_ = context.expected_frames > 0 ? static_cast<std::size_t>(context.expected_frames) : kLiveResultCapacity;
    frames_.clear();
    frames_.reserve(capacity_);
    return true;
}

void SlamProcessor::start()
{
    slam_.reset(slam::Vec3::Zero(),
        slam::Vec3(
            kStartSigmaXyM * kStartSigmaXyM, kStartSigmaXyM * kStartSigmaXyM, kStartSigmaPhiRad * kStartSigmaPhiRad)
            .asDiagonal());
    front_end_.reset();
    grid_.clear();
    if (live_odometry_) {
        odometry_.clear();
    }
    odometry_next_ = 0;
    odometry_gap_ = false;
    odometry_stale_frames_ = 0;
    gap_start_frames_ = 0;
    last_odometry_ = OdometrySample {};
    started_ = false;
}

void SlamProcessor::predict_to(int64_t t_ns, int* samples)
{
    if (!started_) {
        // The first frame: the filter starts here; samples up to now only give the current (V, omega).
        started_ = true;
        t_filter_ns_ = t_ns;
        while (odometry_next_ < odometry_.size() && odometry_[odometry_next_].t_ns <= t_ns) {
            last_odometry_ = odometry_[odometry_next_++];
            ++*samples;
        }
        return;
    }
    auto step = [&](int64_t t_to) {
        const double dt_s = static_cast<double>(t_to - t_filter_ns_) / kNsPerS;
        if (dt_s > 0.0 && dt_s <= kMaxPredictStepS) {
            slam_.predict(last_odometry_.v_mps, last_odometry_.omega_radps, dt_s);
        }
        t_filter_ns_ = std::max(t_filter_ns_, t_to);
    };
    while (odometry_next_ < odometry_.size() && odometry_[odometry_next_].t_ns <= t_ns) {
        step(odometry_[odometry_next_].t_ns);
        last_odometry_ = odometry_[odometry_next_++];
        ++*samples;
    }
    step(t_ns);
}

bool SlamProcessor::take_live_odometry(int64_t t_ns)
{
    // The samples the filter has used go; a live run keeps only what is still ahead of it.
    if (odometry_next_ > kLiveOdometryKeep) {
        odometry_.erase(odometry_.begin(), odometry_.begin() + static_cast<std::ptrdiff_t>(odometry_next_));
        odometry_next_ = 0;
    }
    if (live_odometry_->poll(&odometry_) < 0) {
        ++odometry_stale_frames_;
        last_error_ = "wheel odometry: " + live_odometry_->last_error();
        return false;
    }
    const std::string stale = live_odometry_->staleness(t_ns);
    if (stale.empty()) {
        if (odometry_gap_) {
            // Back after a gap: the filter restarts its clock at the first sample after it, so the
            // speed from before the gap is not held across it.
            odometry_gap_ = false;
            while (odometry_next_ < odometry_.size() && odometry_[odometry_next_].t_ns <= t_ns) {
                last_odometry_ = odometry_[odometry_next_++];
                t_filter_ns_ = std::max(t_filter_ns_, last_odometry_.t_ns);
            }
            OCELLUS_LOG_INFO("slam: wheel odometry is back after %llu frames without it",
                static_cast<unsigned long long>(odometry_stale_frames_ - gap_start_frames_));
        }
        return true;
    }
    if (!odometry_gap_) {
        OCELLUS_LOG_WARNING("slam: %s; frames wait for it (the pose holds)", stale.c_str());
        gap_start_frames_ = odometry_stale_frames_;
    }
    odometry_gap_ = true;
    ++odometry_stale_frames_;
    last_error_ = "wheel odometry: " + stale;
    return false;
}

int SlamProcessor::integrate_grid(const cv::Mat& disparity_px)
{
    const slam::StereoCamera& cam = params_.camera;
    const slam::Vec3 pose = slam_.ekf().pose();
    const double c = std::cos(pose.z());
    const double s = std::sin(pose.z());
    auto to_world = [&](const slam::Vec3& p_robot, double* x, double* y) {
        *x = pose.x() + c * p_robot.x() - s * p_robot.y();
        *y = pose.y() + s * p_robot.x() + c * p_robot.y();
    };
    double cam_x = 0;
    double cam_y = 0;
    to_world(cam.t_robot_cam_m, &cam_x, &cam_y);
    const double fb = cam.f_px * cam.baseline_m;
    const double min_d = std::max(params_.min_disparity_px, fb / params_.max_depth_m);
    int rays = 0;
    for (int u = kGridBorderPx; u < disparity_px.cols - kGridBorderPx; u += kGridColumnStepPx) {
        double best_range2 = -1;
        slam::Vec3 best = slam::Vec3::Zero();
        for (int v = kGridBorderPx; v < disparity_px.rows - kGridBorderPx; ++v) {
            const float d = disparity_px.at<float>(v, u);
            if (!(d >= min_d)) {
                continue;
            }
            const slam::Vec3 p_robot = cam.R_robot_from_cam * slam::point_from_uvd(cam, u, v, d) + cam.t_robot_cam_m;
            if (p_robot.z() < kGridMinHeightM || p_robot.z() > kGridMaxHeightM) {
                continue;
            }
            const double range2 = (p_robot.head<2>() - cam.t_robot_cam_m.head<2>()).squaredNorm();
            if (best_range2 < 0 || range2 < best_range2) {
                best_range2 = range2;
                best = p_robot;
            }
        }
        if (best_range2 < 0) {
            continue;
        }
        double x = 0;
        double y = 0;
        to_world(best, &x, &y);
        grid_.integrate_ray(cam_x, cam_y, x, y, true);
        ++rays;
    }
    return rays;
}

void SlamProcessor::process(int64_t frame_index, const Capture& capture)
{
    ++frames_seen_;
    if (capture.cameras < 2) {
        ++mono_frames_;
        return;
    }
    if (live_odometry_ && !take_live_odometry(capture.t_ns)) {
        return;
    }
    const cv::Mat left = capture.frames[0].view().mat();
    const cv::Mat right = capture.frames[1].view().mat();
    auto t0 = std::chrono::steady_clock::now();
    if (!disparity_->compute(left, right, &disparity_px_, &last_error_)) {
        ++failed_frames_;
        return;
    }
    stereo_ms_.record(ms_since(t0));
    t0 = std::chrono::steady_clock::now();
    if (!front_end_.process(left, disparity_px_, &features_, &last_error_)) {
        ++failed_frames_;
        return;
    }
    front_end_ms_.record(ms_since(t0));

    SlamFrameResult r;
    r.t_ns = capture.t_ns;
    r.frame = frame_index;
    predict_to(capture.t_ns, &r.odometry_samples);
    t0 = std::chrono::steady_clock::now();
    slam::MatWindows windows(left);
    const slam::SlamStepStats& st = slam_.update(features_.data(), static_cast<int>(features_.size()), &windows);
    update_ms_.record(ms_since(t0));
    r.pose = slam_.ekf().pose();
    r.P = slam_.ekf().pose_covariance();
    r.features = st.features;
    r.rejected_noise = st.rejected_noise;
    r.observed = st.observed;
    r.used = st.used;
    r.initialised = st.initialised;
    r.landmarks = slam_.ekf().num_landmarks();
    r.loop_closures = st.loop_closures;
    r.grid_rays = integrate_grid(disparity_px_);
    loop_closures_ += st.loop_closures;
    last_ = r;
    if (frames_.size() < capacity_) {
        frames_.push_back(r);
    }
}

bool SlamProcessor::write_outputs(std::string* why)
{
    const std::string& dir = config_.slam.output_dir;
    std::string tum = "# timestamp[s] tx ty tz qx qy qz qw: robot pose (rear-axle centre) in the start frame\n";
    std::string cov =
        "#timestamp [ns],P_xx [m^2],P_xy [m^2],P_xphi [m rad],P_yy [m^2],P_yphi [m rad],P_phiphi [rad^2]\n";
    char line[256];
    for (const SlamFrameResult& r : frames_) {
        (void)std::snprintf(line, sizeof line, "%.9f %.6f %.6f 0 0 0 %.9f %.9f\n",
            static_cast<double>(r.t_ns) / kNsPerS, r.pose.x(), r.pose.y(), std::sin(r.pose.z() / 2),
            std::cos(r.pose.z() / 2));
        tum += line;
        (void)std::snprintf(line, sizeof line, "%lld,%.9g,%.9g,%.9g,%.9g,%.9g,%.9g\n", static_cast<long long>(r.t_ns),
            r.P(0, 0), r.P(0, 1), r.P(0, 2), r.P(1, 1), r.P(1, 2), r.P(2, 2));
        cov += line;
    }
    std::string map = "#id,x [m],y [m],z [m],sigma_x [m],sigma_y [m],sigma_z [m],last_seen_frame\n";
    const slam::EkfSlam& ekf = slam_.ekf();
    for (int i = 0; i < ekf.num_landmarks(); ++i) {
        const slam::Vec3 l = ekf.landmark(i);
        const slam::Mat3 P = ekf.landmark_covariance(i);
        (void)std::snprintf(line, sizeof line, "%d,%.6f,%.6f,%.6f,%.6f,%.6f,%.6f,%lld\n", i, l.x(), l.y(), l.z(),
            std::sqrt(P(0, 0)), std::sqrt(P(1, 1)), std::sqrt(P(2, 2)),
            static_cast<long long>(slam_.last_seen()[static_cast<std::size_t>(i)]));
        map += line;
    }
    const std::pair<std::string, std::string> files[] = {{"trajectory.tum", tum}, {"covariance.csv", cov},
        {"landmarks.csv", map}, {"grid.pgm", grid_.pgm()}, {"grid.yaml", grid_.yaml("grid.pgm")}};
    for (const auto& [name, text] : files) {
        std::string path = dir;
        path += '/';
        path += name;
        if (!write_file(path, text, why)) {
            return false;
        }
        outputs_.push_back(path);
    }
    return true;
}

void SlamProcessor::stop()
{
    outputs_.clear();
    output_error_.clear();
    if (config_.slam.output_dir.empty()) {
        return;
    }
    std::error_code ec;
    std::filesystem::create_directories(config_.slam.output_dir, ec);
    if (!write_outputs(&output_error_)) {
        OCELLUS_LOG_ERROR("%s", output_error_.c_str());
        return;
    }
    OCELLUS_LOG_INFO("slam: trajectory, landmarks and occupancy grid written to %s", config_.slam.output_dir.c_str());
}

StageTimings SlamProcessor::stage_timings() const
{
    return {{"stereo", &stereo_ms_}, {"front_end", &front_end_ms_}, {"update", &update_ms_}};
}

uint64_t SlamProcessor::digest() const
{
    uint64_t h = kFnvOffset;
    for (const SlamFrameResult& r : frames_) {
        const double values[] = {r.pose.x(), r.pose.y(), r.pose.z(), r.P(0, 0), r.P(1, 1), r.P(2, 2)};
        const int ints[] = {r.features, r.rejected_noise, r.observed, r.used, r.initialised, r.landmarks,
            r.loop_closures, r.odometry_samples, r.grid_rays};
        fnv1a(&h, &r.t_ns, sizeof r.t_ns);
        fnv1a(&h, values, sizeof values);
        fnv1a(&h, ints, sizeof ints);
    }
    return h;
}

nlohmann::json SlamProcessor::results() const
{
    nlohmann::json frames = nlohmann::json::array();
    for (const SlamFrameResult& r : frames_) {
        frames.push_back({{"t_ns", r.t_ns}, {"frame", r.frame}, {"pose", {r.pose.x(), r.pose.y(), r.pose.z()}},
            {"covariance_diag", {r.P(0, 0), r.P(1, 1), r.P(2, 2)}}, {"features", r.features},
            {"rejected_noise", r.rejected_noise}, {"observed", r.observed}, {"used", r.used},
            {"initialised", r.initialised}, {"landmarks", r.landmarks}, {"loop_closures", r.loop_closures},
            {"odometry_samples", r.odometry_samples}, {"grid_rays", r.grid_rays}});
    }
    char digest_text[17];
    std::snprintf(digest_text, sizeof digest_text, "%016llx", static_cast<unsigned long long>(digest()));
    const slam::StereoCamera& cam = params_.camera;
    const nlohmann::json totals = {{"frames_seen", frames_seen_}, {"frames_kept", frames_.size()},
        {"mono_frames", mono_frames_}, {"failed_frames", failed_frames_}, {"landmarks", slam_.ekf().num_landmarks()},
        {"loop_closures", loop_closures_}, {"grid_occupied_cells", grid_.occupied_cells()},
        {"grid_free_cells", grid_.free_cells()}, {"odometry_stale_frames", odometry_stale_frames_},
        {"retired_landmarks", slam_.retired_landmarks()}, {"recycled_landmarks", slam_.recycled_landmarks()}};
    return {{"camera",
                {{"f_px", cam.f_px}, {"cx_px", cam.cx_px}, {"cy_px", cam.cy_px}, {"baseline_m", cam.baseline_m},
                    {"t_robot_cam_m", {cam.t_robot_cam_m.x(), cam.t_robot_cam_m.y(), cam.t_robot_cam_m.z()}}}},
        {"method", config_.slam.method}, {"matcher", disparity_ ? disparity_->name() : ""},
        {"pose", {last_.pose.x(), last_.pose.y(), last_.pose.z()}},
        {"covariance_diag", {last_.P(0, 0), last_.P(1, 1), last_.P(2, 2)}}, {"totals", totals}, {"digest", digest_text},
        {"frames", frames}, {"outputs", outputs_}, {"output_error", output_error_}, {"last_error", last_error_},
        {"wheel_odometry", live_odometry_ ? live_odometry_->report() : nlohmann::json(nullptr)}};
}

std::string SlamProcessor::status_text() const
{
    char text[256];
    std::snprintf(text, sizeof text, "%s: x %.2f m, y %.2f m, heading %.0f deg (sigma %.2f m), %d landmarks, %d loops",
        config_.slam.method.c_str(), last_.pose.x(), last_.pose.y(), last_.pose.z() * kRadToDeg,
        std::sqrt(std::max(0.0, last_.P(0, 0) + last_.P(1, 1))), last_.landmarks, loop_closures_);
    if (odometry_gap_) {
        return std::string(text) + "; waiting for wheel odometry (" + last_error_ + ")";
    }
    return text;
}

} // namespace ocellus
