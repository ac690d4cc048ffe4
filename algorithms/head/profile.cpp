#include "head/profile.h"

#include <algorithm>
#include <cmath>

namespace ocellus::head {

double TrapezoidProfile::min_duration_s(double distance, double v_max, double a_max)
{
    const double d = std::abs(distance);
    if (d <= 0.0) {
        return 0.0;
    }
    if (d <= v_max * v_max / a_max) { // triangular
        return 2.0 * std::sqrt(d / a_max);
    }
    return d / v_max + v_max / a_max;
}

bool TrapezoidProfile::plan(double from, double to, double v_max, double a_max)
{
    return plan_duration(from, to, v_max, a_max, 0.0);
}

bool TrapezoidProfile::plan_duration(double from, double to, double v_max, double a_max, double duration_s)
{
    from_ = to_ = from;
    a_ = v_peak_ = t_accel_s_ = t_cruise_s_ = 0.0;
    if (!(std::isfinite(from) && std::isfinite(to) && v_max > 0 && a_max > 0 && std::isfinite(v_max) &&
            std::isfinite(a_max) && std::isfinite(duration_s))) {
        return false;
    }
    to_ = to;
    const double d = std::abs(to - from);
    if (d == 0.0) {
        return true;
    }
    const double sign = to > from ? 1.0 : -1.0;
    const double t_min = min_duration_s(d, v_max, a_max);
    double v;
    if (duration_s <= t_min) {
        v = std::min(v_max, std::sqrt(d * a_max)); // trapezoid or triangle at full speed
    } else {
        // d = v (T - v / a): the smaller root.
        const double aT = a_max * duration_s;
        v = 0.5 * (aT - std::sqrt(std::max(0.0, aT * aT - 4.0 * a_max * d)));
    }
    t_accel_s_ = v / a_max;
    const bool triangle = duration_s <= t_min && d <= v_max * v_max / a_max;
    t_cruise_s_ = triangle ? 0.0 : std::max(0.0, d / v - t_accel_s_);
    v_peak_ = sign * v;
    a_ = sign * a_max;
    return true;
}

ProfileSample TrapezoidProfile::sample(double t) const
{
    ProfileSample s;
    const double T = duration_s();
    if (!(t > 0.0)) {
        s.position = from_;
        return s;
    }
    if (t >= T) {
        s.position = to_;
        return s;
    }
    const double ta = t_accel_s_;
    if (t < ta) {
        s.acceleration = a_;
        s.velocity = a_ * t;
        s.position = from_ + 0.5 * a_ * t * t;
    } else if (t < ta + t_cruise_s_) {
        s.velocity = v_peak_;
        s.position = from_ + 0.5 * v_peak_ * ta + v_peak_ * (t - ta);
    } else {
        const double tr = T - t; // time left
        s.acceleration = -a_;
        s.velocity = a_ * tr;
        s.position = to_ - 0.5 * a_ * tr * tr;
    }
    return s;
}

double plan_synchronised(std::span<const AxisMove> moves, std::span<TrapezoidProfile> out)
{
    if (out.size() != moves.size()) {
        return -1.0;
    }
    double T = 0.0;
    for (const AxisMove& m : moves) {
        if (!(m.v_max > 0 && m.a_max > 0 && std::isfinite(m.from) && std::isfinite(m.to))) {
            return -1.0;
        }
        T = std::max(T, TrapezoidProfile::min_duration_s(m.to - m.from, m.v_max, m.a_max));
    }
    for (std::size_t i = 0; i < moves.size(); ++i) {
        out[i].plan_duration(moves[i].from, moves[i].to, moves[i].v_max, moves[i].a_max, T);
    }
    return T;
}

} // namespace ocellus::head
