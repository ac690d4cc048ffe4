#pragma once
// The `agv` mode: stereo obstacle detection and navigation of Cucchiara, Perini and Pistoni on every
// stereo capture, with the wheel drives behind it.
//
//   frame thread: left/right views -> StereoMatcher (census + WTA/SGM, row range) -> AgvNavigator
//                 (floor, obstacles, time to collision every frame; landmarks on frame A, floor lines on
//                 frame B; odometry fused with the corrections) -> speed command -> WheelCommand Fifo
//   drive thread: WheelDrives (app/actuators): CANopen master, two CiA 402 wheel drives in profile
//                 velocity mode, safety supervisor with the e-stop
//
// Calibration comes from the recording or camera (sensor.yaml): focal length and principal point of
// cam0, the baseline from the cam0/cam1 T_BS translations, and, when cam0's T_BS places the camera
// above the vehicle frame (translation z > 0), its height and downward tilt; otherwise height and tilt
// come from agv.camera_height_m and agv.camera_tilt_deg.
//
// Odometry: a replay's odometry.csv (read at configure) gives the samples since the previous frame;
// a live camera uses the wheel drives' feedback. Determinism: in deterministic replay every result
// comes from the frame thread alone. The results record the command the mode decided (and the wheel
// speeds it asked for); drive feedback never reaches the navigator, and the scheduled simulated e-stop
// (agv.sim_estop_frame) takes effect at its frame. Only the `drives` part of the report (counters,
// states) depends on thread timing. Live, the e-stop level read by the drive thread also stops the
// vehicle in the results.

#include "actuators/wheel_drives.h"
#include "agv/navigator.h"
#include "runtime/pipeline.h"
#include "stereo/stereo_matcher.h"

#include <span>
#include <vector>

namespace ocellus {

struct AgvFrameResult {
    int64_t t_ns = 0;
    int64_t frame = 0;
    char kind = 'A'; // A: landmarks, B: lines
    int obstacles = 0;
    bool in_corridor = false;
    double distance_m = -1.0; // nearest in the corridor, -1 when none
    double ttc_s = -1.0; // -1 when infinite
    agv::SpeedCommand command = agv::SpeedCommand::Normal;
    bool estop = false;
    double v_cmd_mps = 0.0;
    WheelSpeeds wheels;
    agv::Pose2D pose;
    int landmarks = 0;
    bool line_found = false;
    bool position_corrected = false;
    bool yaw_corrected = false;
    int corrections_rejected = 0;
    int odometry_samples = 0;
    double valid_fraction = 0.0; // of the disparity map
};

// Parses agv.landmarks ("id:x,y,z,facing_deg[,floor]; ...") and agv.lines ("x1,y1,x2,y2; ...") into a
// map. False with the key and the entry at fault.
bool parse_agv_map(const std::string& landmarks, const std::string& lines, agv::AgvMap* map, std::string* why);

// The stereo matcher's settings for agv.* on `camera` (its mounting bounds the row-dependent disparity
// range): what the agv mode runs, and what `ocellus-eval agv-scene` scores.
StereoParams agv_stereo_params(const AgvConfig& agv, const agv::StereoCamera& camera);
// The detectors' and navigator's settings for agv.* on `camera` (no map): likewise shared by both.
agv::AgvParams agv_params(const AgvConfig& agv, const agv::StereoCamera& camera);

class AgvProcessor final : public ModeProcessor {
public:
    bool configure(
        const Config& config, const CameraInfo& camera, const ProcessorContext& context, std::string* why) override;
    void start() override;
    void process(int64_t frame_index, const Capture& capture) override;
    void stop() override;
    StageTimings stage_timings() const override;
    nlohmann::json results() const override;
    std::string status_text() const override;

    const std::vector<AgvFrameResult>& frames() const { return frames_; }
    // The last frame's result and obstacles (valid until the next process(), on the frame thread).
    const AgvFrameResult& last() const { return last_; }
    std::span<const agv::Obstacle> last_obstacles() const { return last_obstacles_; }
    std::span<const agv::LandmarkDetection> last_landmarks() const { return last_landmarks_; } // frame A
    const agv::FloorFit& last_floor() const { return last_floor_; }
    // The last frame's disparity (CV_16S, 1/16 px, -16 invalid) and the search range in pixels.
    const cv::Mat& disparity_q4() const { return matcher_.disparity_q4(); }
    int max_disparity_px() const { return config_.agv.max_disparity; }
    uint64_t frames_seen() const { return frames_seen_; }
    WheelDrives& drives() { return drives_; }
    const WheelDrives& drives() const { return drives_; }
    uint64_t digest() const; // FNV-1a over every per-frame result
    const agv::StereoCamera& camera() const { return params_.camera; }

private:
    Config config_;
    ProcessorContext context_;
    agv::AgvParams params_;
    StereoMatcher matcher_;
    agv::AgvNavigator navigator_;
    WheelDrives drives_;
    bool odometry_from_file_ = false;
    std::vector<OdometrySample> odometry_; // the recording's, or drive feedback of one frame
    std::size_t odometry_next_ = 0;
    LatencyRecorder stereo_ms_;
    LatencyRecorder navigate_a_ms_; // floor + obstacles + landmarks
    LatencyRecorder navigate_b_ms_; // floor + obstacles + lines
    std::vector<AgvFrameResult> frames_;
    std::size_t capacity_ = 0;
    uint64_t frames_seen_ = 0;
    uint64_t mono_frames_ = 0; // captures without a right view (skipped)
    uint64_t failed_frames_ = 0;
    uint64_t commands_refused_ = 0;
    uint64_t counts_[3] = {0, 0, 0}; // by SpeedCommand
    uint64_t estop_frames_ = 0;
    uint64_t position_corrections_ = 0;
    uint64_t yaw_corrections_ = 0;
    uint64_t corrections_rejected_ = 0;
    int64_t first_slow_frame_ = -1;
    int64_t first_stop_frame_ = -1;
    std::string last_error_;
    AgvFrameResult last_;
    std::span<const agv::Obstacle> last_obstacles_;
    std::span<const agv::LandmarkDetection> last_landmarks_;
    agv::FloorFit last_floor_;
};

} // namespace ocellus
