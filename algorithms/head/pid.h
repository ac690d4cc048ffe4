#pragma once
// A discrete PID position loop for axes whose drives take velocity commands: output = feedforward +
// kp e + ki integral(e) - kd d(measurement)/dt. The derivative acts on the measurement (not on the
// error), so a step in the set-point gives no derivative kick, and is low-pass filtered with time
// constant derivative_tau_s. Anti-windup by conditional integration: the integral
// only grows while the output is not saturated in the direction of the error, and is clamped to
// integral_limit. The output is clamped to output_limit (the axis's maximum velocity). Limits: a fixed
// sample time per update() call is assumed small compared to the loop's bandwidth; no gain scheduling.

#include <string>

namespace ocellus::head {

struct PidGains {
    double kp = 20.0; // 1/s: velocity per unit of position error
    double ki = 0.0; // 1/s^2
    double kd = 0.0; // s
    double derivative_tau_s = 0.005;
    double output_limit = 1.0; // units/s
    double integral_limit = 0.1; // units*s
    bool valid(std::string* why) const;
};

class Pid {
public:
    explicit Pid(PidGains gains = {}) : gains_(gains) { }
    void reset(double measurement);
    // One step of dt_s. Returns the clamped output.
    double update(double setpoint, double measurement, double dt_s, double feedforward = 0.0);
    bool saturated() const { return saturated_; }
    double integral() const { return integral_; }
    const PidGains& gains() const { return gains_; }
    void set_gains(const PidGains& g) { gains_ = g; }

private:
    PidGains gains_;
    double integral_ = 0.0;
    double last_measurement_ = 0.0;
    double derivative_ = 0.0; // filtered d(measurement)/dt
    bool primed_ = false;
    bool saturated_ = false;
};

} // namespace ocellus::head
