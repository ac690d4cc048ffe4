#pragma once
// A simulated CiA 402 servo drive that runs on any CanBus: the in-process virtual bus in host tests,
// vcan in the VM tests. It is a CANopen slave with NMT (boot-up, pre-operational, operational),
// heartbeat production (0x1017), an SDO server (expedited and segmented) over a small object
// dictionary, configurable RPDO/TPDO mappings (TPDOs sent on SYNC), EMCY on faults, and the CiA 402
// state machine with profile position, profile velocity and homing. Motion obeys velocity and
// acceleration limits (a trapezoidal profile in counts). Faults on demand: an over-current, a
// following error, or a jammed axis whose demand runs away from the actual position until the
// following-error window (0x6065) trips. Homing methods 17..30 (switch, no index pulse) all search
// the one simulated switch. Not thread-safe: one thread calls step().

#include "can/can_bus.h"
#include "canopen/cia301.h"
#include "canopen/cia402.h"

#include <cstdint>
#include <string>
#include <vector>

namespace ocellus::canopen {

struct SimDriveOptions {
    uint8_t node = 1;
    double max_velocity_counts_s = 50000; // hard limits, above any profile value written
    double max_acceleration_counts_s2 = 400000;
    int32_t start_position_counts = 0;
    int32_t home_switch_counts = -2000; // where homing finds its switch (in start coordinates)
    uint32_t following_error_window_counts = 4000; // default of 0x6065
    uint16_t heartbeat_period_ms = 100; // default of 0x1017 until configured
    std::string device_name = "Ocellus simulated CiA 402 drive"; // 0x1008, read by segmented upload
};

enum class SimFault : uint8_t { OverCurrent, FollowingError };

struct SimDriveCounters {
    uint64_t sync = 0;
    uint64_t rpdo = 0;
    uint64_t tpdo = 0;
    uint64_t sdo_requests = 0;
    uint64_t heartbeats = 0;
    uint64_t emcy = 0;
    uint64_t nmt = 0;
};

class SimulatedDrive final : public ObjectAccess {
public:
    SimulatedDrive(can::CanBus& bus, SimDriveOptions options = {});

    // Handles every frame waiting on the bus, then advances the motion to now_ns (monotonic) and
    // sends what is due. The first call sends the boot-up message.
    void step(int64_t now_ns);

    void inject_fault(SimFault fault);
    void jam(bool jammed); // the axis stops following its demand
    void silence(bool silent); // the node stops sending anything (a lost node)

    DriveState state() const { return state_; }
    NmtState nmt_state() const { return nmt_; }
    int32_t position_counts() const;
    double physical_counts() const { return actual_; } // the axis in power-up coordinates (homing does not move it)
    double velocity_counts_s() const { return velocity_; }
    OperationMode mode() const { return static_cast<OperationMode>(mode_display_); }
    const SimDriveCounters& counters() const { return counters_; }
    uint16_t error_code() const { return error_code_; }

    // ObjectAccess for the SDO server.
    uint32_t read(uint16_t index, uint8_t sub, uint8_t* data, std::size_t capacity, std::size_t* size) override;
    uint32_t write(uint16_t index, uint8_t sub, const uint8_t* data, std::size_t size) override;

private:
    struct Object {
        uint16_t index;
        uint8_t sub;
        uint8_t size; // bytes
        bool writable;
        bool is_signed;
        uint32_t value;
    };
    Object* find(uint16_t index, uint8_t sub);
    uint32_t get(uint16_t index, uint8_t sub = 0);
    void set(uint16_t index, uint8_t sub, uint32_t value);
    void handle(const can::CanFrame& frame, int64_t now_ns);
    void on_controlword(uint16_t controlword);
    void motion(double dt_s);
    void fault(uint16_t code, uint8_t error_register);
    void send(const can::CanFrame& frame);
    void send_tpdos();
    PdoMapping mapping(bool tpdo, int pdo);
    uint16_t statusword() const;
    void boot();

    can::CanBus& bus_;
    const SimDriveOptions options_;
    SdoServer sdo_;
    std::vector<Object> objects_;
    std::vector<uint8_t> scratch_; // 0x2000: a domain for segmented transfers
    NmtState nmt_ = NmtState::BootUp;
    DriveState state_ = DriveState::NotReadyToSwitchOn;
    uint16_t controlword_ = 0;
    int8_t mode_display_ = 0;
    double demand_ = 0; // counts, physical (start) coordinates
    double actual_ = 0; // counts, physical coordinates
    double offset_ = 0; // drive position = physical + offset_ (set by homing)
    double velocity_ = 0; // counts/s
    double target_ = 0; // physical coordinates
    bool set_point_ack_ = false;
    bool target_reached_ = false;
    bool homing_ = false;
    bool homing_attained_ = false;
    bool jammed_ = false;
    bool silent_ = false;
    bool booted_ = false;
    uint16_t error_code_ = 0;
    uint8_t error_register_ = 0;
    int64_t last_ns_ = -1;
    int64_t next_heartbeat_ns_ = 0;
    uint32_t sync_count_ = 0;
    SimDriveCounters counters_;
};

} // namespace ocellus::canopen
