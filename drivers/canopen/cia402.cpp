#include "canopen/cia402.h"

#include "common/counter_text.h"

#include <cerrno>
#include <cmath>
#include <cstdio>
#include <limits>
#include <utility>

namespace ocellus::canopen {

namespace {

constexpr int64_t kRpdoRefreshNs = 50'000'000; // resend the command set-point at least this often
constexpr uint8_t kTransmitOnSync = 1;
constexpr uint8_t kEventDriven = 255;

uint32_t to_u32_counts(const UnitScale& s, double units)
{
    return static_cast<uint32_t>(std::abs(s.to_counts(units)));
}

} // namespace

const char* to_string(DriveState s)
{
    switch (s) {
    case DriveState::NotReadyToSwitchOn: return "not ready to switch on";
    case DriveState::SwitchOnDisabled: return "switch on disabled";
    case DriveState::ReadyToSwitchOn: return "ready to switch on";
    case DriveState::SwitchedOn: return "switched on";
    case DriveState::OperationEnabled: return "operation enabled";
    case DriveState::QuickStopActive: return "quick stop active";
    case DriveState::FaultReactionActive: return "fault reaction active";
    case DriveState::Fault: return "fault";
    case DriveState::Unknown: return "unknown";
    }
    return "?";
}

const char* to_string(OperationMode m)
{
    switch (m) {
    case OperationMode::None: return "none";
    case OperationMode::ProfilePosition: return "profile position";
    case OperationMode::ProfileVelocity: return "profile velocity";
    case OperationMode::Homing: return "homing";
    }
    return "?";
}

DriveState decode_statusword(uint16_t s)
{
    if ((s & 0x4F) == 0x00) {
        return DriveState::NotReadyToSwitchOn;
    }
    if ((s & 0x4F) == 0x40) {
        return DriveState::SwitchOnDisabled;
    }
    if ((s & 0x6F) == 0x21) {
        return DriveState::ReadyToSwitchOn;
    }
    if ((s & 0x6F) == 0x23) {
        return DriveState::SwitchedOn;
    }
    if ((s & 0x6F) == 0x27) {
        return DriveState::OperationEnabled;
    }
    if ((s & 0x6F) == 0x07) {
        return DriveState::QuickStopActive;
    }
    if ((s & 0x4F) == 0x0F) {
        return DriveState::FaultReactionActive;
    }
    if ((s & 0x4F) == 0x08) {
        return DriveState::Fault;
    }
    return DriveState::Unknown;
}

uint16_t state_bits(DriveState s)
{
    switch (s) {
    case DriveState::NotReadyToSwitchOn: return 0x0000;
    case DriveState::SwitchOnDisabled: return 0x0040;
    case DriveState::ReadyToSwitchOn: return 0x0021;
    case DriveState::SwitchedOn: return 0x0023;
    case DriveState::OperationEnabled: return 0x0027;
    case DriveState::QuickStopActive: return 0x0007;
    case DriveState::FaultReactionActive: return 0x000F;
    case DriveState::Fault: return 0x0008;
    case DriveState::Unknown: return 0x0000;
    }
    return 0;
}

uint16_t next_controlword(DriveState state, bool enable, uint16_t previous, bool* done)
{
    *done = false;
    switch (state) {
    case DriveState::Fault: return cw::kFaultReset;
    case DriveState::NotReadyToSwitchOn:
    case DriveState::FaultReactionActive:
    case DriveState::Unknown: return previous;
    case DriveState::QuickStopActive: return cw::kDisableVoltage;
    case DriveState::SwitchOnDisabled: *done = !enable; return enable ? cw::kShutdown : cw::kDisableVoltage;
    case DriveState::ReadyToSwitchOn: return enable ? cw::kSwitchOn : cw::kDisableVoltage;
    case DriveState::SwitchedOn: return enable ? cw::kEnableOperation : cw::kDisableVoltage;
    case DriveState::OperationEnabled: *done = enable; return enable ? cw::kEnableOperation : cw::kDisableVoltage;
    }
    return previous;
}

DriveState apply_controlword(DriveState state, uint16_t c, uint16_t previous)
{
    const bool fault_reset_edge = (c & 0x80) != 0 && (previous & 0x80) == 0;
    if (state == DriveState::Fault) {
        return fault_reset_edge ? DriveState::SwitchOnDisabled : state;
    }
    if (state == DriveState::NotReadyToSwitchOn || state == DriveState::FaultReactionActive ||
        state == DriveState::Unknown) {
        return state;
    }
    if (c & 0x80) {
        return state; // fault reset outside Fault: no transition
    }
    const bool disable_voltage = (c & 0x02) == 0;
    const bool quick_stop = (c & 0x06) == 0x02;
    const bool shutdown = (c & 0x07) == 0x06;
    const bool switch_on = (c & 0x0F) == 0x07;
    const bool enable_op = (c & 0x0F) == 0x0F;
    switch (state) {
    case DriveState::SwitchOnDisabled: return shutdown ? DriveState::ReadyToSwitchOn : state; // 2
    case DriveState::ReadyToSwitchOn:
        if (disable_voltage || quick_stop) {
            return DriveState::SwitchOnDisabled; // 7
        }
        return switch_on || enable_op ? DriveState::SwitchedOn : state; // 3
    case DriveState::SwitchedOn:
        if (disable_voltage || quick_stop) {
            return DriveState::SwitchOnDisabled; // 10
        }
        if (shutdown) {
            return DriveState::ReadyToSwitchOn; // 6
        }
        return enable_op ? DriveState::OperationEnabled : state; // 4
    case DriveState::OperationEnabled:
        if (disable_voltage) {
            return DriveState::SwitchOnDisabled; // 9
        }
        if (quick_stop) {
            return DriveState::QuickStopActive; // 11
        }
        if (shutdown) {
            return DriveState::ReadyToSwitchOn; // 8
        }
        return switch_on ? DriveState::SwitchedOn : state; // 5
    case DriveState::QuickStopActive:
        if (disable_voltage) {
            return DriveState::SwitchOnDisabled; // 12
        }
        return enable_op ? DriveState::OperationEnabled : state; // 16
    default: return state;
    }
}

bool UnitScale::valid(std::string* why) const
{
    if (!(std::isfinite(counts_per_unit) && counts_per_unit > 0)) {
        if (why) {
            *why = "counts_per_unit must be a positive finite number";
        }
        return false;
    }
    return true;
}

int32_t UnitScale::to_counts(double units) const
{
    const double c = std::round(units * counts_per_unit);
    if (!(c == c)) {
        return 0;
    }
    if (c >= static_cast<double>(std::numeric_limits<int32_t>::max())) {
        return std::numeric_limits<int32_t>::max();
    }
    if (c <= static_cast<double>(std::numeric_limits<int32_t>::min())) {
        return std::numeric_limits<int32_t>::min();
    }
    return static_cast<int32_t>(c);
}

double UnitScale::to_units(int32_t counts) const
{
    return static_cast<double>(counts) / counts_per_unit;
}

PdoMapping default_rpdo1(uint8_t node)
{
    PdoMapping m;
    m.cob_id = kRpdoBase[0] + node;
    m.add(od::kControlword, 0, 16);
    m.add(od::kTargetPosition, 0, 32);
    m.add(od::kModesOfOperation, 0, 8);
    return m;
}

PdoMapping default_rpdo2(uint8_t node)
{
    PdoMapping m;
    m.cob_id = kRpdoBase[1] + node;
    m.add(od::kTargetVelocity, 0, 32);
    return m;
}

PdoMapping default_tpdo1(uint8_t node)
{
    PdoMapping m;
    m.cob_id = kTpdoBase[0] + node;
    m.add(od::kStatusword, 0, 16);
    m.add(od::kPositionActual, 0, 32);
    m.add(od::kModesDisplay, 0, 8);
    return m;
}

PdoMapping default_tpdo2(uint8_t node)
{
    PdoMapping m;
    m.cob_id = kTpdoBase[1] + node;
    m.add(od::kVelocityActual, 0, 32);
    m.add(od::kErrorCode, 0, 16);
    return m;
}

bool DriveOptions::valid(std::string* why) const
{
    auto fail = [&](const std::string& reason) {
        if (why) {
            *why = reason;
        }
        return false;
    };
    if (node < 1 || node > kMaxNode) {
        return fail("node id must be 1..127");
    }
    if (!scale.valid(why)) {
        return false;
    }
    if (sdo_timeout_ns <= 0 || heartbeat_timeout_ns <= 0) {
        return fail("SDO and heartbeat timeouts must be positive");
    }
    if (sdo_retries < 0 || sdo_retries > kMaxSdoRetries) {
        return fail("SDO retries must be 0.." + std::to_string(kMaxSdoRetries));
    }
    if (heartbeat_period_ms == 0 || static_cast<int64_t>(heartbeat_period_ms) * 1000000 >= heartbeat_timeout_ns) {
        return fail("heartbeat period must be positive and below the heartbeat timeout");
    }
    for (const double v : {profile_velocity, profile_acceleration, quick_stop_deceleration, homing_speed}) {
        if (!(std::isfinite(v) && v > 0)) {
            return fail("profile velocity, accelerations and homing speed must be positive");
        }
    }
    for (const PdoMapping* m : {&rpdo1, &rpdo2, &tpdo1, &tpdo2}) {
        std::string reason;
        if (m->cob_id != 0 && !m->valid(&reason)) {
            return fail(reason);
        }
    }
    return true;
}

Cia402Drive::Cia402Drive(can::CanBus& bus, DriveOptions options) :
    bus_(bus), options_(options), sdo_(options_.node, 256, options_.sdo_timeout_ns)
{
    if (options_.rpdo1.cob_id == 0) {
        options_.rpdo1 = default_rpdo1(options_.node);
    }
    if (options_.rpdo2.cob_id == 0) {
        options_.rpdo2 = default_rpdo2(options_.node);
    }
    if (options_.tpdo1.cob_id == 0) {
        options_.tpdo1 = default_tpdo1(options_.node);
    }
    if (options_.tpdo2.cob_id == 0) {
        options_.tpdo2 = default_tpdo2(options_.node);
    }
    heartbeat_.node = options_.node;
    heartbeat_.timeout_ns = options_.heartbeat_timeout_ns;
}

int Cia402Drive::configure(int64_t now_ns)
{
    std::string why;
    if (!options_.valid(&why)) {
        last_error_ = "drive " + std::to_string(options_.node) + ": " + why;
        phase_ = Phase::Failed;
        return -EINVAL;
    }
    const UnitScale& s = options_.scale;
    config_.clear();
    config_.push_back({od::kProducerHeartbeat, 0, options_.heartbeat_period_ms, 2});
    config_.push_back({od::kProfileVelocity, 0, to_u32_counts(s, options_.profile_velocity), 4});
    config_.push_back({od::kProfileAcceleration, 0, to_u32_counts(s, options_.profile_acceleration), 4});
    config_.push_back({od::kProfileDeceleration, 0, to_u32_counts(s, options_.profile_acceleration), 4});
    config_.push_back({od::kQuickStopDeceleration, 0, to_u32_counts(s, options_.quick_stop_deceleration), 4});
    config_.push_back({od::kHomingSpeeds, 1, to_u32_counts(s, options_.homing_speed), 4});
    config_.push_back({od::kHomingSpeeds, 2, to_u32_counts(s, options_.homing_speed / 4), 4});
    config_.push_back({od::kHomingAcceleration, 0, to_u32_counts(s, options_.profile_acceleration), 4});
    const struct {
        const PdoMapping* m;
        int n;
        bool tpdo;
        uint8_t type;
    } pdos[] = {{&options_.rpdo1, 0, false, kEventDriven}, {&options_.rpdo2, 1, false, kEventDriven},
        {&options_.tpdo1, 0, true, kTransmitOnSync}, {&options_.tpdo2, 1, true, kTransmitOnSync}};
    for (const auto& p : pdos) {
        for (const SdoWrite& w : pdo_config_writes(p.tpdo, p.n, *p.m, p.type)) {
            config_.push_back(w);
        }
    }
    config_next_ = 0;
    sdo_attempt_ = 0;
    sdo_.finish();
    phase_ = Phase::Configuring;
    const int rc = bus_.send(make_nmt(NmtCommand::EnterPreOperational, options_.node));
    heartbeat_.arm(now_ns);
    return rc == -ENETDOWN ? 0 : rc;
}

void Cia402Drive::run_config(int64_t now_ns)
{
    can::CanFrame out;
    switch (sdo_.status()) {
    case SdoClient::Status::Busy: return;
    case SdoClient::Status::TimedOut:
        if (sdo_attempt_ < options_.sdo_retries) {
            // The request or its answer was lost: the same expedited write again (idempotent).
            ++sdo_attempt_;
            ++counters_.sdo_retries;
            sdo_.finish();
            break;
        }
        [[fallthrough]];
    case SdoClient::Status::Aborted: {
        const SdoWrite& w = config_[config_next_];
        char where[32];
        (void)std::snprintf(where, sizeof where, "0x%04X:%u", w.index, w.sub);
        last_error_ = "drive " + std::to_string(options_.node) + ": configuring " + where + ": " +
            describe_sdo_abort(sdo_.abort_code());
        phase_ = Phase::Failed;
        sdo_.finish();
        return;
    }
    case SdoClient::Status::Done:
        sdo_.finish();
        ++config_next_;
        sdo_attempt_ = 0;
        break;
    case SdoClient::Status::Idle: break;
    }
    if (config_next_ == config_.size()) {
        bus_.send(make_nmt(NmtCommand::Start, options_.node));
        phase_ = Phase::Running;
        heartbeat_.arm(now_ns);
        rpdo_dirty_ = true;
        return;
    }
    const SdoWrite& w = config_[config_next_];
    if (sdo_.start_download_u32(w.index, w.sub, w.value, w.size, now_ns, &out) == 0) {
        bus_.send(out);
    }
}

void Cia402Drive::on_frame(const can::CanFrame& f, int64_t now_ns)
{
    now_ns_ = now_ns;
    can::CanFrame out;
    if (sdo_.on_frame(f, now_ns, &out)) {
        bus_.send(out);
        return;
    }
    if (heartbeat_.on_frame(f, now_ns)) {
        return;
    }
    Emcy e;
    if (f.id == kEmcyBase + options_.node && decode_emcy(f, &e)) {
        last_emcy_ = e;
        ++counters_.emcy;
        return;
    }
    for (const PdoMapping* m : {&options_.tpdo1, &options_.tpdo2}) {
        if (f.id != m->cob_id) {
            continue;
        }
        uint32_t values[PdoMapping::kMaxEntries];
        if (unpack_pdo(*m, f, values) != 0) {
            ++counters_.tpdo_bad;
            return;
        }
        ++counters_.tpdo;
        for (std::size_t i = 0; i < m->count; ++i) {
            const PdoEntry& en = m->entries[i];
            switch (en.index) {
            case od::kStatusword: {
                statusword_ = static_cast<uint16_t>(values[i]);
                ++statuswords_;
                const DriveState next = decode_statusword(statusword_);
                if (next == DriveState::Fault && state_ != DriveState::Fault) {
                    ++counters_.faults;
                }
                state_ = next;
                break;
            }
            case od::kPositionActual: position_counts_ = sign_extend(values[i], en.bits); break;
            case od::kVelocityActual: velocity_counts_ = sign_extend(values[i], en.bits); break;
            case od::kModesDisplay: mode_display_ = static_cast<int8_t>(values[i]); break;
            case od::kErrorCode: error_code_ = static_cast<uint16_t>(values[i]); break;
            default: break;
            }
        }
        if (pp_pending_ && (statusword_ & sw::kSetPointAck) &&
            mode_display_ == static_cast<int8_t>(OperationMode::ProfilePosition)) {
            pp_pending_ = false; // acknowledged: clear bit 4 on the next tick
            rpdo_dirty_ = true;
        }
        if (homing_pending_ && mode_display_ == static_cast<int8_t>(OperationMode::Homing) &&
            (statusword_ & (sw::kHomingAttained | sw::kHomingError))) {
            homing_pending_ = false;
            rpdo_dirty_ = true;
        }
        return;
    }
}

void Cia402Drive::send_rpdos(int64_t now_ns, const can::TxOptions& tx)
{
    for (const PdoMapping* m : {&options_.rpdo1, &options_.rpdo2}) {
        uint32_t values[PdoMapping::kMaxEntries] = {};
        for (std::size_t i = 0; i < m->count; ++i) {
            switch (m->entries[i].index) {
            case od::kControlword: values[i] = controlword_; break;
            case od::kTargetPosition: values[i] = static_cast<uint32_t>(target_position_); break;
            case od::kModesOfOperation: values[i] = static_cast<uint8_t>(static_cast<int8_t>(mode_)); break;
            case od::kTargetVelocity: values[i] = static_cast<uint32_t>(target_velocity_); break;
            default: break;
            }
        }
        can::CanFrame f;
        if (pack_pdo(*m, values, &f) == 0) {
            bus_.send(f, tx);
        }
    }
    last_rpdo_ns_ = now_ns;
    rpdo_dirty_ = false;
}

void Cia402Drive::tick(int64_t now_ns)
{
    now_ns_ = now_ns;
    ++ticks_;
    can::CanFrame out;
    if (sdo_.on_tick(now_ns, &out)) {
        bus_.send(out);
    }
    if (heartbeat_.check(now_ns) && heartbeat_.losses > counters_.heartbeat_losses) {
        counters_.heartbeat_losses = heartbeat_.losses;
    }
    if (phase_ == Phase::Configuring) {
        run_config(now_ns);
        return;
    }
    if (phase_ != Phase::Running) {
        return;
    }
    if (homing_method_pending_ && sdo_.status() == SdoClient::Status::TimedOut && sdo_attempt_ < options_.sdo_retries) {
        ++sdo_attempt_;
        ++counters_.sdo_retries;
        sdo_.finish();
        if (sdo_.start_download_u32(od::kHomingMethod, 0, static_cast<uint8_t>(homing_method_), 1, now_ns, &out) == 0) {
            bus_.send(out);
        }
    }
    if (homing_method_pending_ && sdo_.status() != SdoClient::Status::Busy) {
        homing_method_pending_ = false;
        if (sdo_.status() != SdoClient::Status::Done) {
            homing_pending_ = false;
            homing_failed_ = true;
            last_error_ = "drive " + std::to_string(options_.node) +
                ": writing the homing method: " + describe_sdo_abort(sdo_.abort_code());
        }
        sdo_.finish();
    }
    uint16_t next;
    if (want_fault_reset_ && state_ == DriveState::Fault) {
        next = (controlword_ & cw::kFaultReset) ? cw::kDisableVoltage : cw::kFaultReset; // rising edge
    } else if (quick_stopped_) {
        next = cw::kQuickStop;
    } else {
        if (state_ != DriveState::Fault) {
            want_fault_reset_ = false;
        }
        bool done = false;
        next = state_ == DriveState::Fault
            ? cw::kDisableVoltage
            : next_controlword(state_, want_enabled_, controlword_ & cw::kCommandMask, &done);
        if (state_ == DriveState::OperationEnabled && want_enabled_) {
            if (mode_ == OperationMode::ProfilePosition && pp_pending_) {
                next |= cw::kNewSetPoint | cw::kChangeImmediately;
            } else if (mode_ == OperationMode::Homing && homing_pending_ && !homing_method_pending_) {
                next |= cw::kStartHoming;
            }
        }
    }
    if (((next ^ controlword_) & cw::kCommandMask) != 0) {
        if (!quick_stopped_ && !command_confirmed()) {
            // Stepped from a state the drive may already have left: keep the command until its answer.
            next = static_cast<uint16_t>((next & ~cw::kCommandMask) | (controlword_ & cw::kCommandMask));
        } else {
            new_command(ticks_); // queued behind this step's SYNC
        }
    }
    if (next != controlword_) {
        controlword_ = next;
        rpdo_dirty_ = true;
    }
    if (rpdo_dirty_ || now_ns - last_rpdo_ns_ >= kRpdoRefreshNs) {
        send_rpdos(now_ns);
    }
}

void Cia402Drive::new_command(uint64_t tick)
{
    command_tick_ = tick;
    command_ns_ = now_ns_;
    answer_sync_sent_ = false;
}

void Cia402Drive::on_sync_sent()
{
    if (!answer_sync_sent_ && ticks_ != command_tick_) {
        answer_sync_sent_ = true;
        answer_mark_ = statuswords_;
    }
}

bool Cia402Drive::command_confirmed() const
{
    constexpr int64_t kSilentNs = 100'000'000;
    constexpr uint64_t kSilentTicks = 20;
    return (answer_sync_sent_ && statuswords_ > answer_mark_) ||
        (now_ns_ - command_ns_ >= kSilentNs && ticks_ - command_tick_ >= kSilentTicks);
}

int Cia402Drive::enable()
{
    if (held_) {
        last_error_ = "drive " + std::to_string(options_.node) + ": held in quick stop by the safety supervisor";
        return -EBUSY;
    }
    want_enabled_ = true;
    quick_stopped_ = false;
    return 0;
}

void Cia402Drive::disable()
{
    want_enabled_ = false;
    quick_stopped_ = false;
    pp_pending_ = homing_pending_ = homing_method_pending_ = false;
}

int Cia402Drive::move_to(double position)
{
    if (!std::isfinite(position)) {
        last_error_ = "drive " + std::to_string(options_.node) + ": move_to needs a finite position";
        return -EINVAL;
    }
    mode_ = OperationMode::ProfilePosition;
    target_position_ = options_.scale.to_counts(position);
    pp_pending_ = true;
    homing_pending_ = false;
    rpdo_dirty_ = true;
    return 0;
}

int Cia402Drive::set_velocity(double velocity)
{
    if (!std::isfinite(velocity)) {
        last_error_ = "drive " + std::to_string(options_.node) + ": set_velocity needs a finite velocity";
        return -EINVAL;
    }
    mode_ = OperationMode::ProfileVelocity;
    target_velocity_ = options_.scale.to_counts(velocity);
    pp_pending_ = homing_pending_ = false;
    rpdo_dirty_ = true;
    return 0;
}

int Cia402Drive::home(int8_t method)
{
    if (method < 1 || method > 35) {
        last_error_ = "drive " + std::to_string(options_.node) + ": homing method must be 1..35";
        return -EINVAL;
    }
    can::CanFrame out;
    if (phase_ != Phase::Running) {
        last_error_ = "drive " + std::to_string(options_.node) + ": not configured, homing not started";
        return -EBUSY;
    }
    const int rc = sdo_.start_download_u32(od::kHomingMethod, 0, static_cast<uint8_t>(method), 1, now_ns_, &out);
    if (rc != 0) {
        last_error_ = "drive " + std::to_string(options_.node) + ": SDO busy, homing not started";
        return rc;
    }
    bus_.send(out);
    mode_ = OperationMode::Homing;
    homing_method_ = method;
    sdo_attempt_ = 0;
    homing_pending_ = true;
    homing_method_pending_ = true;
    homing_failed_ = false;
    pp_pending_ = false;
    rpdo_dirty_ = true;
    return 0;
}

void Cia402Drive::fault_reset()
{
    want_fault_reset_ = true;
    quick_stopped_ = false;
}

int Cia402Drive::quick_stop()
{
    quick_stopped_ = true;
    pp_pending_ = homing_pending_ = homing_method_pending_ = false;
    if ((controlword_ & cw::kCommandMask) != cw::kQuickStop) {
        new_command(ticks_ - 1); // sent now at top priority, ahead of the next SYNC
    }
    controlword_ = cw::kQuickStop;
    ++counters_.quick_stops;
    can::TxOptions urgent;
    urgent.priority = 0;
    uint32_t values[PdoMapping::kMaxEntries] = {};
    const PdoMapping& m = options_.rpdo1;
    for (std::size_t i = 0; i < m.count; ++i) {
        if (m.entries[i].index == od::kControlword) {
            values[i] = controlword_;
        } else if (m.entries[i].index == od::kTargetPosition) {
            values[i] = static_cast<uint32_t>(target_position_);
        } else if (m.entries[i].index == od::kModesOfOperation) {
            values[i] = static_cast<uint8_t>(static_cast<int8_t>(mode_));
        }
    }
    can::CanFrame f;
    if (pack_pdo(m, values, &f) != 0) {
        return -EINVAL;
    }
    rpdo_dirty_ = false;
    return bus_.send(f, urgent);
}

std::string format_counters(const DriveCounters& c)
{
    return format_counter_fields(
        {{"sdo_transfers", c.sdo_transfers}, {"sdo_aborts", c.sdo_aborts}, {"sdo_timeouts", c.sdo_timeouts},
            {"sdo_retries", c.sdo_retries}, {"emcy", c.emcy}, {"heartbeat_losses", c.heartbeat_losses},
            {"faults", c.faults}, {"tpdo", c.tpdo}, {"tpdo_bad", c.tpdo_bad}, {"quick_stops", c.quick_stops}});
}

double Cia402Drive::position() const
{
    return options_.scale.to_units(position_counts_);
}
double Cia402Drive::velocity() const
{
    return options_.scale.to_units(velocity_counts_);
}

bool Cia402Drive::homing_attained() const
{
    return mode_display_ == static_cast<int8_t>(OperationMode::Homing) && (statusword_ & sw::kHomingAttained) &&
        (statusword_ & sw::kTargetReached) && !homing_pending_;
}

const DriveCounters& Cia402Drive::counters() const
{
    counters_.sdo_transfers = sdo_.transfers();
    counters_.sdo_aborts = sdo_.aborts();
    counters_.sdo_timeouts = sdo_.timeouts();
    return counters_;
}

} // namespace ocellus::canopen
