#include "canopen/sim_drive.h"

#include <algorithm>
#include <cmath>
#include <cstring>

namespace ocellus::canopen {

namespace {

constexpr uint32_t kDeviceTypeServo = 0x00020192; // CiA 402, servo drive
constexpr uint32_t kCobIdInvalid = 0x80000000u;
constexpr std::size_t kScratchBytes = 64;
constexpr uint8_t kErrRegGeneric = 0x01;
constexpr uint8_t kErrRegCurrent = 0x02;
constexpr uint16_t kEmcyOverCurrent = 0x2310;
constexpr uint16_t kEmcyFollowingError = 0x8611;
constexpr double kSnapCounts = 0.5;

double clamp_abs(double v, double limit)
{
    return std::max(-limit, std::min(limit, v));
}

} // namespace

SimulatedDrive::SimulatedDrive(can::CanBus& bus, SimDriveOptions options) :
    bus_(bus), options_(std::move(options)), sdo_(options_.node, 256), scratch_(0)
{
    const uint8_t n = options_.node;
    objects_ = {
        {od::kDeviceType, 0, 4, false, false, kDeviceTypeServo},
        {od::kErrorRegister, 0, 1, false, false, 0},
        {od::kProducerHeartbeat, 0, 2, true, false, options_.heartbeat_period_ms},
        {od::kErrorCode, 0, 2, false, false, 0},
        {od::kControlword, 0, 2, true, false, 0},
        {od::kStatusword, 0, 2, false, false, 0},
        {od::kQuickStopOption, 0, 2, true, true, 6},
        {od::kModesOfOperation, 0, 1, true, true, 0},
        {od::kModesDisplay, 0, 1, false, true, 0},
        {od::kPositionActual, 0, 4, false, true, 0},
        {od::kFollowingErrorWindow, 0, 4, true, false, options_.following_error_window_counts},
        {od::kVelocityActual, 0, 4, false, true, 0},
        {od::kTargetPosition, 0, 4, true, true, 0},
        {od::kHomeOffset, 0, 4, true, true, 0},
        {od::kProfileVelocity, 0, 4, true, false, 10000},
        {od::kProfileAcceleration, 0, 4, true, false, 50000},
        {od::kProfileDeceleration, 0, 4, true, false, 50000},
        {od::kQuickStopDeceleration, 0, 4, true, false, 200000},
        {od::kHomingMethod, 0, 1, true, true, 17},
        {od::kHomingSpeeds, 1, 4, true, false, 5000},
        {od::kHomingSpeeds, 2, 4, true, false, 1000},
        {od::kHomingAcceleration, 0, 4, true, false, 50000},
        {od::kTargetVelocity, 0, 4, true, true, 0},
    };
    // PDO communication and mapping objects, with the default layout of cia402.h.
    const PdoMapping defaults[2][2] = {{default_rpdo1(n), default_rpdo2(n)}, {default_tpdo1(n), default_tpdo2(n)}};
    for (int tpdo = 0; tpdo < 2; ++tpdo) {
        for (int pdo = 0; pdo < 4; ++pdo) {
            const uint16_t comm = static_cast<uint16_t>((tpdo ? 0x1800 : 0x1400) + pdo);
            const uint16_t map = static_cast<uint16_t>((tpdo ? 0x1A00 : 0x1600) + pdo);
            const uint32_t base = tpdo ? kTpdoBase[pdo] : kRpdoBase[pdo];
            const PdoMapping* d = pdo < 2 ? &defaults[tpdo][pdo] : nullptr;
            objects_.push_back({comm, 1, 4, true, false, (base + n) | (d ? 0 : kCobIdInvalid)});
            objects_.push_back({comm, 2, 1, true, false, tpdo ? 1u : 255u});
            objects_.push_back({map, 0, 1, true, false, d ? d->count : 0u});
            for (uint8_t i = 1; i <= PdoMapping::kMaxEntries; ++i) {
                objects_.push_back({map, i, 4, true, false, d && i <= d->count ? d->entries[i - 1].word() : 0u});
            }
        }
    }
    actual_ = demand_ = target_ = options_.start_position_counts;
}

SimulatedDrive::Object* SimulatedDrive::find(uint16_t index, uint8_t sub)
{
    for (Object& o : objects_) {
        if (o.index == index && o.sub == sub) {
            return &o;
        }
    }
    return nullptr;
}

uint32_t SimulatedDrive::get(uint16_t index, uint8_t sub)
{
    const Object* o = find(index, sub);
    return o ? o->value : 0;
}

void SimulatedDrive::set(uint16_t index, uint8_t sub, uint32_t value)
{
    if (Object* o = find(index, sub)) {
        o->value = value;
    }
}

uint32_t SimulatedDrive::read(uint16_t index, uint8_t sub, uint8_t* data, std::size_t capacity, std::size_t* size)
{
    if (index == od::kDeviceName || index == 0x2000) {
        if (sub != 0) {
            return sdo_abort::kNoSubindex;
        }
        const std::size_t n = index == od::kDeviceName ? options_.device_name.size() : scratch_.size();
        if (n > capacity) {
            return sdo_abort::kOutOfMemory;
        }
        std::memcpy(data,
            index == od::kDeviceName ? reinterpret_cast<const uint8_t*>(options_.device_name.data()) : scratch_.data(),
            n);
        *size = n;
        return n == 0 ? sdo_abort::kGeneral : 0;
    }
    if (index == od::kStatusword) {
        set(od::kStatusword, 0, statusword());
    }
    const Object* o = find(index, sub);
    if (!o) {
        bool any = false;
        for (const Object& x : objects_) {
            any = any || x.index == index;
        }
        return any ? sdo_abort::kNoSubindex : sdo_abort::kNoObject;
    }
    for (uint8_t i = 0; i < o->size; ++i) {
        data[i] = static_cast<uint8_t>(o->value >> (8 * i));
    }
    *size = o->size;
    return 0;
}

uint32_t SimulatedDrive::write(uint16_t index, uint8_t sub, const uint8_t* data, std::size_t size)
{
    if (index == 0x2000) {
        if (sub != 0) {
            return sdo_abort::kNoSubindex;
        }
        if (size > kScratchBytes) {
            return sdo_abort::kLengthMismatch;
        }
        scratch_.assign(data, data + size);
        return 0;
    }
    if (index == od::kDeviceName) {
        return sdo_abort::kReadOnly;
    }
    Object* o = find(index, sub);
    if (!o) {
        bool any = false;
        for (const Object& x : objects_) {
            any = any || x.index == index;
        }
        return any ? sdo_abort::kNoSubindex : sdo_abort::kNoObject;
    }
    if (!o->writable) {
        return sdo_abort::kReadOnly;
    }
    if (size != o->size) {
        return sdo_abort::kLengthMismatch;
    }
    uint32_t v = 0;
    for (std::size_t i = 0; i < size; ++i) {
        v |= static_cast<uint32_t>(data[i]) << (8 * i);
    }
    const bool is_map = (index >= 0x1600 && index <= 0x1603) || (index >= 0x1A00 && index <= 0x1A03);
    if (is_map) {
        const bool tpdo = index >= 0x1A00;
        const int pdo = index - (tpdo ? 0x1A00 : 0x1600);
        const uint16_t comm = static_cast<uint16_t>((tpdo ? 0x1800 : 0x1400) + pdo);
        if ((get(comm, 1) & kCobIdInvalid) == 0) {
            return sdo_abort::kDeviceState; // CiA 301: change a mapping only while the PDO is invalid
        }
        if (sub == 0) {
            if (v > PdoMapping::kMaxEntries) {
                return sdo_abort::kMappingTooLong;
            }
            unsigned bits = 0;
            for (uint32_t i = 1; i <= v; ++i) {
                const PdoEntry e = PdoEntry::from_word(get(index, static_cast<uint8_t>(i)));
                const Object* target = find(e.index, e.sub);
                if (!target || target->size * 8 != e.bits) {
                    return sdo_abort::kNotMappable;
                }
                bits += e.bits;
            }
            if (bits > 64) {
                return sdo_abort::kMappingTooLong;
            }
        }
    }
    if (index == od::kModesOfOperation) {
        const int8_t m = static_cast<int8_t>(v);
        if (m != 0 && m != 1 && m != 3 && m != 6) {
            return sdo_abort::kValueRange;
        }
    }
    if (index == od::kHomingMethod) {
        const int8_t m = static_cast<int8_t>(v);
        if (m < 17 || m > 30) {
            return sdo_abort::kValueRange; // only the methods without an index pulse are simulated
        }
    }
    o->value = v;
    if (index == od::kControlword) {
        on_controlword(static_cast<uint16_t>(v));
    }
    return 0;
}

PdoMapping SimulatedDrive::mapping(bool tpdo, int pdo)
{
    PdoMapping m;
    const uint16_t comm = static_cast<uint16_t>((tpdo ? 0x1800 : 0x1400) + pdo);
    const uint16_t map = static_cast<uint16_t>((tpdo ? 0x1A00 : 0x1600) + pdo);
    const uint32_t cob = get(comm, 1);
    if (cob & kCobIdInvalid) {
        return m; // cob_id 0: not in use
    }
    m.cob_id = cob & can::kSffMask;
    const uint32_t count = std::min<uint32_t>(get(map, 0), PdoMapping::kMaxEntries);
    for (uint8_t i = 1; i <= count; ++i) {
        const PdoEntry e = PdoEntry::from_word(get(map, i));
        m.add(e.index, e.sub, e.bits);
    }
    return m;
}

uint16_t SimulatedDrive::statusword() const
{
    uint16_t s = state_bits(state_) | sw::kRemote;
    if (state_ != DriveState::SwitchOnDisabled && state_ != DriveState::NotReadyToSwitchOn &&
        state_ != DriveState::Fault) {
        s |= sw::kVoltageEnabled;
    }
    if (target_reached_) {
        s |= sw::kTargetReached;
    }
    const auto mode = static_cast<OperationMode>(mode_display_);
    if (mode == OperationMode::ProfilePosition && set_point_ack_) {
        s |= sw::kSetPointAck;
    }
    if (mode == OperationMode::Homing && homing_attained_) {
        s |= sw::kHomingAttained;
    }
    if (mode == OperationMode::ProfileVelocity && std::abs(velocity_) < 1) {
        s |= 1u << 12; // speed is zero
    }
    if (error_code_ == kEmcyFollowingError && state_ == DriveState::Fault) {
        s |= sw::kFollowingError;
    }
    return s;
}

void SimulatedDrive::send(const can::CanFrame& f)
{
    if (!silent_) {
        bus_.send(f);
    }
}

void SimulatedDrive::boot()
{
    nmt_ = NmtState::PreOperational;
    send(make_heartbeat(options_.node, NmtState::BootUp));
    ++counters_.heartbeats;
    if (state_ == DriveState::NotReadyToSwitchOn) {
        state_ = DriveState::SwitchOnDisabled; // transition 1: self-test done
    }
}

void SimulatedDrive::fault(uint16_t code, uint8_t error_register)
{
    if (state_ == DriveState::Fault) {
        return;
    }
    state_ = DriveState::Fault; // (through Fault Reaction Active, which takes no time here)
    error_code_ = code;
    error_register_ = error_register;
    set(od::kErrorCode, 0, code);
    set(od::kErrorRegister, 0, error_register);
    velocity_ = 0;
    demand_ = actual_;
    Emcy e;
    e.node = options_.node;
    e.error_code = code;
    e.error_register = error_register;
    send(make_emcy(e));
    ++counters_.emcy;
}

void SimulatedDrive::inject_fault(SimFault f)
{
    if (f == SimFault::OverCurrent) {
        fault(kEmcyOverCurrent, kErrRegGeneric | kErrRegCurrent);
    } else {
        fault(kEmcyFollowingError, kErrRegGeneric);
    }
}

void SimulatedDrive::jam(bool jammed)
{
    jammed_ = jammed;
}
void SimulatedDrive::silence(bool silent)
{
    silent_ = silent;
}

int32_t SimulatedDrive::position_counts() const
{
    return static_cast<int32_t>(std::lround(actual_ + offset_));
}

void SimulatedDrive::on_controlword(uint16_t c)
{
    const uint16_t previous = controlword_;
    const DriveState before = state_;
    state_ = apply_controlword(state_, c, previous);
    controlword_ = c;
    if (before == DriveState::Fault && state_ != DriveState::Fault) {
        error_code_ = 0;
        error_register_ = 0;
        set(od::kErrorCode, 0, 0);
        set(od::kErrorRegister, 0, 0);
        Emcy e;
        e.node = options_.node;
        send(make_emcy(e)); // error reset
        ++counters_.emcy;
    }
    if (state_ != DriveState::OperationEnabled && state_ != DriveState::QuickStopActive) {
        velocity_ = 0;
        demand_ = actual_;
    }
    const int8_t mode = static_cast<int8_t>(get(od::kModesOfOperation));
    if (mode != mode_display_) {
        mode_display_ = mode;
        target_reached_ = false;
        homing_ = false;
        homing_attained_ = false;
        set_point_ack_ = false;
        target_ = demand_;
        set(od::kModesDisplay, 0, static_cast<uint8_t>(mode));
    }
    const bool rising4 = (c & cw::kNewSetPoint) && !(previous & cw::kNewSetPoint);
    const bool falling4 = !(c & cw::kNewSetPoint) && (previous & cw::kNewSetPoint);
    if (state_ != DriveState::OperationEnabled) {
        return;
    }
    const auto m = static_cast<OperationMode>(mode_display_);
    if (m == OperationMode::ProfilePosition) {
        if (rising4) {
            const double t = static_cast<double>(static_cast<int32_t>(get(od::kTargetPosition))) - offset_;
            target_ = (c & cw::kRelative) ? demand_ + t + offset_ : t;
            set_point_ack_ = true;
            target_reached_ = false;
        } else if (falling4) {
            set_point_ack_ = false;
        }
    } else if (m == OperationMode::Homing) {
        if (rising4) {
            homing_ = true;
            homing_attained_ = false;
            target_reached_ = false;
        } else if (falling4 && homing_) {
            homing_ = false; // interrupted
        }
    }
}

void SimulatedDrive::motion(double dt)
{
    if (state_ == DriveState::QuickStopActive) {
        const double a = std::min<double>(get(od::kQuickStopDeceleration), options_.max_acceleration_counts_s2);
        const double dv = a * dt;
        velocity_ = std::abs(velocity_) <= dv ? 0 : velocity_ - std::copysign(dv, velocity_);
    } else if (state_ == DriveState::OperationEnabled) {
        const auto m = static_cast<OperationMode>(mode_display_);
        const double a_max = std::min<double>(get(od::kProfileAcceleration), options_.max_acceleration_counts_s2);
        double v_want = 0;
        if (m == OperationMode::ProfilePosition) {
            const double v_max = std::min<double>(get(od::kProfileVelocity), options_.max_velocity_counts_s);
            const double d = target_ - demand_;
            v_want = std::copysign(std::min(v_max, std::sqrt(2 * a_max * std::abs(d))), d);
            if (std::abs(d) <= kSnapCounts && std::abs(velocity_) <= a_max * dt) {
                demand_ = target_;
                velocity_ = 0;
                v_want = 0;
                target_reached_ = true;
            }
        } else if (m == OperationMode::ProfileVelocity) {
            v_want = clamp_abs(
                static_cast<double>(static_cast<int32_t>(get(od::kTargetVelocity))), options_.max_velocity_counts_s);
        } else if (m == OperationMode::Homing && homing_) {
            const double speed = std::min<double>(get(od::kHomingSpeeds, 1), options_.max_velocity_counts_s);
            v_want = std::copysign(speed, options_.home_switch_counts - demand_);
        }
        const double dv = clamp_abs(v_want - velocity_, a_max * dt);
        velocity_ += dv;
        if (m == OperationMode::ProfileVelocity) {
            target_reached_ = std::abs(velocity_ - v_want) < 1;
        }
    } else {
        velocity_ = 0;
    }
    const double before = demand_;
    demand_ += velocity_ * dt;
    if (static_cast<OperationMode>(mode_display_) == OperationMode::Homing && homing_ &&
        state_ == DriveState::OperationEnabled) {
        const double sw_pos = options_.home_switch_counts;
        if ((before - sw_pos) * (demand_ - sw_pos) <= 0) { // crossed the switch
            demand_ = sw_pos;
            actual_ = sw_pos;
            velocity_ = 0;
            offset_ = static_cast<double>(static_cast<int32_t>(get(od::kHomeOffset))) - sw_pos;
            homing_ = false;
            homing_attained_ = true;
            target_reached_ = true;
            target_ = demand_;
        }
    }
    if (!jammed_) {
        actual_ = demand_;
    }
    if (std::abs(demand_ - actual_) > get(od::kFollowingErrorWindow)) {
        fault(kEmcyFollowingError, kErrRegGeneric);
    }
    set(od::kPositionActual, 0, static_cast<uint32_t>(position_counts()));
    set(od::kVelocityActual, 0, static_cast<uint32_t>(static_cast<int32_t>(std::lround(jammed_ ? 0 : velocity_))));
    set(od::kStatusword, 0, statusword());
}

void SimulatedDrive::send_tpdos()
{
    for (int pdo = 0; pdo < 4; ++pdo) {
        const uint32_t type = get(static_cast<uint16_t>(0x1800 + pdo), 2);
        if (type == 0 || type > 240 || sync_count_ % type != 0) {
            continue;
        }
        const PdoMapping m = mapping(true, pdo);
        if (m.cob_id == 0) {
            continue;
        }
        uint32_t values[PdoMapping::kMaxEntries] = {};
        for (std::size_t i = 0; i < m.count; ++i) {
            values[i] = get(m.entries[i].index, m.entries[i].sub);
        }
        can::CanFrame f;
        if (pack_pdo(m, values, &f) == 0) {
            send(f);
            ++counters_.tpdo;
        }
    }
}

void SimulatedDrive::handle(const can::CanFrame& f, int64_t now_ns)
{
    NmtCommand cmd;
    uint8_t node = 0;
    if (decode_nmt(f, &cmd, &node)) {
        if (node != 0 && node != options_.node) {
            return;
        }
        ++counters_.nmt;
        switch (cmd) {
        case NmtCommand::Start: nmt_ = NmtState::Operational; break;
        case NmtCommand::Stop: nmt_ = NmtState::Stopped; break;
        case NmtCommand::EnterPreOperational: nmt_ = NmtState::PreOperational; break;
        case NmtCommand::ResetNode:
        case NmtCommand::ResetCommunication: boot(); break;
        }
        next_heartbeat_ns_ = now_ns;
        return;
    }
    if (nmt_ == NmtState::Stopped) {
        return;
    }
    can::CanFrame out;
    if (f.id == kSdoClientToServer + options_.node) {
        ++counters_.sdo_requests;
        if (sdo_.on_frame(f, *this, &out)) {
            send(out);
        }
        return;
    }
    if (nmt_ != NmtState::Operational) {
        return;
    }
    if (f.id == kSyncCobId && !f.rtr) {
        ++counters_.sync;
        ++sync_count_;
        send_tpdos();
        return;
    }
    for (int pdo = 0; pdo < 4; ++pdo) {
        const PdoMapping m = mapping(false, pdo);
        if (m.cob_id == 0 || f.id != m.cob_id) {
            continue;
        }
        uint32_t values[PdoMapping::kMaxEntries];
        if (unpack_pdo(m, f, values) != 0) {
            return;
        }
        ++counters_.rpdo;
        bool controlword = false;
        uint16_t cw_value = 0;
        for (std::size_t i = 0; i < m.count; ++i) {
            if (m.entries[i].index == od::kControlword) {
                controlword = true;
                cw_value = static_cast<uint16_t>(values[i]);
            } else {
                set(m.entries[i].index, m.entries[i].sub, values[i]);
            }
        }
        if (controlword) { // last, so that a target or mode in the same PDO is in place
            set(od::kControlword, 0, cw_value);
            on_controlword(cw_value);
        }
        return;
    }
}

void SimulatedDrive::step(int64_t now_ns)
{
    if (!booted_) {
        booted_ = true;
        boot();
        last_ns_ = now_ns;
        next_heartbeat_ns_ = now_ns;
    }
    can::CanFrame f;
    while (bus_.receive(f) == 0) {
        handle(f, now_ns);
    }
    const double dt = static_cast<double>(now_ns - last_ns_) * 1e-9;
    last_ns_ = now_ns;
    if (dt > 0) {
        motion(dt);
    }
    const uint32_t period_ms = get(od::kProducerHeartbeat);
    if (period_ms != 0 && now_ns >= next_heartbeat_ns_) {
        send(make_heartbeat(options_.node, nmt_));
        ++counters_.heartbeats;
        next_heartbeat_ns_ = now_ns + static_cast<int64_t>(period_ms) * 1000000;
    }
    bus_.flush();
}

} // namespace ocellus::canopen
