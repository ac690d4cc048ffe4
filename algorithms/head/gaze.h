#pragma once
// Gaze control of the head (beyond Batista et al., who give the mechanics and leave gaze to the
// application): smooth pursuit of an image target with saccades for large errors, vergence from stereo
// disparity, and compensation of the capture-to-command latency.
//
// Each frame gives the target's pixel in the dominant (left) camera, captured at t_capture_ns, and the
// neck pan and tilt read from the encoders at that time. The target's direction is then
// pan - atan((u - cx) / fx) and tilt + atan((cy - v) / fy) (pan and tilt turn left and up, as in
// kinematics.h; the image's u runs to the right and v down), with u the cyclopean column u_left - d / 2
// when the disparity d is known. An alpha-beta filter per direction keeps the angle and its rate; the command is
// decided for the time it takes effect, now + command_latency_s, so the direction is predicted by its rate over (now -
// t_capture) + command_latency_s. When the predicted error to the current joint position exceeds saccade_threshold_rad,
// the command is a saccade (a synchronised point-to-point move of pan and tilt to the predicted direction, plus the
// distance the target covers during the move); otherwise smooth pursuit: velocity = rate + pursuit_gain * error. No new
// saccade for saccade_refractory_s after one (the move has to land). Vergence: with the cameras verged on
// the target its disparity is zero; a disparity d px means the vergence (right pan - left pan) should
// grow by atan(d / fx) (converging when the left image point lies right of the right one). That wanted
// vergence gets its own alpha-beta filter, and the command is its rate plus vergence_gain times the
// predicted error, split equally between the eyes, so a target moving in depth is followed without lag. Missing the
// target for lost_frames frames stops the pursuit. Limits: the direction model ignores the offset of the cameras from
// the pan and tilt axes (right for targets far compared with the 8 cm / 14 cm offsets); a constant-velocity target
// model.

#include <cmath>
#include <cstdint>
#include <string>

namespace ocellus::head {

struct GazeParams {
    double fx_px = 500.0, fy_px = 500.0, cx_px = 320.0, cy_px = 240.0; // dominant camera
    double saccade_threshold_rad = 0.08;
    double saccade_refractory_s = 0.15;
    double pursuit_gain = 10.0; // 1/s
    double max_velocity_radps = 3.0;
    double alpha = 0.7; // alpha-beta filter gains (near critical damping: beta = alpha^2 / (2 - alpha))
    double beta = 0.35;
    double command_latency_s = 0.01; // command to motion (one SYNC period, the drive's response)
    double vergence_gain = 3.0; // 1/s
    int lost_frames = 5;
    bool compensate_latency = true;
    bool valid(std::string* why) const;
};

struct GazeObservation {
    int64_t t_capture_ns = 0;
    bool target_valid = false;
    double u_px = 0.0, v_px = 0.0; // target in the dominant camera
    double disparity_px = NAN; // u_left - u_right, NaN when unknown
    double pan_rad = 0.0; // neck pan and tilt at capture (encoders)
    double tilt_rad = 0.0;
    double vergence_rad = 0.0; // right_pan - left_pan at capture (encoders)
};

struct GazeCommand {
    enum class Kind : uint8_t { None, Hold, Pursuit, Saccade } kind = Kind::None;
    double pan = 0.0, tilt = 0.0; // Saccade: targets (rad); Pursuit: velocities (rad/s)
    bool vergence = false;
    double left_pan_velocity = 0.0, right_pan_velocity = 0.0; // rad/s
    double predicted_pan = 0.0, predicted_tilt = 0.0; // the direction the command aims at
};

struct GazeCounters {
    uint64_t frames = 0;
    uint64_t saccades = 0;
    uint64_t pursuit = 0;
    uint64_t lost = 0;
};

class GazeController {
public:
    bool configure(const GazeParams& params, std::string* why);
    void reset();
    // New pinhole intrinsics (a zoom or focus move); false and unchanged when fx or fy is not positive.
    bool set_intrinsics(double fx_px, double fy_px, double cx_px, double cy_px);
    // now_pan/now_tilt: the joints at the time of the call (now_ns).
    GazeCommand update(const GazeObservation& obs, int64_t now_ns, double now_pan, double now_tilt);
    const GazeCounters& counters() const { return counters_; }
    double pan_rate() const { return pan_.rate; }
    double tilt_rate() const { return tilt_.rate; }

private:
    struct AlphaBeta {
        bool primed = false;
        double angle = 0.0;
        double rate = 0.0;
        void update(double measured, double dt_s, double alpha, double beta);
    };
    GazeParams params_;
    AlphaBeta pan_, tilt_, vergence_;
    double vergence_velocity_ = 0.0; // last commanded, rad/s
    int64_t last_capture_ns_ = -1;
    int64_t last_saccade_ns_ = -1;
    int missed_ = 0;
    GazeCounters counters_;
};

} // namespace ocellus::head
