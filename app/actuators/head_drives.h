#pragma once
// HeadDrives: the joints of the active head (algorithms/head) on CiA 402 drives over CAN. One
// Cia402Drive client per present joint (node id from the joint model), a CanopenMaster with the
// SafetySupervisor and an e-stop input, and the HeadMotion controllers (homing, profiles, PID, soft
// limits, limit switches) between them. With `simulated` the bus is the in-process VirtualCanHub with a
// SimulatedDrive per joint, and the home and limit switches are computed from each simulated axis's
// true position, so the whole chain runs closed loop on a host.
//
// Synchronous and single-threaded: the owner calls step(now_ns) every millisecond or so (the
// simulated drives and the CANopen master step, then the axis controllers run once per SYNC period on
// the fresh feedback, and their commands go to the drives: profile velocity for velocity-commanded
// joints, profile position set-points otherwise, CiA 402 homing mode for joints without a home line).
// A replay or a test steps it in simulated time, which makes it deterministic; a live pipeline steps it
// from its CANopen thread with CLOCK_MONOTONIC. An e-stop edge, a lost heartbeat or a drive fault
// quick-stops every drive (the supervisor) and faults every axis; reset() brings them back once the
// cause is gone.

#include "can/can_bus.h"
#include "canopen/cia402.h"
#include "canopen/sim_drive.h"
#include "canopen/supervisor.h"
#include "head/axis_control.h"
#include "head/head_model.h"
#include "head/kinematics.h"

#include <array>
#include <cstdint>
#include <memory>
#include <string>

namespace ocellus {

namespace can {
class VirtualCanHub;
}

struct HeadDrivesOptions {
    head::HeadMotionParams motion;
    bool simulated = true; // VirtualCanHub + SimulatedDrive per joint
    can::CanBus* bus = nullptr; // when not simulated: the master's bus (borrowed)
    canopen::EstopInput* estop = nullptr; // the e-stop input (borrowed); null: a simulated one (press_estop)
    int64_t sync_period_ns = 2'000'000;
    int64_t heartbeat_timeout_ns = 100'000'000;
    double drive_acceleration_factor = 1.5; // the drives' profile acceleration over the joint's
    double quick_stop_factor = 4.0; // quick-stop deceleration over the joint's acceleration
    bool home_at_start = true;
    bool compensate_feedback_delay = true; // extrapolate the drives' feedback over one SYNC period
    // Simulation: each joint's true position at power-up (the encoder then reads 0), and where the
    // limit switches sit relative to the soft limits (negative: inside the soft range).
    head::JointVector sim_start {};
    bool switches_from_owner = false; // simulated too: the switch levels come from set_switches() (GPIO)
    double sim_limit_margin = 0.01;
    bool valid(std::string* why) const;
};

// The simulated drive of a joint, as HeadDrives builds it with `simulated` (also for simulated drives
// elsewhere on a bus), and the joint position of its physical counts.
canopen::SimDriveOptions sim_drive_options(const HeadDrivesOptions& options, head::Axis axis);
double sim_joint_position(const HeadDrivesOptions& options, head::Axis axis, double physical_counts);

struct SwitchLevels {
    bool home = false;
    bool limit_positive = false;
    bool limit_negative = false;
};

struct HeadDrivesCounters {
    uint64_t steps = 0;
    uint64_t control_cycles = 0;
    uint64_t drive_commands = 0; // set-points sent to drives
    uint64_t command_errors = 0; // drive calls that returned an error
    uint64_t faults = 0; // transitions of an axis into Fault
};

class HeadDrives {
public:
    HeadDrives();
    ~HeadDrives();
    HeadDrives(const HeadDrives&) = delete;
    HeadDrives& operator=(const HeadDrives&) = delete;

    bool configure(const HeadDrivesOptions& options, int64_t now_ns, std::string* why);
    void step(int64_t now_ns);

    head::HeadMotion& motion() { return motion_; }
    const head::HeadMotion& motion() const { return motion_; }
    head::JointVector positions() const; // joint units, at the last control cycle
    bool ready() const; // every drive configured and operation enabled
    bool homed() const { return motion_.all_homed(); }
    // The first drive whose configuration over SDO failed, with the drive's reason; empty while none has.
    std::string config_error() const;
    bool tripped() const { return supervisor_ && supervisor_->tripped(); }
    canopen::StopReason stop_reason() const;
    // Clears a trip (e-stop released) and re-enables the drives; axes leave Fault once the drives are
    // back in Operation Enabled. 0 or -EBUSY while the cause is still there.
    int reset(int64_t now_ns);

    // The simulated e-stop (no options.estop): a press or a release.
    void press_estop(int64_t t_ns);
    void release_estop(int64_t t_ns);
    // The owner is done with the head: quick stop on every drive, and no more commands from the axes
    // (step() keeps the bus going so the stop reaches the drives).
    void shutdown();
    bool shut_down() const { return shut_down_; }
    // Not simulated (or switches_from_owner): the switch levels read from GPIO by the owner.
    void set_switches(head::Axis axis, const SwitchLevels& levels) { switches_[head::index(axis)] = levels; }

    // Simulation: the true joint position and the simulated drive (for fault injection in tests).
    double sim_true_position(head::Axis axis) const;
    canopen::SimulatedDrive* sim_drive(head::Axis axis) { return sims_[head::index(axis)].get(); }
    canopen::Cia402Drive* drive(head::Axis axis) { return drives_[head::index(axis)].get(); }

    const HeadDrivesCounters& counters() const { return counters_; }
    std::string status_text() const;

private:
    void control(int64_t now_ns);
    void apply(head::Axis axis, const head::AxisCommand& c);

    HeadDrivesOptions options_;
    head::HeadMotion motion_;
    std::unique_ptr<can::VirtualCanHub> hub_;
    std::unique_ptr<can::CanBus> master_bus_;
    std::array<std::unique_ptr<can::CanBus>, head::kAxisCount> sim_buses_;
    std::array<std::unique_ptr<canopen::SimulatedDrive>, head::kAxisCount> sims_;
    std::array<std::unique_ptr<canopen::Cia402Drive>, head::kAxisCount> drives_;
    std::array<SwitchLevels, head::kAxisCount> switches_ {};
    std::array<int32_t, head::kAxisCount> last_counts_ {};
    std::array<uint8_t, head::kAxisCount> last_kind_ {};
    std::array<bool, head::kAxisCount> homing_request_ {};
    std::array<head::AxisMode, head::kAxisCount> last_mode_ {};
    std::array<uint64_t, head::kAxisCount> reset_statuswords_ {}; // each drive's statusword count at reset()
    canopen::SimulatedEstop sim_estop_;
    canopen::EstopInput* estop_ = &sim_estop_;
    std::unique_ptr<canopen::SafetySupervisor> supervisor_;
    std::unique_ptr<canopen::CanopenMaster> master_;
    can::CanBus* bus_ = nullptr;
    bool enabled_ = false;
    bool homing_started_ = false;
    bool clear_pending_ = false;
    bool shut_down_ = false;
    int64_t next_control_ns_ = 0;
    HeadDrivesCounters counters_;
};

} // namespace ocellus
