#pragma once
// Plain input types shared by every algorithm. Each carries a timestamp and every field a unit.
//
// Error convention of the algorithms room: algorithms never exit the process and never throw on bad
// input. A parameter struct has `bool valid(std::string* why) const`; `configure()` refuses invalid
// parameters and `process()` reports failure through its return value.

#include <cstdint>

namespace ocellus {

// Wheel odometry of a planar robot, as recorded in odometry.csv.
struct OdometrySample {
    int64_t t_ns = 0; // CLOCK_MONOTONIC (live) or the recording's clock (replay)
    double v_mps = 0.0; // forward speed of the body frame origin
    double omega_radps = 0.0; // yaw rate, counter-clockwise positive
};

} // namespace ocellus
