// Nearest obstacle in the corridor, time to collision and the speed command; see collision.h.

#include "agv/collision.h"

#include <algorithm>
#include <cmath>

namespace ocellus::agv {

namespace {
constexpr double kNsPerS = 1e9;
}

const char* to_string(SpeedCommand c)
{
    switch (c) {
    case SpeedCommand::Normal:
        return "normal";
    case SpeedCommand::Slow:
        return "slow";
    case SpeedCommand::Stop:
        return "stop";
    }
    return "?";
}

bool CollisionParams::valid(std::string* why) const
{
    auto fail = [&](const char* msg) {
        if (why) {
            *why = msg;
        }
        return false;
    };
    if (!(corridor_width_m > 0.0)) {
        return fail("corridor_width_m must be positive");
    }
    if (!(ttc_stop_s > 0.0) || !(ttc_slow_s >= ttc_stop_s)) {
        return fail("ttc_stop_s must be positive and ttc_slow_s at least ttc_stop_s");
    }
    if (stop_distance_m < 0.0 || !(track_gate_m > 0.0) || !(max_frame_gap_s > 0.0) || !(min_speed_mps > 0.0)) {
        return fail("stop_distance_m must not be negative; track_gate_m, max_frame_gap_s, min_speed_mps positive");
    }
    if (!(closing_smoothing > 0.0 && closing_smoothing <= 1.0)) {
        return fail("closing_smoothing must be within (0, 1]");
    }
    return true;
}

bool CollisionMonitor::configure(const CollisionParams& params, std::string* why)
{
    if (!params.valid(why)) {
        return false;
    }
    p_ = params;
    reset();
    return true;
}

void CollisionMonitor::reset()
{
    tracking_ = false;
    closing_mps_ = 0.0;
}

CollisionState CollisionMonitor::process(int64_t t_ns, std::span<const Obstacle> obstacles, double speed_mps)
{
    CollisionState s;
    const double half = 0.5 * p_.corridor_width_m;
    for (std::size_t i = 0; i < obstacles.size(); ++i) {
        const Obstacle& o = obstacles[i];
        if (o.max_y_m < -half || o.min_y_m > half || o.nearest_x_m <= 0.0) {
            continue;
        }
        if (o.nearest_x_m < s.distance_m) {
            s.distance_m = o.nearest_x_m;
            s.obstacle_index = static_cast<int>(i);
            s.has_obstacle = true;
        }
    }
    if (!s.has_obstacle) {
        tracking_ = false;
        closing_mps_ = 0.0;
        return s;
    }
    const double dt_s = static_cast<double>(t_ns - last_t_ns_) / kNsPerS;
    if (tracking_ && dt_s > 0.0 && dt_s <= p_.max_frame_gap_s
        && std::abs(s.distance_m - last_distance_m_) <= p_.track_gate_m) {
        const double closing = (last_distance_m_ - s.distance_m) / dt_s;
        closing_mps_ = p_.closing_smoothing * closing + (1.0 - p_.closing_smoothing) * closing_mps_;
    } else {
        closing_mps_ = 0.0;
    }
    tracking_ = true;
    last_t_ns_ = t_ns;
    last_distance_m_ = s.distance_m;
    s.closing_speed_mps = closing_mps_;
    if (closing_mps_ > p_.min_speed_mps) {
        s.ttc_depth_s = s.distance_m / closing_mps_;
    }
    if (speed_mps > p_.min_speed_mps) {
        s.ttc_odometry_s = s.distance_m / speed_mps;
    }
    s.ttc_s = std::min(s.ttc_depth_s, s.ttc_odometry_s);
    if (s.distance_m <= p_.stop_distance_m || s.ttc_s < p_.ttc_stop_s) {
        s.command = SpeedCommand::Stop;
    } else if (s.ttc_s < p_.ttc_slow_s) {
        s.command = SpeedCommand::Slow;
    }
    return s;
}

} // namespace ocellus::agv
