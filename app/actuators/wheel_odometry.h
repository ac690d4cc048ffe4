#pragma once
// WheelOdometry: wheel odometry of a differential-drive robot read listen-only from its two CiA 402
// wheel drives, for a mode that does not drive the wheels itself (`slam` on a live camera). Another
// controller is the CANopen master of the drives; this class never sends a frame. It decodes each
// drive's velocity TPDO (by default TPDO2 0x280+node, velocity actual 0x606C as its first 32 bits,
// the layout of canopen::default_tpdo2, which the agv mode's own master configures), turns the two
// wheel speeds into body speeds (V, omega) with the vehicle's wheel radius and track, and stamps each
// sample with the kernel's receive time moved to CLOCK_MONOTONIC, the clock of the camera's frames.
//
// A sample is made each time either wheel's velocity arrives, from that wheel's new value and the
// other wheel's latest, provided the other is no older than the staleness bound (a drive that stops
// sending leaves a gap instead of a sample built on a stale speed). Positive wheel speed drives the
// robot forward on both sides (a mirrored motor is the drive's polarity, 0x607E).
//
// Threads: one thread (the frame thread) calls poll() and the accessors. Not copyable.

#include "can/can_bus.h"
#include "canopen/cia301.h"
#include "config/config.h"
#include "core/types.h"

#include <nlohmann/json.hpp>

#include <cstdint>
#include <memory>
#include <string>
#include <vector>

namespace ocellus {

struct WheelOdometryOptions {
    uint8_t left_node = 1;
    uint8_t right_node = 2;
    canopen::PdoMapping left_tpdo; // cob_id 0: canopen::default_tpdo2(left_node)
    canopen::PdoMapping right_tpdo;
    double counts_per_rev = 4096.0; // velocity actual is in encoder counts per second
    double wheel_radius_m = 0.1;
    double track_m = 0.5;
    int64_t stale_ns = 100'000'000; // a wheel speed older than this does not make a sample
    bool valid(std::string* why) const;
};

// The options from the [canopen] node ids and counts_per_rev, the [agv] wheel_radius_m and track_m,
// and canopen.heartbeat_timeout_ms as the staleness bound.
WheelOdometryOptions wheel_odometry_options(const Config& config);

struct WheelOdometryCounters {
    uint64_t frames = 0; // frames received (the bus filter passes only the two TPDOs)
    uint64_t left = 0; // velocity TPDOs decoded, per wheel
    uint64_t right = 0;
    uint64_t bad = 0; // TPDOs shorter than their mapping
    uint64_t samples = 0; // odometry samples made
    uint64_t stale = 0; // velocities that made no sample because the other wheel's was stale
};

class WheelOdometry {
public:
    WheelOdometry() = default;
    WheelOdometry(const WheelOdometry&) = delete;
    WheelOdometry& operator=(const WheelOdometry&) = delete;

    // With wheel_odometry_options(config), on can.interface (socketcan) opened with a kernel filter for
    // the two TPDOs. can.backend = "sim" is refused: no drives run on it for a listener to hear.
    bool configure(const Config& config, std::string* why);
    // On a bus of the caller's (host tests, a simulated bus); the bus must outlive this object.
    bool configure(can::CanBus& bus, const WheelOdometryOptions& options, std::string* why);

    // Reads every frame waiting on the bus and appends the samples they make to *out, in time order.
    // Returns the number appended, or the bus's -errno (its reason in last_error()).
    int poll(std::vector<OdometrySample>* out);

    // Both wheels' speeds are no older than the staleness bound at t_ns (CLOCK_MONOTONIC).
    bool fresh(int64_t t_ns) const;
    // "no velocity TPDO from node 2 (0x282) for 340 ms": why fresh(t_ns) is false, empty when it is not.
    std::string staleness(int64_t t_ns) const;

    const WheelOdometryCounters& counters() const { return counters_; }
    const WheelOdometryOptions& options() const { return options_; }
    const std::string& last_error() const { return last_error_; }
    const can::CanBus* bus() const { return bus_; }
    nlohmann::json report() const;

private:
    struct Wheel {
        canopen::PdoMapping tpdo;
        int velocity_entry = 0; // index of 0x606C in the mapping
        double radps = 0.0;
        int64_t t_ns = INT64_MIN; // CLOCK_MONOTONIC receive time of radps; INT64_MIN: never
    };
    void on_velocity(int wheel, double radps, int64_t t_ns, std::vector<OdometrySample>* out);

    WheelOdometryOptions options_;
    std::unique_ptr<can::CanBus> own_bus_;
    can::CanBus* bus_ = nullptr;
    Wheel wheels_[2];
    int64_t last_sample_ns_ = INT64_MIN;
    WheelOdometryCounters counters_;
    std::string last_error_;
};

} // namespace ocellus
