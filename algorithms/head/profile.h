#pragma once
// Point-to-point motion profiles: a trapezoidal velocity profile (accelerate at a_max, cruise at
// v_max, decelerate at a_max), which becomes triangular when the distance is too short to reach v_max
// (peak velocity sqrt(d a_max)). A move starts and ends at rest. For a multi-axis move, plan_synchronised
// gives every axis the duration of the slowest one: each other axis keeps its acceleration and gets
// the lower cruise velocity v = (a T - sqrt(a^2 T^2 - 4 a d)) / 2 that covers its distance d in exactly
// T, so all axes start and finish together (the straight-line-in-joint-space behaviour the paper's
// per-axis controllers need for coordinated saccades). Limits: no jerk limit (S-curves), no moves that
// start from a non-zero velocity (a new move during a move is planned from rest at the current
// set-point; the pursuit controller uses velocity commands instead).

#include <cstddef>
#include <span>

namespace ocellus::head {

struct ProfileSample {
    double position = 0.0;
    double velocity = 0.0;
    double acceleration = 0.0;
};

class TrapezoidProfile {
public:
    // Minimum-time plan from `from` to `to`. False (and a zero-length profile at `from`) when v_max or
    // a_max is not positive or a value is not finite.
    bool plan(double from, double to, double v_max, double a_max);
    // The same distance in exactly duration_s (>= the minimum time; a shorter duration is raised to it).
    bool plan_duration(double from, double to, double v_max, double a_max, double duration_s);

    ProfileSample sample(double t_s) const; // t from the start of the move; clamped to [0, duration]
    double duration_s() const { return t_accel_s_ * 2.0 + t_cruise_s_; }
    double accel_time_s() const { return t_accel_s_; }
    double cruise_time_s() const { return t_cruise_s_; }
    double peak_velocity() const { return v_peak_; } // signed
    bool triangular() const { return t_cruise_s_ <= 0.0 && t_accel_s_ > 0.0; }
    double from() const { return from_; }
    double to() const { return to_; }

    // Minimum duration of a rest-to-rest move over distance d.
    static double min_duration_s(double distance, double v_max, double a_max);

private:
    double from_ = 0.0;
    double to_ = 0.0;
    double a_ = 0.0; // signed
    double v_peak_ = 0.0; // signed
    double t_accel_s_ = 0.0;
    double t_cruise_s_ = 0.0;
};

struct AxisMove {
    double from = 0.0;
    double to = 0.0;
    double v_max = 0.0;
    double a_max = 0.0;
};

// Plans every move with the slowest one's duration; returns that duration (0 when nothing moves, -1
// when a move is invalid). out.size() must equal moves.size().
double plan_synchronised(std::span<const AxisMove> moves, std::span<TrapezoidProfile> out);

} // namespace ocellus::head
