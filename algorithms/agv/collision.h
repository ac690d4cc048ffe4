#pragma once
// The nearest obstacle in the vehicle's corridor and its time to collision (Cucchiara et al., Sec. 3.6:
// "for the nearest object on the trajectory of the vehicle, the time to collision is computed"). The
// corridor is the straight strip |y| <= width/2 ahead of the vehicle. Time to collision is computed two
// ways: from the change of the obstacle's distance over successive frames (closing speed, smoothed; this
// also sees obstacles that move), and from the odometry's forward speed (a static world). The speed
// command takes the smaller: stop below `ttc_stop_s` or closer than `stop_distance_m`, slow below
// `ttc_slow_s`, otherwise normal.
//
// Limits: the corridor is straight (no look-ahead along a curved path); the frame-to-frame track is the
// nearest obstacle only, re-acquired when it jumps by more than `track_gate_m`.

#include "agv/obstacles.h"

#include <cstdint>
#include <limits>
#include <span>
#include <string>

namespace ocellus::agv {

enum class SpeedCommand : uint8_t { Normal, Slow, Stop };
const char* to_string(SpeedCommand c);

struct CollisionParams {
    double corridor_width_m = 0.8;
    double ttc_slow_s = 3.0; // app/config agv.ttc_slow_s
    double ttc_stop_s = 1.0; // app/config agv.ttc_stop_s
    double stop_distance_m = 0.4; // stop regardless of speed when this close
    double closing_smoothing = 0.5; // weight of the newest closing-speed measurement (0..1]
    double track_gate_m = 0.3; // a jump of the nearest distance larger than this restarts the track
    double max_frame_gap_s = 0.5; // frames further apart restart the track
    double min_speed_mps = 0.02; // slower closing or driving speeds give an infinite time to collision

    bool valid(std::string* why) const;
};

struct CollisionState {
    bool has_obstacle = false; // an obstacle is in the corridor
    int obstacle_index = -1; // into the obstacles of this frame
    double distance_m = std::numeric_limits<double>::infinity();
    double closing_speed_mps = 0.0; // from the depth over frames (positive: approaching)
    double ttc_depth_s = std::numeric_limits<double>::infinity();
    double ttc_odometry_s = std::numeric_limits<double>::infinity();
    double ttc_s = std::numeric_limits<double>::infinity(); // the smaller of the two
    SpeedCommand command = SpeedCommand::Normal;
};

class CollisionMonitor {
public:
    bool configure(const CollisionParams& params, std::string* why);
    void reset();
    CollisionState process(int64_t t_ns, std::span<const Obstacle> obstacles, double speed_mps);

private:
    CollisionParams p_;
    bool tracking_ = false;
    int64_t last_t_ns_ = 0;
    double last_distance_m_ = 0.0;
    double closing_mps_ = 0.0;
};

} // namespace ocellus::agv
