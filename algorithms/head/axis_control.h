#pragma once
// Per-axis motion control of the head and its coordination (the "execute" level below the command
// protocol of Batista et al. section 2.3). AxisController runs one joint: homing (homing.h) at power-up,
// point-to-point moves on trapezoidal profiles (profile.h), velocity moves (jog, smooth pursuit) with a
// host-side acceleration limit, and a hold at the last set-point. For a drive that takes velocity
// commands the set-point is followed by the PID position loop (pid.h) with the profile velocity as
// feedforward; for a drive in profile-position mode the set-point itself is streamed as the drive's
// target. Soft limits: a move outside [min, max] is refused, and a velocity move brakes so that it stops
// at the limit (v <= sqrt(2 a d)). The feedback (read at the last SYNC) is extrapolated by its velocity
// over feedback_delay_s, which removes most of the overshoot the stale position would cause. Limit switches: an active
// switch stops any motion towards it (the axis holds and reports limit_hit) and allows motion away from it; a switch
// during homing in the search direction fails the homing. A drive fault or quick stop puts the axis into Fault until
// clear_fault(). HeadMotion owns one AxisController per present joint and plans synchronised multi-axis moves. Pure and
// single-threaded: the caller feeds one AxisFeedback per period and applies the AxisCommand.

#include "head/head_model.h"
#include "head/homing.h"
#include "head/pid.h"
#include "head/profile.h"

#include <array>
#include <cstdint>
#include <limits>
#include <span>
#include <string>

namespace ocellus::head {

enum class AxisMode : uint8_t { Unhomed, Homing, Hold, Profile, Velocity, Fault };
const char* to_string(AxisMode m);

enum class CommandResult : uint8_t { Ok, NotPresent, NotHomed, OutOfRange, Faulted, Invalid };
const char* to_string(CommandResult r);

struct AxisParams {
    JointSpec joint;
    PidGains pid; // output_limit is raised to the joint's maximum velocity when larger
    HomingParams homing; // home_position and direction are taken from the joint
    bool require_homing = true; // moves are refused until homed
    double feedback_delay_s = 0.0; // age of the feedback; position() is extrapolated over it
    // Where the axis goes on its own once homed, every time it is homed (a lens to its centred
    // position); NaN: it holds where homing left it.
    double park = std::numeric_limits<double>::quiet_NaN();
    bool valid(std::string* why) const;
};

struct AxisFeedback {
    int64_t t_ns = 0;
    double encoder = 0.0; // drive position, units
    double velocity = 0.0; // units/s
    bool home_switch = false;
    bool limit_positive = false;
    bool limit_negative = false;
    bool drive_homing_attained = false;
    bool drive_homing_error = false;
    bool drive_operational = true; // Operation Enabled (false: fault, quick stop, disabled)
};

struct AxisCommand {
    enum class Kind : uint8_t { None, Velocity, Position, StartDriveHoming } kind = Kind::None;
    double value = 0.0; // velocity (units/s) or drive position (units, encoder frame)
};

class AxisController {
public:
    bool configure(const AxisParams& params, std::string* why);

    CommandResult home(int64_t t_ns);
    CommandResult move_to(double target, int64_t t_ns, double duration_s = 0.0);
    CommandResult move_velocity(double velocity, int64_t t_ns);
    void stop(int64_t t_ns); // decelerate and hold
    void clear_fault(int64_t t_ns);
    void set_homed(double offset); // trust a known offset (tests, or a drive with absolute feedback)

    AxisCommand step(const AxisFeedback& in);

    AxisMode mode() const { return mode_; }
    bool homed() const { return homed_; }
    double position() const { return encoder_ + offset_; } // joint units, at the last step
    double velocity() const { return velocity_; }
    double setpoint() const { return setpoint_; }
    double offset() const { return offset_; }
    bool limit_hit() const { return limit_hit_; }
    bool settled(double window) const; // holding and within window of the set-point
    const Homing& homing() const { return homing_; }
    const AxisParams& params() const { return params_; }
    const TrapezoidProfile& profile() const { return profile_; }
    double min_move_duration_s(double target) const;

private:
    AxisCommand output_velocity(double v, double dt);
    double brake_to_limits(double v) const;

    AxisParams params_;
    Pid pid_;
    Homing homing_;
    TrapezoidProfile profile_;
    AxisMode mode_ = AxisMode::Unhomed;
    bool configured_ = false;
    bool homed_ = false;
    bool limit_hit_ = false;
    int64_t profile_start_ns_ = 0;
    int64_t last_ns_ = -1;
    double encoder_ = 0.0;
    double velocity_ = 0.0;
    double offset_ = 0.0;
    double setpoint_ = 0.0; // joint units
    double ff_velocity_ = 0.0; // commanded set-point velocity
    double want_velocity_ = 0.0; // Velocity mode target
    bool hold_primed_ = false;
};

struct HeadMotionParams {
    HeadModel model;
    PidGains pid;
    double homing_search_fraction = 0.25; // search speed as a fraction of the joint's maximum velocity
    double homing_latch_fraction = 0.02;
    bool require_homing = true;
    double feedback_delay_s = 0.0; // see AxisParams
    bool valid(std::string* why) const;
};

struct JointTarget {
    Axis axis = Axis::NeckPan;
    double position = 0.0;
};

class HeadMotion {
public:
    bool configure(const HeadMotionParams& params, std::string* why);
    CommandResult home_all(int64_t t_ns);
    // One synchronised move: every listed axis starts now and finishes together. Nothing moves when
    // one target is refused (*bad is that target's index).
    CommandResult move(std::span<const JointTarget> targets, int64_t t_ns, std::size_t* bad = nullptr);
    CommandResult move_velocity(Axis axis, double velocity, int64_t t_ns);
    void stop_all(int64_t t_ns);
    void clear_faults(int64_t t_ns);

    AxisController& axis(Axis a) { return axes_[index(a)]; }
    const AxisController& axis(Axis a) const { return axes_[index(a)]; }
    bool present(Axis a) const { return model_.joint(a).present; }
    bool all_homed() const;
    bool any_homing() const;
    bool any_fault() const;
    const HeadModel& model() const { return model_; }

private:
    HeadModel model_;
    std::array<AxisController, kAxisCount> axes_ {};
};

} // namespace ocellus::head
