#include "actuators/head_drives.h"

#include "can/virtual_can.h"

#include <cerrno>
#include <cmath>
#include <cstdio>

namespace ocellus {

namespace {
using head::Axis;
using head::index;
using head::kAxisCount;

constexpr std::size_t kSimBusQueueFrames = 1024;
constexpr double kSimVelocityHeadroom = 1.2; // the simulated drive's hard velocity limit over the joint's
constexpr int8_t kHomingMethodNegative = 17; // CiA 402: negative limit switch, no index pulse
constexpr int8_t kHomingMethodPositive = 18;
constexpr double kHomingSpeedFraction = 0.25; // drive homing speed over the joint's maximum velocity

// The master receives every drive's TPDOs and heartbeats: a deep receive queue. Transmit queues stay
// at their default depth (the virtual bus scans them on every send).
can::VirtualCanOptions master_bus_options()
{
    can::VirtualCanOptions o;
    o.rx_queue_frames = kSimBusQueueFrames;
    return o;
}

Axis axis_at(std::size_t i)
{
    return static_cast<Axis>(i);
}
} // namespace

bool HeadDrivesOptions::valid(std::string* why) const
{
    if (!motion.valid(why)) {
        return false;
    }
    if (!simulated && bus == nullptr) {
        *why = "a head on real drives needs a CAN bus";
        return false;
    }
    if (sync_period_ns <= 0 || heartbeat_timeout_ns <= sync_period_ns) {
        *why = "the SYNC period must be positive and below the heartbeat timeout";
        return false;
    }
    if (!(drive_acceleration_factor >= 1.0 && quick_stop_factor >= 1.0)) {
        *why = "the drives' acceleration and quick-stop factors must be at least 1";
        return false;
    }
    return true;
}

canopen::SimDriveOptions sim_drive_options(const HeadDrivesOptions& options, Axis axis)
{
    const std::size_t i = index(axis);
    const head::JointSpec& j = options.motion.model.joints[i];
    canopen::SimDriveOptions so;
    so.node = static_cast<uint8_t>(j.node);
    so.max_velocity_counts_s = kSimVelocityHeadroom * j.max_velocity * j.counts_per_unit;
    so.max_acceleration_counts_s2 = options.quick_stop_factor * j.max_acceleration * j.counts_per_unit;
    so.home_switch_counts =
        static_cast<int32_t>(std::lround((j.home_position - options.sim_start[i]) * j.counts_per_unit));
    so.following_error_window_counts = static_cast<uint32_t>(0.05 * j.counts_per_unit + 100);
    return so;
}

double sim_joint_position(const HeadDrivesOptions& options, Axis axis, double physical_counts)
{
    const std::size_t i = index(axis);
    return options.sim_start[i] + physical_counts / options.motion.model.joints[i].counts_per_unit;
}

HeadDrives::HeadDrives() = default;
HeadDrives::~HeadDrives() = default;

bool HeadDrives::configure(const HeadDrivesOptions& options, int64_t now_ns, std::string* why)
{
    if (!options.valid(why)) {
        return false;
    }
    // A second configure starts afresh: the users of the bus go before the bus, the buses before the hub.
    master_.reset();
    supervisor_.reset();
    for (std::size_t i = 0; i < kAxisCount; ++i) {
        drives_[i].reset();
        sims_[i].reset();
        sim_buses_[i].reset();
    }
    master_bus_.reset();
    hub_.reset();
    switches_ = {};
    last_counts_ = {};
    last_kind_ = {};
    homing_request_ = {};
    last_mode_ = {};
    reset_statuswords_ = {};
    enabled_ = false;
    homing_started_ = false;
    clear_pending_ = false;
    shut_down_ = false;
    counters_ = {};
    options_ = options;
    head::HeadMotionParams mp = options.motion;
    if (options.compensate_feedback_delay) {
        mp.feedback_delay_s = static_cast<double>(options.sync_period_ns) * 1e-9;
    }
    if (!motion_.configure(mp, why)) {
        return false;
    }
    const head::HeadModel& model = options.motion.model;
    if (options.simulated) {
        hub_ = std::make_unique<can::VirtualCanHub>("head0");
        master_bus_ = std::make_unique<can::VirtualCanBus>(*hub_, master_bus_options());
        bus_ = master_bus_.get();
    } else {
        bus_ = options.bus;
    }
    std::vector<canopen::Cia402Drive*> all;
    for (std::size_t i = 0; i < kAxisCount; ++i) {
        const head::JointSpec& j = model.joints[i];
        if (!j.present) {
            continue;
        }
        canopen::DriveOptions d;
        d.node = static_cast<uint8_t>(j.node);
        d.scale.counts_per_unit = j.counts_per_unit;
        d.heartbeat_timeout_ns = options.heartbeat_timeout_ns;
        d.profile_velocity = j.max_velocity;
        d.profile_acceleration = options.drive_acceleration_factor * j.max_acceleration;
        d.quick_stop_deceleration = options.quick_stop_factor * j.max_acceleration;
        d.homing_speed = kHomingSpeedFraction * j.max_velocity;
        if (!d.valid(why)) {
            *why = std::string(head::to_string(axis_at(i))) + ": " + *why;
            return false;
        }
        if (options.simulated) {
            sim_buses_[i] = std::make_unique<can::VirtualCanBus>(*hub_);
            sims_[i] =
                std::make_unique<canopen::SimulatedDrive>(*sim_buses_[i], sim_drive_options(options, axis_at(i)));
        }
        drives_[i] = std::make_unique<canopen::Cia402Drive>(*bus_, d);
        all.push_back(drives_[i].get());
    }
    canopen::SupervisorOptions so;
    so.command_timeout_ns = 0; // the head holds position on its own; no command stream to watch
    estop_ = options.estop != nullptr ? options.estop : &sim_estop_;
    supervisor_ = std::make_unique<canopen::SafetySupervisor>(all, estop_, so);
    canopen::MasterOptions mo;
    mo.sync_period_ns = options.sync_period_ns;
    master_ = std::make_unique<canopen::CanopenMaster>(*bus_, mo);
    for (canopen::Cia402Drive* d : all) {
        master_->add(*d);
        d->configure(now_ns);
    }
    master_->set_supervisor(supervisor_.get(), estop_);
    next_control_ns_ = now_ns;
    return true;
}

double HeadDrives::sim_true_position(Axis axis) const
{
    const std::size_t i = index(axis);
    if (!sims_[i]) {
        return NAN;
    }
    return sim_joint_position(options_, axis, sims_[i]->physical_counts());
}

bool HeadDrives::ready() const
{
    bool any = false;
    for (const auto& d : drives_) {
        if (d) {
            any = true;
            if (!d->configured() || d->state() != canopen::DriveState::OperationEnabled) {
                return false;
            }
        }
    }
    return any;
}

canopen::StopReason HeadDrives::stop_reason() const
{
    return supervisor_ ? supervisor_->reason() : canopen::StopReason::None;
}

head::JointVector HeadDrives::positions() const
{
    head::JointVector q {};
    for (std::size_t i = 0; i < kAxisCount; ++i) {
        if (drives_[i]) {
            q[i] = motion_.axis(axis_at(i)).position();
        }
    }
    return q;
}

void HeadDrives::press_estop(int64_t t_ns)
{
    sim_estop_.press(t_ns);
}

void HeadDrives::release_estop(int64_t t_ns)
{
    sim_estop_.release(t_ns);
}

void HeadDrives::shutdown()
{
    shut_down_ = true;
    for (auto& d : drives_) {
        if (d) {
            (void)d->quick_stop();
        }
    }
}

int HeadDrives::reset(int64_t now_ns)
{
    if (!supervisor_ || shut_down_) {
        return -EBUSY;
    }
    if (supervisor_->tripped() && supervisor_->reset(now_ns) != 0) {
        return -EBUSY;
    }
    for (std::size_t i = 0; i < kAxisCount; ++i) {
        if (canopen::Cia402Drive* d = drives_[i].get()) {
            if (d->state() == canopen::DriveState::Fault) {
                d->fault_reset();
            }
            (void)d->enable(); // the supervisor was reset above: not held
            reset_statuswords_[i] = d->statuswords();
        }
    }
    clear_pending_ = true;
    last_kind_.fill(0xFF); // send every set-point again after the stop
    return 0;
}

void HeadDrives::step(int64_t now_ns)
{
    ++counters_.steps;
    for (auto& s : sims_) {
        if (s) {
            s->step(now_ns);
        }
    }
    master_->step(now_ns);
    if (now_ns >= next_control_ns_) {
        next_control_ns_ += options_.sync_period_ns;
        if (next_control_ns_ <= now_ns) {
            next_control_ns_ = now_ns + options_.sync_period_ns;
        }
        control(now_ns);
    }
}

void HeadDrives::control(int64_t now_ns)
{
    bool configured = true;
    for (auto& d : drives_) {
        if (d && !d->configured()) {
            configured = false;
        }
    }
    if (!configured || shut_down_) {
        return;
    }
    if (!enabled_) {
        // Refused while the supervisor holds the drives (an e-stop pressed at start); reset() then
        // enables them.
        for (auto& d : drives_) {
            if (d) {
                (void)d->enable();
            }
        }
        enabled_ = true;
    }
    const bool all_enabled = ready();
    if (!homing_started_ && all_enabled) {
        homing_started_ = true;
        if (options_.home_at_start) {
            (void)motion_.home_all(now_ns);
        }
    }
    // The axes leave Fault on a statusword that is newer than the reset and answers the drive's last
    // command: a TPDO from before either may still report Operation Enabled for a drive that the stop
    // has already reached, or that the command is about to take out of it.
    bool fresh = true;
    for (std::size_t i = 0; i < kAxisCount; ++i) {
        if (drives_[i] && (drives_[i]->statuswords() <= reset_statuswords_[i] || !drives_[i]->command_confirmed())) {
            fresh = false;
        }
    }
    if (clear_pending_ && all_enabled && fresh) {
        clear_pending_ = false;
        motion_.clear_faults(now_ns);
    }
    ++counters_.control_cycles;
    bool drive_fault = false;
    for (std::size_t i = 0; i < kAxisCount; ++i) {
        canopen::Cia402Drive* d = drives_[i].get();
        if (!d) {
            continue;
        }
        const head::JointSpec& j = options_.motion.model.joints[i];
        head::AxisController& ax = motion_.axis(axis_at(i));
        if (sims_[i] && !options_.switches_from_owner) {
            const double truth = sim_true_position(axis_at(i));
            SwitchLevels& s = switches_[i];
            s.home =
                !j.home_line.empty() && (j.home_direction < 0 ? truth <= j.home_position : truth >= j.home_position);
            s.limit_positive = truth >= j.max + options_.sim_limit_margin;
            s.limit_negative = truth <= j.min - options_.sim_limit_margin;
        }
        head::AxisFeedback fb;
        fb.t_ns = now_ns;
        fb.encoder = d->position();
        fb.velocity = d->velocity();
        fb.home_switch = switches_[i].home;
        fb.limit_positive = switches_[i].limit_positive;
        fb.limit_negative = switches_[i].limit_negative;
        fb.drive_homing_attained = d->homing_attained();
        fb.drive_homing_error = d->homing_failed() ||
            (d->mode() == canopen::OperationMode::Homing && (d->statusword() & canopen::sw::kHomingError) != 0);
        // A trip stops every drive at once: the axes fault now, not when the drives' feedback shows it.
        fb.drive_operational = d->state() == canopen::DriveState::OperationEnabled && !supervisor_->tripped();
        if (d->state() == canopen::DriveState::Fault || d->state() == canopen::DriveState::FaultReactionActive) {
            drive_fault = true;
        }
        if (homing_request_[i]) {
            const int rc = d->home(j.home_direction < 0 ? kHomingMethodNegative : kHomingMethodPositive);
            if (rc == 0) {
                homing_request_[i] = false;
                last_kind_[i] = static_cast<uint8_t>(head::AxisCommand::Kind::StartDriveHoming);
            } else if (rc != -EBUSY) {
                homing_request_[i] = false;
                ++counters_.command_errors;
            }
        }
        const head::AxisCommand c = ax.step(fb);
        if (ax.mode() == head::AxisMode::Fault && last_mode_[i] != head::AxisMode::Fault) {
            ++counters_.faults;
        }
        last_mode_[i] = ax.mode();
        apply(axis_at(i), c);
    }
    // One drive in fault stops the whole head: quick stop on every other drive.
    if (drive_fault && !supervisor_->tripped()) {
        for (auto& d : drives_) {
            if (d && d->state() == canopen::DriveState::OperationEnabled) {
                (void)d->quick_stop();
            }
        }
    }
}

void HeadDrives::apply(Axis axis, const head::AxisCommand& c)
{
    using K = head::AxisCommand::Kind;
    const std::size_t i = index(axis);
    canopen::Cia402Drive* d = drives_[i].get();
    const uint8_t kind = static_cast<uint8_t>(c.kind);
    int rc = 0;
    switch (c.kind) {
    case K::None: return;
    case K::StartDriveHoming: homing_request_[i] = true; return;
    case K::Velocity:
    case K::Position: {
        const int32_t counts = d->options().scale.to_counts(c.value);
        if (kind == last_kind_[i] && counts == last_counts_[i]) {
            return;
        }
        rc = c.kind == K::Velocity ? d->set_velocity(c.value) : d->move_to(c.value);
        last_counts_[i] = counts;
        last_kind_[i] = kind;
        ++counters_.drive_commands;
        break;
    }
    }
    if (rc != 0) {
        ++counters_.command_errors;
    }
}

std::string HeadDrives::config_error() const
{
    for (const auto& d : drives_) {
        if (d && d->config_failed()) {
            return d->last_error();
        }
    }
    return {};
}

std::string HeadDrives::status_text() const
{
    int present = 0, homed = 0, faulted = 0;
    for (std::size_t i = 0; i < kAxisCount; ++i) {
        if (drives_[i]) {
            ++present;
            homed += motion_.axis(axis_at(i)).homed() ? 1 : 0;
            faulted += motion_.axis(axis_at(i)).mode() == head::AxisMode::Fault ? 1 : 0;
        }
    }
    char text[160];
    std::snprintf(text, sizeof text, "head %d joints, %d homed, %d faulted%s%s", present, homed, faulted,
        tripped() ? ", stop: " : "", tripped() ? canopen::to_string(stop_reason()) : "");
    const std::string error = config_error();
    return error.empty() ? std::string(text) : std::string(text) + "; " + error;
}

} // namespace ocellus
