#pragma once
// CiA 402 (IEC 61800-7-201) drive profile: the power drive state machine as pure functions
// (statusword -> state, the controlword that moves a drive one step towards a wanted state, and the
// device side's reaction to a controlword, which the simulated drive uses), the modes of operation
// Ocellus drives (profile position, profile velocity, homing) and unit conversion between drive
// counts and rad or m. Cia402Drive is a non-blocking client of one drive on a CanBus: it configures
// the drive over SDO (heartbeat, PDO mappings, profile parameters), then commands it through RPDO1/2
// and reads feedback from TPDO1/2 (sent by the drive on every SYNC).
//
// Follows CiA 402-2 v4.1: 6.1 (state machine, figure 8 transitions 0..16, tables 29/30 of the
// controlword commands and statusword states), 6.2 (modes: 0x6060/0x6061), 11 (profile position:
// controlword bits 4 new set-point / 5 change immediately, statusword bits 10 target reached / 12
// set-point acknowledge / 13 following error), 12 (homing: bit 4 start, bit 12 attained, bit 13 error),
// 14 (profile velocity). Limits: no interpolated or cyclic synchronous modes, no halt bit (8) use,
// the quick-stop option code is left at the drive's setting (the simulated drive stays in Quick Stop
// Active, option code 6).

#include "can/can_bus.h"
#include "canopen/cia301.h"

#include <cstdint>
#include <string>
#include <vector>

namespace ocellus::canopen {

enum class DriveState : uint8_t {
    NotReadyToSwitchOn,
    SwitchOnDisabled,
    ReadyToSwitchOn,
    SwitchedOn,
    OperationEnabled,
    QuickStopActive,
    FaultReactionActive,
    Fault,
    Unknown,
};
const char* to_string(DriveState state);

DriveState decode_statusword(uint16_t statusword);
uint16_t state_bits(DriveState state); // the statusword bits of a state (for the drive side)

namespace sw {
inline constexpr uint16_t kVoltageEnabled = 1u << 4;
inline constexpr uint16_t kWarning = 1u << 7;
inline constexpr uint16_t kRemote = 1u << 9;
inline constexpr uint16_t kTargetReached = 1u << 10;
inline constexpr uint16_t kSetPointAck = 1u << 12; // profile position; homing: attained
inline constexpr uint16_t kHomingAttained = 1u << 12;
inline constexpr uint16_t kFollowingError = 1u << 13; // profile position; homing: homing error
inline constexpr uint16_t kHomingError = 1u << 13;
} // namespace sw

namespace cw {
inline constexpr uint16_t kShutdown = 0x0006;
inline constexpr uint16_t kSwitchOn = 0x0007;
inline constexpr uint16_t kEnableOperation = 0x000F;
inline constexpr uint16_t kDisableVoltage = 0x0000;
inline constexpr uint16_t kQuickStop = 0x0002;
inline constexpr uint16_t kDisableOperation = 0x0007;
inline constexpr uint16_t kFaultReset = 0x0080;
inline constexpr uint16_t kNewSetPoint = 1u << 4; // profile position; homing: start
inline constexpr uint16_t kStartHoming = 1u << 4;
inline constexpr uint16_t kChangeImmediately = 1u << 5;
inline constexpr uint16_t kRelative = 1u << 6;
inline constexpr uint16_t kCommandMask = 0x008F; // bits 0..3 and 7
} // namespace cw

// The controlword command (bits 0..3, 7) that moves a drive from `state` one step towards
// OperationEnabled (enable = true) or SwitchOnDisabled (enable = false). *done is set when already
// there; a drive in Fault gets kFaultReset (the caller must send a 0 first for the rising edge), a
// drive in a transient state (NotReady, FaultReaction) gets its previous command repeated (returns
// `previous`).
uint16_t next_controlword(DriveState state, bool enable, uint16_t previous, bool* done);

// The device side: the state a drive goes to when it receives `controlword` in `state` (previous is
// the controlword before, for the fault-reset edge). Transitions 2..16 of CiA 402 figure 8.
DriveState apply_controlword(DriveState state, uint16_t controlword, uint16_t previous);

enum class OperationMode : int8_t { None = 0, ProfilePosition = 1, ProfileVelocity = 3, Homing = 6 };
const char* to_string(OperationMode mode);

// Counts <-> SI units (rad for a rotary axis, m for a linear one), from config.
struct UnitScale {
    double counts_per_unit = 4096.0 / 6.283185307179586; // e.g. a 4096-count encoder on a rotary axis
    bool valid(std::string* why) const;
    int32_t to_counts(double units) const; // rounded, saturated to int32
    double to_units(int32_t counts) const;
};

// Object indices used here.
namespace od {
inline constexpr uint16_t kDeviceType = 0x1000;
inline constexpr uint16_t kErrorRegister = 0x1001;
inline constexpr uint16_t kDeviceName = 0x1008;
inline constexpr uint16_t kProducerHeartbeat = 0x1017;
inline constexpr uint16_t kErrorCode = 0x603F;
inline constexpr uint16_t kControlword = 0x6040;
inline constexpr uint16_t kStatusword = 0x6041;
inline constexpr uint16_t kQuickStopOption = 0x605A;
inline constexpr uint16_t kModesOfOperation = 0x6060;
inline constexpr uint16_t kModesDisplay = 0x6061;
inline constexpr uint16_t kPositionActual = 0x6064;
inline constexpr uint16_t kFollowingErrorWindow = 0x6065;
inline constexpr uint16_t kVelocityActual = 0x606C;
inline constexpr uint16_t kTargetPosition = 0x607A;
inline constexpr uint16_t kHomeOffset = 0x607C;
inline constexpr uint16_t kProfileVelocity = 0x6081;
inline constexpr uint16_t kProfileAcceleration = 0x6083;
inline constexpr uint16_t kProfileDeceleration = 0x6084;
inline constexpr uint16_t kQuickStopDeceleration = 0x6085;
inline constexpr uint16_t kHomingMethod = 0x6098;
inline constexpr uint16_t kHomingSpeeds = 0x6099; // sub 1: search for switch, 2: search for zero
inline constexpr uint16_t kHomingAcceleration = 0x609A;
inline constexpr uint16_t kTargetVelocity = 0x60FF;
} // namespace od

// The PDO layout Cia402Drive configures by default (each can be replaced in DriveOptions):
//   RPDO1 0x200+n: controlword (16), target position (32), modes of operation (8)
//   RPDO2 0x300+n: target velocity (32)
//   TPDO1 0x180+n: statusword (16), position actual (32), modes display (8)   on every SYNC
//   TPDO2 0x280+n: velocity actual (32), error code (16)                      on every SYNC
PdoMapping default_rpdo1(uint8_t node);
PdoMapping default_rpdo2(uint8_t node);
PdoMapping default_tpdo1(uint8_t node);
PdoMapping default_tpdo2(uint8_t node);

struct DriveOptions {
    static constexpr int kMaxSdoRetries = 10;
    uint8_t node = 1;
    UnitScale scale;
    int64_t sdo_timeout_ns = 50'000'000;
    int sdo_retries = 2; // a write the drive did not answer in time is sent again this often
    uint16_t heartbeat_period_ms = 20; // written to the drive's 0x1017
    int64_t heartbeat_timeout_ns = 100'000'000; // consumer: no heartbeat for this long = fault
    double profile_velocity = 1.0; // units/s (rad/s or m/s)
    double profile_acceleration = 4.0; // units/s^2
    double quick_stop_deceleration = 20.0; // units/s^2
    double homing_speed = 0.5; // units/s
    PdoMapping rpdo1, rpdo2, tpdo1, tpdo2; // cob_id 0: the defaults above
    bool valid(std::string* why) const;
};

struct DriveCounters {
    uint64_t sdo_transfers = 0;
    uint64_t sdo_aborts = 0;
    uint64_t sdo_timeouts = 0;
    uint64_t sdo_retries = 0; // writes sent again after a timeout
    uint64_t emcy = 0;
    uint64_t heartbeat_losses = 0;
    uint64_t faults = 0; // entries into Fault
    uint64_t tpdo = 0;
    uint64_t tpdo_bad = 0; // TPDOs shorter than their mapping
    uint64_t quick_stops = 0; // quick stops commanded
};

// "sdo_transfers=24 sdo_aborts=0 ..." for reports and the systemd status line.
std::string format_counters(const DriveCounters& c);

// A non-blocking client of one CiA 402 drive. Feed it every received frame (on_frame) and call
// tick() regularly (every ms or so); commands take effect on the next tick. Not thread-safe: one
// thread (the CANopen loop, canopen/master.h) owns it.
class Cia402Drive {
public:
    Cia402Drive(can::CanBus& bus, DriveOptions options);

    // Starts configuration: NMT reset communication, the SDO writes, NMT start. 0 or -EINVAL for
    // bad options (reason in last_error()).
    int configure(int64_t now_ns);
    bool configured() const { return phase_ == Phase::Running; }
    bool config_failed() const { return phase_ == Phase::Failed; }

    void on_frame(const can::CanFrame& frame, int64_t now_ns);
    void tick(int64_t now_ns);

    // Commands.
    // Towards Operation Enabled. -EBUSY while a safety supervisor holds the drive stopped (hold()):
    // only the supervisor's reset() releases a quick stop it commanded.
    int enable();
    void disable(); // towards Switch On Disabled
    int move_to(double position); // profile position, absolute, at the configured profile velocity
    int set_velocity(double velocity); // profile velocity mode
    // Homing mode: writes the method (0x6098) by SDO, then sets the start bit once the write is
    // confirmed; the drive's home switch is then position 0x607C (0 by default). -EBUSY while an SDO
    // transfer runs, -EINVAL for a method outside 1..35.
    int home(int8_t method);
    bool homing_failed() const { return homing_failed_; }
    void fault_reset();
    // Quick stop now: sends RPDO1 with the quick-stop controlword at top priority, without waiting
    // for tick(). 0 or the bus's -errno.
    int quick_stop();
    // Held by a safety supervisor (canopen/supervisor.h): set when it trips, cleared by its reset().
    void hold(bool held) { held_ = held; }
    bool held() const { return held_; }

    // Feedback (from TPDOs).
    DriveState state() const { return state_; }
    uint16_t statusword() const { return statusword_; }
    uint64_t statuswords() const { return statuswords_; } // statusword TPDOs received
    // A statusword has come back that answers a SYNC sent after the last change of the controlword's
    // command bits, so it shows the drive's answer to them. The TPDO that answers the SYNC of the same
    // step may still show the state before (SYNC wins the bus arbitration over the RPDO); tick() keeps
    // the command bits until the answer, so that it never steps the state machine from a state the
    // drive has already left. Also true 100 ms and 20 ticks after the change, for a drive that sends
    // its statusword only when it changes.
    bool command_confirmed() const;
    // Called by the master after each SYNC it sends, once every drive's tick() of that step has run.
    void on_sync_sent();
    double position() const; // units
    double velocity() const; // units/s
    OperationMode mode() const { return static_cast<OperationMode>(mode_display_); }
    bool target_reached() const { return (statusword_ & sw::kTargetReached) != 0; }
    bool homing_attained() const;
    bool moving_to_target() const { return pp_pending_; }
    bool heartbeat_lost() const { return heartbeat_.lost; }
    NmtState nmt_state() const { return heartbeat_.state; }
    uint16_t last_emcy_code() const { return last_emcy_.error_code; }
    const DriveCounters& counters() const;
    const DriveOptions& options() const { return options_; }
    const std::string& last_error() const { return last_error_; }
    uint8_t node() const { return options_.node; }

private:
    enum class Phase : uint8_t { Idle, Configuring, Running, Failed };
    void send_rpdos(int64_t now_ns, const can::TxOptions& tx = {});
    void new_command(uint64_t tick); // the command bits changed; their RPDO goes out after `tick`'s SYNC
    void run_config(int64_t now_ns);

    can::CanBus& bus_;
    DriveOptions options_;
    SdoClient sdo_;
    HeartbeatConsumer heartbeat_;
    std::vector<SdoWrite> config_;
    std::size_t config_next_ = 0;
    int sdo_attempt_ = 0; // retries of the write in flight
    Phase phase_ = Phase::Idle;
    std::string last_error_;

    // Commanded.
    bool want_enabled_ = false;
    bool want_fault_reset_ = false;
    bool quick_stopped_ = false;
    bool held_ = false;
    OperationMode mode_ = OperationMode::ProfilePosition;
    uint16_t controlword_ = 0;
    int32_t target_position_ = 0;
    int32_t target_velocity_ = 0;
    bool pp_pending_ = false; // a new set-point waits for its acknowledge
    bool homing_pending_ = false;
    bool homing_method_pending_ = false; // waiting for the 0x6098 write
    int8_t homing_method_ = 0;
    bool homing_failed_ = false;
    int64_t now_ns_ = 0; // time of the last tick or frame
    bool rpdo_dirty_ = true;
    int64_t last_rpdo_ns_ = -1;
    // The last change of the command bits and the SYNC whose answer confirms it.
    uint64_t ticks_ = 0;
    uint64_t command_tick_ = 0;
    int64_t command_ns_ = 0;
    bool answer_sync_sent_ = false;
    uint64_t answer_mark_ = 0; // statuswords_ when that SYNC was sent

    // Feedback.
    DriveState state_ = DriveState::Unknown;
    uint16_t statusword_ = 0;
    uint64_t statuswords_ = 0;
    int32_t position_counts_ = 0;
    int32_t velocity_counts_ = 0;
    int8_t mode_display_ = 0;
    uint16_t error_code_ = 0;
    Emcy last_emcy_;
    mutable DriveCounters counters_;
};

} // namespace ocellus::canopen
