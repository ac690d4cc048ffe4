#pragma once
// The `head` mode: the active vision head of Batista et al. tracking a target.
//
//   frame thread: capture -> the target (head.target: TemplateTracker, the patch at the image centre
//                 of the first frame; or the sar mode's planar tracker, the centre of the object's
//                 outline; or the mot mode's multi-target tracker, the centre of one track's box) ->
//                 GazeController (saccade or smooth pursuit, latency compensated) ->
//                 HeadMotion (synchronised profiles, PID on velocity drives) -> HeadDrives (CiA 402
//                 drives on CAN, safety supervisor, e-stop)
//
// Who steps the drives (HeadRunner, actuators/head_runner.h): on simulated drives (can.backend =
// "sim", one SimulatedDrive per joint on the virtual bus, joints powering up 5 % of their range away
// from home) the frame thread steps them in the head's own time, 1 ms at a time up to each capture's
// timestamp, so a replay is deterministic. On real drives (can.backend = "socketcan", the joints' node
// ids on can.interface) the runner's thread steps them every millisecond on CLOCK_MONOTONIC, and the
// frame thread decides its commands between two steps. Either way every command is decided on the
// frame thread. The head homes at start (head.home_at_start) before the first frame is processed. An
// e-stop (gpio.estop_line, or head.sim_estop_frame in simulation) or a drive fault quick-stops every
// drive; gaze commands are refused from then on. When the mode stops, real drives are quick-stopped.
//
// Which way the camera looks: on a live camera the camera sits on the head, so the target's direction
// is the encoder pan/tilt at capture plus its image offset. A replayed recording was taken by a camera
// that did not move with this head, so its frames are treated as a fixed camera looking along the
// head's zero pose: the direction is the image offset alone, and the head turns towards it.
// The UDP command server (head.bind_address:head.udp_port) is served between frames when the replay is
// not deterministic (outside commands would make results depend on timing). With head.lens_model the
// camera model follows the motorised lens: the zoom/focus look-up table (calib/zoom_focus_model.h) is
// read at the left zoom and focus joints' positions before each frame's gaze update.

#include "actuators/gpio_estop.h"
#include "actuators/head_drives.h"
#include "actuators/head_runner.h"
#include "calib/zoom_focus_model.h"
#include "can/can_bus.h"
#include "head/gaze.h"
#include "head/head_server.h"
#include "head/head_switches.h"
#include "head/template_tracker.h"
#include "modes/mot.h"
#include "modes/sar.h"
#include "runtime/pipeline.h"

#include <opencv2/core/mat.hpp>

#include <array>
#include <chrono>
#include <memory>
#include <mutex>
#include <span>
#include <string>
#include <vector>

namespace ocellus {

// The head's drives as the config describes them (head.joints over the ISR table, canopen timing,
// simulated drives); used by the head mode and by `ocellus calibrate rotation`.
bool head_drives_options(const Config& config, HeadDrivesOptions* out, std::string* why);
// With head.switch_inputs = "gpio", opens the switch lines of `model` (gpio.backend, gpio.chip);
// otherwise leaves *out unconfigured (and refuses head.limit_lines, which only GPIO reads).
bool open_head_switches(const Config& config, const head::HeadModel& model, HeadSwitches* out, std::string* why);

// What the head runs on, as the config describes it: the drives of `options` (simulated, or on the
// SocketCAN bus can.interface), the switch inputs, the e-stop (gpio.estop_line, else a simulated one),
// and the runner that steps them: the owner's clock on simulated drives, a real-time thread on real ones
// (started here, so homing can follow).
class HeadHardware {
public:
    bool configure(const Config& config, const HeadDrivesOptions& options, std::string* why);
    HeadRunner& runner() { return runner_; }
    const HeadRunner& runner() const { return runner_; }
    HeadSwitches& switches() { return switches_; }
    // Simulation: an e-stop press (the simulated input, or an edge on a simulated GPIO line).
    void press_estop(int64_t t_ns);
    // Waits (stepped: steps) until every joint is homed. False with the reason when homing fails or
    // takes longer than limit_ns.
    // Homing, then each present lens (left_oca, right_oca) moves on its own to the position at which its
    // centre of projection is on the eye's rotation centre (head.left_oca_mm, head.right_oca_mm): this
    // waits until it has settled there.
    bool home(int64_t limit_ns, std::string* why);
    // Moves the joints to the targets (one synchronised move) and waits (stepped: steps) until each has
    // stayed within two encoder counts of its set-point for 50 ms; the positions then in *q_out. False
    // with the reason when the head refuses the move, stops (e-stop or a fault) or has not settled within
    // twice the move's profile time plus 10 s.
    bool move_and_settle(std::span<const head::JointTarget> targets, head::JointVector* q_out, std::string* why);
    // The waiting half of move_and_settle(), for joints already on their way to the targets.
    bool settle(std::span<const head::JointTarget> targets, head::JointVector* q_out, std::string* why);
    bool on_bus() const { return bus_ != nullptr; }
    const head::HeadModel& model() const { return model_; }

private:
    head::HeadModel model_;
    std::unique_ptr<can::CanBus> bus_;
    std::unique_ptr<GpioLines> estop_lines_;
    std::unique_ptr<GpioEstop> estop_;
    HeadSwitches switches_;
    HeadRunner runner_; // last: stopped and destroyed before what it steps
};

// The drives' state for other threads, latched by the frame thread after each frame.
struct HeadDriveState {
    head::JointVector joints {};
    bool homed = false;
    bool tripped = false; // supervisor trip or an axis in fault
};

struct HeadFrameResult {
    int64_t t_ns = 0;
    int64_t frame = 0;
    bool found = false;
    double u_px = 0.0, v_px = 0.0;
    double score = 0.0;
    head::GazeCommand::Kind command = head::GazeCommand::Kind::None;
    double target_pan_rad = 0.0, target_tilt_rad = 0.0; // predicted direction of the target
    double pan_rad = 0.0, tilt_rad = 0.0; // joints (encoders) at the frame
    bool tripped = false;
    int refused = 0; // motion commands the axes refused on this frame
};

class HeadProcessor final : public ModeProcessor {
public:
    bool configure(
        const Config& config, const CameraInfo& camera, const ProcessorContext& context, std::string* why) override;
    void start() override;
    void process(int64_t frame_index, const Capture& capture) override;
    void stop() override;
    StageTimings stage_timings() const override;
    nlohmann::json results() const override;
    std::string status_text() const override;

    const std::vector<HeadFrameResult>& frames() const { return frames_; }
    uint64_t digest() const;
    // The drives themselves: for tests on simulated drives, where nothing else steps them.
    HeadDrives& drives() { return hw_.runner().drives(); }
    HeadSwitches& switches() { return hw_.switches(); }
    const HeadRunner& runner() const { return hw_.runner(); }
    int64_t head_time_ns() const { return hw_.runner().now_ns(); }
    const head::HeadModel& model() const { return model_; }
    HeadDriveState drive_state() const;
    // The tracking camera's pinhole intrinsics now: with head.lens_model, the zoom/focus look-up table at
    // the left zoom and focus joints' positions (refreshed every frame); else fixed.
    const head::GazeParams& camera_model() const { return gaze_params_; }
    void refresh_camera_model();
    bool camera_on_head() const { return camera_on_head_; }
    const HeadFrameResult& last() const { return last_; }
    // Operator commands from another thread (the HTTP surface): queued here and executed on the frame
    // thread before the next frame's gaze update, as a UDP request would be. -EBUSY when the queue is
    // full. last_operator_reply() is the reply of the last one executed.
    int post_request(const head::Request& request);
    std::string last_operator_reply() const;

private:
    void advance_to(int64_t head_ns);
    void refresh_camera_model(const head::HeadMotion& m);
    void latch_state(const HeadDrives& d);
    // The gaze decision and the commands of one frame, between two steps of the drives.
    void decide(const head::TrackResult& tr, int64_t t_capture, std::chrono::steady_clock::time_point t0,
        HeadDrives& drives, int64_t head_now, HeadFrameResult* r);
    // The target in this frame from head.target's tracker; false when the frame cannot be tracked.
    bool find_target(int64_t frame_index, const Capture& capture, head::TrackResult* out);

    Config config_;
    ProcessorContext context_;
    head::GazeParams gaze_params_;
    head::GazeController gaze_;
    head::TemplateTracker tracker_;
    std::unique_ptr<SarProcessor> sar_; // head.target = "sar"
    std::unique_ptr<MotProcessor> mot_; // head.target = "mot"
    int mot_locked_id_ = 0; // the track followed (0: none yet)
    head::HeadModel model_;
    HeadHardware hw_;
    mutable std::mutex state_mutex_;
    HeadDriveState state_;
    static constexpr std::size_t kOperatorQueue = 8;
    mutable std::mutex operator_mutex_;
    std::array<head::Request, kOperatorQueue> operator_queue_ {};
    std::size_t operator_pending_ = 0;
    std::array<char, 128> operator_reply_ {};
    calib::ZoomFocusLut lens_lut_;
    bool lens_lut_on_ = false;
    HeadServer server_;
    bool camera_on_head_ = false;
    cv::Mat grey_;
    int64_t first_capture_ns_ = -1;
    int64_t capture_offset_ns_ = 0; // head time = capture time + offset
    double homing_s_ = -1.0;
    bool homing_failed_ = false;
    LatencyRecorder track_ms_;
    LatencyRecorder control_ms_;
    std::vector<HeadFrameResult> frames_;
    std::size_t capacity_ = 0;
    uint64_t frames_seen_ = 0;
    uint64_t lost_frames_ = 0;
    uint64_t saccades_ = 0;
    uint64_t pursuit_ = 0;
    uint64_t refused_ = 0;
    uint64_t lens_rejects_ = 0; // look-ups that gave no usable intrinsics (kept the previous ones)
    double error_sum2_ = 0.0; // squared angle between target direction and head, frames in pursuit
    uint64_t error_n_ = 0;
    std::string last_error_;
    HeadFrameResult last_;
};

} // namespace ocellus
