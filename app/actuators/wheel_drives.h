#pragma once
// WheelDrives: the two wheel drives of a differential-drive AGV behind the `agv` mode. Builds, from
// the [can], [canopen] and [gpio] tables, a CAN bus with two CiA 402 drive clients in profile velocity
// mode (left and right wheel), the e-stop input and the safety supervisor, and runs them on their own
// thread: the CANopen loop (CanopenMaster::spin_once), which also steps the simulated drives when the
// bus is the in-process simulated one (can.backend = "sim": a VirtualCanHub with two SimulatedDrive
// nodes, so the whole chain runs closed loop on a host).
//
// The frame thread hands body speed commands (v, omega) to the loop through a lossless Fifo; the loop
// turns them into wheel speeds (v -/+ omega * track / 2, over the wheel radius) and feeds the command
// watchdog. An e-stop edge, a command timeout or a lost heartbeat puts both drives into quick stop
// (SafetySupervisor). After a command timeout or a lost heartbeat the loop re-enables them on the next
// command once the cause is gone. After an e-stop, releasing the button is not enough: the drives stay
// in quick stop until an operator reset (the gpio.reset_line button, request_reset() from the HTTP
// control endpoint, or the mode) arrives with the e-stop released, so a released mushroom button never
// restarts the vehicle by itself. The e-stop is the GPIO line gpio.estop_line (GpioEstop) or, without
// one, a SimulatedEstop the mode can press (sim runs and tests).
//
// Feedback: the loop publishes wheel odometry (from the drives' velocity TPDOs) through a second Fifo,
// and a snapshot of states, velocities and counters for reports and the status line.
// Threads: configure() and start()/stop() from the owner; command(), press_estop(), drain_odometry(),
// snapshot() from the frame thread while running. Not copyable.

#include "actuators/gpio_estop.h"
#include "can/can_bus.h"
#include "canopen/cia402.h"
#include "canopen/sim_drive.h"
#include "canopen/supervisor.h"
#include "config/config.h"
#include "core/types.h"
#include "gpio/gpio.h"
#include "runtime/queue.h"

#include <nlohmann/json.hpp>

#include <atomic>
#include <cstdint>
#include <memory>
#include <mutex>
#include <span>
#include <string>
#include <thread>

namespace ocellus {

namespace can {
class VirtualCanHub;
}

struct WheelCommand {
    int64_t t_ns = 0; // of the frame that decided it
    double v_mps = 0.0; // forward speed of the vehicle origin
    double omega_radps = 0.0; // yaw rate, counter-clockwise positive
};

// Wheel speeds of a differential drive, in rad/s of the wheel (positive drives the vehicle forward).
struct WheelSpeeds {
    double left_radps = 0.0;
    double right_radps = 0.0;
};
WheelSpeeds wheel_speeds(double v_mps, double omega_radps, double wheel_radius_m, double track_m);
// The inverse: body speeds from wheel speeds.
OdometrySample body_speeds(int64_t t_ns, const WheelSpeeds& w, double wheel_radius_m, double track_m);

struct WheelDrivesSnapshot {
    canopen::DriveState left_state = canopen::DriveState::Unknown;
    canopen::DriveState right_state = canopen::DriveState::Unknown;
    WheelSpeeds measured; // from the drives' feedback
    WheelSpeeds target; // last applied
    bool configured = false;
    bool tripped = false;
    canopen::StopReason reason = canopen::StopReason::None;
    uint64_t commands = 0; // taken from the Fifo
    uint64_t resets = 0; // operator resets that cleared an e-stop trip
    uint64_t resets_refused = 0; // operator resets with the e-stop still pressed or nothing to clear
    bool awaiting_reset = false; // stopped by the e-stop, released, waiting for the operator
    can::CanCounters can;
    canopen::DriveCounters left;
    canopen::DriveCounters right;
    canopen::SupervisorCounters supervisor;
    GpioCounters gpio; // the e-stop (and reset button) lines; zero without them
};

class WheelDrives {
public:
    WheelDrives();
    ~WheelDrives();
    WheelDrives(const WheelDrives&) = delete;
    WheelDrives& operator=(const WheelDrives&) = delete;

    bool configure(const Config& config, std::string* why);
    void start();
    // Quick stop of both drives, then the loop ends and is joined. The snapshot stays readable.
    void stop();

    // Frame thread: false (counted in refused()) when the Fifo is full or closed.
    bool command(const WheelCommand& c);
    // The simulated e-stop (no gpio.estop_line) or, with a simulated GPIO line, an injected edge.
    void press_estop(int64_t t_ns);
    void release_estop(int64_t t_ns);
    bool estop_pressed() const;
    // Any thread: the operator's reset. Clears an e-stop trip once the e-stop is released; a reset
    // while it is still pressed, or with nothing tripped, is counted and has no effect.
    void request_reset();
    // With a simulated GPIO reset line: an injected press of the button.
    void press_reset_button();
    // An e-stop press is latched: the drives ignore commands until the operator's reset.
    bool estop_latched() const { return latched_.load(std::memory_order_acquire); }
    // Wheel odometry published since the last call, at most out.size() samples. Returns the count.
    std::size_t drain_odometry(std::span<OdometrySample> out);

    // Before start(): publish wheel odometry for drain_odometry() (off: nobody reads it).
    void set_publish_odometry(bool publish) { publish_odometry_ = publish; }

    WheelDrivesSnapshot snapshot() const;
    uint64_t refused() const { return commands_.refused(); }
    uint64_t odometry_refused() const { return odometry_.refused(); }
    double wheel_radius_m() const { return wheel_radius_m_; }
    double track_m() const { return track_m_; }

    nlohmann::json report() const;
    std::string status_text() const; // "drives OE/OE, can tx=..": a few words

private:
    void loop();
    void publish(int64_t now_ns);

    double wheel_radius_m_ = 0.1;
    double track_m_ = 0.5;
    bool simulated_ = true;
    bool publish_odometry_ = false;
    std::unique_ptr<can::VirtualCanHub> hub_;
    std::unique_ptr<can::CanBus> master_bus_;
    std::unique_ptr<can::CanBus> drive_bus_left_; // simulated drives' side
    std::unique_ptr<can::CanBus> drive_bus_right_;
    std::unique_ptr<canopen::SimulatedDrive> sim_left_;
    std::unique_ptr<canopen::SimulatedDrive> sim_right_;
    std::unique_ptr<canopen::Cia402Drive> left_;
    std::unique_ptr<canopen::Cia402Drive> right_;
    std::unique_ptr<GpioLines> gpio_;
    std::string estop_line_name_;
    std::string reset_line_name_; // empty: no reset button
    GpioEstop* gpio_estop_ = nullptr; // estop_ when it is a GPIO line
    std::unique_ptr<canopen::EstopInput> estop_;
    canopen::SimulatedEstop* sim_estop_ = nullptr; // estop_ when no GPIO line is configured
    std::unique_ptr<canopen::SafetySupervisor> supervisor_;
    std::unique_ptr<canopen::CanopenMaster> master_;

    Fifo<WheelCommand, 64> commands_;
    Fifo<OdometrySample, 256> odometry_;
    std::thread thread_;
    std::atomic<bool> stop_ {false};
    std::atomic<uint64_t> reset_requests_ {0}; // request_reset() calls
    std::atomic<bool> latched_ {false}; // an e-stop press waits for the operator's reset
    bool running_ = false;

    mutable std::mutex snapshot_mutex_;
    WheelDrivesSnapshot snapshot_;
};

} // namespace ocellus
