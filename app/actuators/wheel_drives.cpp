#include "actuators/wheel_drives.h"

#include "actuators/gpio_estop.h"
#include "can/socketcan_bus.h"
#include "can/virtual_can.h"
#include "gpio/sim_gpio.h"

#include <chrono>
#include <cmath>
#include <cstdio>
#include <numbers>

namespace ocellus {

namespace {
constexpr int64_t kNsPerMs = 1'000'000;
constexpr int kLoopWaitMs = 1; // the CANopen loop wakes at least this often to step the simulated drives
constexpr int64_t kSnapshotPeriodNs = 20 * kNsPerMs;
constexpr int64_t kShutdownSpinNs = 30 * kNsPerMs; // after the final quick stop, to get it on the wire
constexpr std::size_t kSimBusQueueFrames = 1024;

can::VirtualCanOptions sim_bus_options()
{
    can::VirtualCanOptions o;
    o.rx_queue_frames = kSimBusQueueFrames;
    o.tx_queue_frames = kSimBusQueueFrames;
    return o;
}

const char* short_state(canopen::DriveState s)
{
    switch (s) {
    case canopen::DriveState::OperationEnabled: return "OE";
    case canopen::DriveState::QuickStopActive: return "QS";
    case canopen::DriveState::Fault:
    case canopen::DriveState::FaultReactionActive: return "F";
    default: return "-";
    }
}
} // namespace

WheelSpeeds wheel_speeds(double v_mps, double omega_radps, double wheel_radius_m, double track_m)
{
    const double half = 0.5 * track_m * omega_radps;
    return {(v_mps - half) / wheel_radius_m, (v_mps + half) / wheel_radius_m};
}

OdometrySample body_speeds(int64_t t_ns, const WheelSpeeds& w, double wheel_radius_m, double track_m)
{
    OdometrySample s;
    s.t_ns = t_ns;
    s.v_mps = 0.5 * (w.left_radps + w.right_radps) * wheel_radius_m;
    s.omega_radps = (w.right_radps - w.left_radps) * wheel_radius_m / track_m;
    return s;
}

WheelDrives::WheelDrives() = default;

WheelDrives::~WheelDrives()
{
    stop();
}

bool WheelDrives::configure(const Config& config, std::string* why)
{
    wheel_radius_m_ = config.agv.wheel_radius_m;
    track_m_ = config.agv.track_m;
    simulated_ = config.can.backend == "sim";
    if (config.canopen.left_node == config.canopen.right_node) {
        *why = "canopen.left_node and canopen.right_node must differ";
        return false;
    }
    if (simulated_) {
        hub_ = std::make_unique<can::VirtualCanHub>(config.can.interface);
        master_bus_ = std::make_unique<can::VirtualCanBus>(*hub_, sim_bus_options());
        drive_bus_left_ = std::make_unique<can::VirtualCanBus>(*hub_, sim_bus_options());
        drive_bus_right_ = std::make_unique<can::VirtualCanBus>(*hub_, sim_bus_options());
        canopen::SimDriveOptions sl;
        sl.node = static_cast<uint8_t>(config.canopen.left_node);
        canopen::SimDriveOptions sr;
        sr.node = static_cast<uint8_t>(config.canopen.right_node);
        sim_left_ = std::make_unique<canopen::SimulatedDrive>(*drive_bus_left_, sl);
        sim_right_ = std::make_unique<canopen::SimulatedDrive>(*drive_bus_right_, sr);
    } else {
        can::SocketCanOptions so;
        so.interface = config.can.interface;
        auto bus = std::make_unique<can::SocketCanBus>(so);
        if (const int err = bus->open(); err < 0) {
            *why = "can.interface \"" + config.can.interface + "\": " + bus->last_error();
            return false;
        }
        master_bus_ = std::move(bus);
    }

    canopen::DriveOptions d;
    d.scale.counts_per_unit = config.canopen.counts_per_rev / (2.0 * std::numbers::pi); // wheel radians
    d.heartbeat_timeout_ns = static_cast<int64_t>(config.canopen.heartbeat_timeout_ms) * kNsPerMs;
    d.profile_acceleration = config.agv.wheel_acceleration_radps2;
    d.quick_stop_deceleration = config.agv.wheel_quick_stop_radps2;
    d.node = static_cast<uint8_t>(config.canopen.left_node);
    if (!d.valid(why)) {
        *why = "canopen: " + *why;
        return false;
    }
    left_ = std::make_unique<canopen::Cia402Drive>(*master_bus_, d);
    d.node = static_cast<uint8_t>(config.canopen.right_node);
    right_ = std::make_unique<canopen::Cia402Drive>(*master_bus_, d);

    std::unique_ptr<GpioEstop> gpio_estop;
    if (!open_gpio_estop(config, &gpio_, &gpio_estop, why)) {
        return false;
    }
    if (gpio_estop) {
        estop_line_name_ = "estop";
        reset_line_name_ = config.gpio.reset_line.empty() ? "" : "reset";
        gpio_estop_ = gpio_estop.get();
        estop_ = std::move(gpio_estop);
    } else {
        auto sim = std::make_unique<canopen::SimulatedEstop>();
        sim_estop_ = sim.get();
        estop_ = std::move(sim);
    }
    canopen::SupervisorOptions so;
    so.command_timeout_ns = static_cast<int64_t>(config.canopen.command_timeout_ms) * kNsPerMs;
    supervisor_ = std::make_unique<canopen::SafetySupervisor>(
        std::vector<canopen::Cia402Drive*> {left_.get(), right_.get()}, estop_.get(), so);
    canopen::MasterOptions mo;
    mo.sync_period_ns = static_cast<int64_t>(config.canopen.sync_period_ms) * kNsPerMs;
    master_ = std::make_unique<canopen::CanopenMaster>(*master_bus_, mo);
    master_->add(*left_);
    master_->add(*right_);
    master_->set_supervisor(supervisor_.get(), estop_.get());
    return true;
}

void WheelDrives::start()
{
    if (running_ || !master_) {
        return;
    }
    stop_.store(false);
    running_ = true;
    thread_ = std::thread([this] { loop(); });
}

void WheelDrives::stop()
{
    if (!running_) {
        return;
    }
    stop_.store(true);
    thread_.join();
    running_ = false;
    commands_.close();
    odometry_.close();
}

bool WheelDrives::command(const WheelCommand& c)
{
    return commands_.try_push(c);
}

void WheelDrives::press_estop(int64_t t_ns)
{
    if (sim_estop_ != nullptr) {
        sim_estop_->press(t_ns);
    } else if (auto* sim = dynamic_cast<SimGpioLines*>(gpio_.get())) {
        const bool active_low = sim->line(0).active_low;
        (void)sim->inject(estop_line_name_, !active_low);
    }
}

void WheelDrives::release_estop(int64_t t_ns)
{
    if (sim_estop_ != nullptr) {
        sim_estop_->release(t_ns);
    } else if (auto* sim = dynamic_cast<SimGpioLines*>(gpio_.get())) {
        const bool active_low = sim->line(0).active_low;
        (void)sim->inject(estop_line_name_, active_low);
    }
}

void WheelDrives::request_reset()
{
    reset_requests_.fetch_add(1, std::memory_order_acq_rel);
}

void WheelDrives::press_reset_button()
{
    auto* sim = dynamic_cast<SimGpioLines*>(gpio_.get());
    if (sim == nullptr || reset_line_name_.empty()) {
        return;
    }
    const bool active_low = sim->line(sim->find(reset_line_name_)).active_low;
    (void)sim->inject(reset_line_name_, !active_low);
    (void)sim->inject(reset_line_name_, active_low);
}

bool WheelDrives::estop_pressed() const
{
    return estop_ && estop_->pressed();
}

std::size_t WheelDrives::drain_odometry(std::span<OdometrySample> out)
{
    std::size_t n = 0;
    while (n < out.size()) {
        std::optional<OdometrySample> s = odometry_.pop_wait(std::chrono::milliseconds(0));
        if (!s) {
            break;
        }
        out[n++] = *s;
    }
    return n;
}

void WheelDrives::publish(int64_t now_ns)
{
    std::lock_guard lock(snapshot_mutex_);
    snapshot_.left_state = left_->state();
    snapshot_.right_state = right_->state();
    snapshot_.measured = {left_->velocity(), right_->velocity()};
    snapshot_.configured = left_->configured() && right_->configured();
    snapshot_.tripped = supervisor_->tripped();
    snapshot_.reason = supervisor_->reason();
    snapshot_.awaiting_reset = latched_.load(std::memory_order_acquire) && !estop_->pressed();
    snapshot_.can = master_bus_->counters();
    snapshot_.left = left_->counters();
    snapshot_.right = right_->counters();
    snapshot_.supervisor = supervisor_->counters();
    if (gpio_) {
        snapshot_.gpio = gpio_->counters();
    }
    (void)now_ns;
}

void WheelDrives::loop()
{
    int64_t now = can::monotonic_ns();
    left_->configure(now);
    right_->configure(now);
    bool enabled = false;
    bool have_target = false;
    bool target_dirty = false;
    WheelSpeeds target;
    uint64_t commands = 0;
    int64_t next_snapshot = now;
    int64_t last_feedback_tpdo = 0;
    uint64_t resets_seen = 0; // request_reset() calls and button presses handled
    uint64_t estop_trips_seen = 0;
    bool estop_latched = false;
    uint64_t resets = 0;
    uint64_t resets_refused = 0;
    while (!stop_.load(std::memory_order_acquire)) {
        now = can::monotonic_ns();
        if (simulated_) {
            sim_left_->step(now);
            sim_right_->step(now);
        }
        while (std::optional<WheelCommand> c = commands_.pop_wait(std::chrono::milliseconds(0))) {
            target = wheel_speeds(c->v_mps, c->omega_radps, wheel_radius_m_, track_m_);
            have_target = true;
            target_dirty = true;
            ++commands;
            supervisor_->feed(now);
        }
        const bool configured = left_->configured() && right_->configured();
        if (configured && !enabled) {
            // Refused while the supervisor holds the drives (an e-stop pressed at start); the reset
            // below then enables them.
            (void)left_->enable();
            (void)right_->enable();
            enabled = true;
        }
        // An operator reset: a request or a press of the reset button since the last pass.
        const uint64_t reset_total = reset_requests_.load(std::memory_order_acquire) +
            (gpio_estop_ != nullptr ? gpio_estop_->reset_presses() : 0);
        const bool reset_asked = reset_total != resets_seen;
        resets_seen = reset_total;
        // A trip holds until its cause is gone. Any e-stop press (even one that came after a command
        // timeout had already stopped the drives) latches until the operator's reset with the e-stop
        // released; the other trips clear on the next command.
        const uint64_t estop_trips = supervisor_->counters().estop_trips;
        if (estop_trips != estop_trips_seen) {
            estop_trips_seen = estop_trips;
            estop_latched = true;
        }
        if (estop_latched) {
            if (reset_asked && (!supervisor_->tripped() || supervisor_->reset(now) == 0) && !estop_->pressed()) {
                estop_latched = false;
                (void)left_->enable(); // the supervisor is reset: not held
                (void)right_->enable();
                ++resets;
            } else if (reset_asked) {
                ++resets_refused; // the e-stop is still pressed
            }
        } else if (supervisor_->tripped() && target_dirty && supervisor_->reset(now) == 0) {
            (void)left_->enable();
            (void)right_->enable();
        } else if (reset_asked) {
            ++resets_refused; // nothing to clear
        }
        latched_.store(estop_latched, std::memory_order_release);
        const bool operational = left_->state() == canopen::DriveState::OperationEnabled &&
            right_->state() == canopen::DriveState::OperationEnabled;
        if (have_target && target_dirty && operational && !supervisor_->tripped() && !estop_latched) {
            left_->set_velocity(target.left_radps);
            right_->set_velocity(target.right_radps);
            target_dirty = false;
            std::lock_guard lock(snapshot_mutex_);
            snapshot_.target = target;
        }
        master_->spin_once(kLoopWaitMs);
        const uint64_t tpdo = left_->counters().tpdo;
        if (publish_odometry_ && configured && tpdo != static_cast<uint64_t>(last_feedback_tpdo)) {
            last_feedback_tpdo = static_cast<int64_t>(tpdo);
            (void)odometry_.try_push(
                body_speeds(now, {left_->velocity(), right_->velocity()}, wheel_radius_m_, track_m_));
        }
        if (now >= next_snapshot) {
            publish(now);
            std::lock_guard lock(snapshot_mutex_);
            snapshot_.commands = commands;
            snapshot_.resets = resets;
            snapshot_.resets_refused = resets_refused;
            next_snapshot = now + kSnapshotPeriodNs;
        }
    }
    // Commands that came after the last pass are taken (and counted) but not applied: the drives stop.
    while (commands_.pop_wait(std::chrono::milliseconds(0))) {
        ++commands;
    }
    // Leave the drives in a safe state: quick stop both and get the frames on the wire.
    left_->quick_stop();
    right_->quick_stop();
    const int64_t until = can::monotonic_ns() + kShutdownSpinNs;
    while ((now = can::monotonic_ns()) < until) {
        if (simulated_) {
            sim_left_->step(now);
            sim_right_->step(now);
        }
        master_->spin_once(kLoopWaitMs);
    }
    publish(now);
    std::lock_guard lock(snapshot_mutex_);
    snapshot_.commands = commands;
    snapshot_.resets = resets;
    snapshot_.resets_refused = resets_refused;
}

WheelDrivesSnapshot WheelDrives::snapshot() const
{
    std::lock_guard lock(snapshot_mutex_);
    return snapshot_;
}

nlohmann::json WheelDrives::report() const
{
    const WheelDrivesSnapshot s = snapshot();
    return {{"bus", simulated_ ? "sim" : "socketcan"}, {"configured", s.configured},
        {"left_state", canopen::to_string(s.left_state)}, {"right_state", canopen::to_string(s.right_state)},
        {"tripped", s.tripped}, {"stop_reason", canopen::to_string(s.reason)}, {"awaiting_reset", s.awaiting_reset},
        {"resets", s.resets}, {"resets_refused", s.resets_refused}, {"commands", s.commands},
        {"commands_refused", refused()}, {"odometry_refused", odometry_refused()},
        {"target_radps", {s.target.left_radps, s.target.right_radps}},
        {"measured_radps", {s.measured.left_radps, s.measured.right_radps}}, {"can", can::format_counters(s.can)},
        {"left", canopen::format_counters(s.left)}, {"right", canopen::format_counters(s.right)},
        {"supervisor", canopen::format_counters(s.supervisor)}, {"gpio_estop", gpio_ ? "line" : "simulated"},
        {"gpio", gpio_ ? format_counters(s.gpio) : ""}, {"reset_button", !reset_line_name_.empty()}};
}

std::string WheelDrives::status_text() const
{
    const WheelDrivesSnapshot s = snapshot();
    char text[160];
    std::snprintf(text, sizeof text, "drives %s/%s%s%s%s, can tx=%llu rx=%llu busoff=%llu, sdo_timeouts=%llu",
        short_state(s.left_state), short_state(s.right_state), s.tripped ? " stop:" : "",
        s.tripped ? canopen::to_string(s.reason) : "", s.awaiting_reset ? " (awaiting reset)" : "",
        static_cast<unsigned long long>(s.can.tx_frames), static_cast<unsigned long long>(s.can.rx_frames),
        static_cast<unsigned long long>(s.can.bus_off),
        static_cast<unsigned long long>(s.left.sdo_timeouts) + static_cast<unsigned long long>(s.right.sdo_timeouts));
    return text;
}

} // namespace ocellus
