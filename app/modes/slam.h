#pragma once
// The `slam` mode: the stereo EKF SLAM of Herath, Kodagoda, Dissanayake (IROS 2006) on every stereo
// capture, driven by wheel odometry.
//
//   frame thread: left/right views -> DisparitySource (census SGM or OpenCV SGBM, slam.matcher) ->
//                 StereoFrontEnd (Shi-Tomasi + pyramidal KLT, disparity and 3x3 depth spread per feature)
//                 -> odometry since the previous frame -> StereoSlam predict + update (slam.method:
//                 odometry, slam3d_batch, slam3d, slam3d_loop) -> pose and covariance; then one occupancy
//                 grid ray per sampled image column, from the camera to the nearest obstacle its
//                 disparity shows (points between kGridMinHeightM and kGridMaxHeightM above the floor).
//   stop():       slam.output_dir/trajectory.tum (TUM: t x y z qx qy qz qw per frame), covariance.csv (the
//                 pose covariance per frame), landmarks.csv (the map with its standard deviations) and
//                 grid.pgm + grid.yaml (ROS map_server). An unwritable folder is refused at configure().
//
// Calibration comes from the recording (sensor.yaml): focal length and principal point of cam0, the
// camera mounting in the robot frame from cam0's T_BS (body = rear-axle centre, x forward, y left, z up),
// the baseline from the cam0/cam1 T_BS translations. The map frame is the start pose (the pose at the
// first frame is 0, 0, 0 with zero covariance), so the trajectory is relative to where the robot started.
//
// Odometry: a replay's odometry.csv (read at configure); each sample's (V, omega) holds until the next
// sample. A live camera (calibrated by camera.calibration) takes it from the wheel drives' velocity
// TPDOs, heard listen-only on can.interface (WheelOdometry: the robot's own controller drives the
// wheels). While either drive has been silent longer than canopen.heartbeat_timeout_ms the frames
// wait (counted as odometry_stale_frames, the reason in last_error and the log) and the pose holds;
// afterwards the filter's clock restarts at the first new sample, so no speed is held across a gap.
// Determinism: every result comes from the frame thread, the EKF's random choices use a fixed seed, so
// two replays give bit-identical results.

#include "actuators/wheel_odometry.h"
#include "core/types.h"
#include "runtime/pipeline.h"
#include "slam/front_end.h"
#include "slam/occupancy_grid.h"
#include "slam/stereo_slam.h"

#include <memory>
#include <string>
#include <vector>

namespace ocellus {

struct SlamFrameResult {
    int64_t t_ns = 0;
    int64_t frame = 0;
    slam::Vec3 pose = slam::Vec3::Zero(); // x_m, y_m, phi_rad in the map (start) frame
    slam::Mat3 P = slam::Mat3::Zero(); // pose covariance
    int features = 0;
    int rejected_noise = 0;
    int observed = 0;
    int used = 0;
    int initialised = 0;
    int landmarks = 0;
    int loop_closures = 0; // this frame
    int odometry_samples = 0; // consumed for this frame
    int grid_rays = 0;
};

class SlamProcessor final : public ModeProcessor {
public:
    bool configure(
        const Config& config, const CameraInfo& camera, const ProcessorContext& context, std::string* why) override;
    void start() override;
    void process(int64_t frame_index, const Capture& capture) override;
    void stop() override;
    StageTimings stage_timings() const override;
    // Before configure(): a live camera's wheel odometry is heard on `bus` instead of can.interface
    // (a simulated robot's bus, host tests). The bus must outlive the processor.
    void listen_on(can::CanBus* bus) { listen_bus_ = bus; }
    nlohmann::json results() const override;
    std::string status_text() const override;

    const std::vector<SlamFrameResult>& frames() const { return frames_; }
    const slam::StereoSlam& filter() const { return slam_; }
    const slam::OccupancyGrid& grid() const { return grid_; }
    // The newest frame's result (also when frames() is full) and its front-end features: frame thread
    // only, until the next process().
    const SlamFrameResult& last() const { return last_; }
    const std::vector<slam::StereoFeature>& features() const { return features_; }
    int loop_closures() const { return loop_closures_; }
    uint64_t digest() const; // FNV-1a over every per-frame result
    // The files written by stop() (empty when slam.output_dir is empty), and the error when one could not be.
    const std::vector<std::string>& outputs() const { return outputs_; }
    const std::string& output_error() const { return output_error_; }

private:
    void predict_to(int64_t t_ns, int* samples);
    bool take_live_odometry(int64_t t_ns); // false: the frame waits for odometry
    int integrate_grid(const cv::Mat& disparity_px);
    bool write_outputs(std::string* why);

    Config config_;
    slam::StereoSlamParams params_;
    std::unique_ptr<slam::DisparitySource> disparity_;
    slam::StereoFrontEnd front_end_;
    slam::StereoSlam slam_;
    slam::OccupancyGrid grid_;
    std::vector<OdometrySample> odometry_;
    std::size_t odometry_next_ = 0;
    OdometrySample last_odometry_ {};
    std::unique_ptr<WheelOdometry> live_odometry_; // a live camera's; null when replaying
    can::CanBus* listen_bus_ = nullptr;
    bool odometry_gap_ = false;
    uint64_t odometry_stale_frames_ = 0;
    uint64_t gap_start_frames_ = 0;
    int64_t t_filter_ns_ = 0; // the time the filter's pose is at
    bool started_ = false;
    cv::Mat disparity_px_;
    std::vector<slam::StereoFeature> features_;
    LatencyRecorder front_end_ms_;
    LatencyRecorder stereo_ms_;
    LatencyRecorder update_ms_;
    std::vector<SlamFrameResult> frames_;
    std::size_t capacity_ = 0;
    uint64_t frames_seen_ = 0;
    uint64_t mono_frames_ = 0;
    uint64_t failed_frames_ = 0;
    int loop_closures_ = 0;
    std::string last_error_;
    SlamFrameResult last_;
    std::vector<std::string> outputs_;
    std::string output_error_;
};

} // namespace ocellus
