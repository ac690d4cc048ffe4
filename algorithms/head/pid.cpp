#include "head/pid.h"

#include <algorithm>
#include <cmath>

namespace ocellus::head {

bool PidGains::valid(std::string* why) const
{
    if (!(kp >= 0 && ki >= 0 && kd >= 0 && std::isfinite(kp) && std::isfinite(ki) && std::isfinite(kd))) {
        *why = "PID gains must be finite and non-negative";
        return false;
    }
    if (!(derivative_tau_s >= 0 && std::isfinite(derivative_tau_s))) {
        *why = "the derivative filter time constant must be non-negative";
        return false;
    }
    if (!(output_limit > 0 && integral_limit >= 0 && std::isfinite(output_limit) && std::isfinite(integral_limit))) {
        *why = "the PID output limit must be positive and the integral limit non-negative";
        return false;
    }
    return true;
}

void Pid::reset(double measurement)
{
    integral_ = 0.0;
    derivative_ = 0.0;
    last_measurement_ = measurement;
    primed_ = true;
    saturated_ = false;
}

double Pid::update(double setpoint, double measurement, double dt_s, double feedforward)
{
    if (!primed_) {
        reset(measurement);
    }
    const double error = setpoint - measurement;
    if (dt_s > 0.0) {
        const double raw = (measurement - last_measurement_) / dt_s;
        const double k = dt_s / (gains_.derivative_tau_s + dt_s);
        derivative_ += k * (raw - derivative_);
    }
    last_measurement_ = measurement;
    const double unclamped_no_i = feedforward + gains_.kp * error - gains_.kd * derivative_;
    // Conditional integration: integrate unless the output is saturated and the error would push it
    // further into saturation.
    const double trial = unclamped_no_i + gains_.ki * (integral_ + error * dt_s);
    const bool pushing = (trial > gains_.output_limit && error > 0) || (trial < -gains_.output_limit && error < 0);
    if (!pushing && dt_s > 0.0) {
        integral_ = std::clamp(integral_ + error * dt_s, -gains_.integral_limit, gains_.integral_limit);
    }
    const double out = unclamped_no_i + gains_.ki * integral_;
    saturated_ = std::abs(out) > gains_.output_limit;
    return std::clamp(out, -gains_.output_limit, gains_.output_limit);
}

} // namespace ocellus::head
