#include "head/axis_control.h"

#include <algorithm>
#include <cmath>

namespace ocellus::head {

namespace {
constexpr double kNsToS = 1e-9;
constexpr double kHoldVelocityFraction = 0.01; // "settled" when slower than this fraction of v_max
constexpr double kBackoffFraction = 0.01; // homing back-off as a fraction of the joint's range
constexpr double kTravelMargin = 1.2; // a homing search may travel this times the range
} // namespace

const char* to_string(AxisMode m)
{
    switch (m) {
    case AxisMode::Unhomed: return "unhomed";
    case AxisMode::Homing: return "homing";
    case AxisMode::Hold: return "hold";
    case AxisMode::Profile: return "profile";
    case AxisMode::Velocity: return "velocity";
    case AxisMode::Fault: return "fault";
    }
    return "?";
}

const char* to_string(CommandResult r)
{
    switch (r) {
    case CommandResult::Ok: return "ok";
    case CommandResult::NotPresent: return "no such joint on this head";
    case CommandResult::NotHomed: return "not homed";
    case CommandResult::OutOfRange: return "outside the soft limits";
    case CommandResult::Faulted: return "axis in fault";
    case CommandResult::Invalid: return "invalid value";
    }
    return "?";
}

bool AxisParams::valid(std::string* why) const
{
    if (!joint.present) {
        *why = "the joint is not present";
        return false;
    }
    if (!(feedback_delay_s >= 0 && feedback_delay_s < 1)) {
        *why = "the feedback delay must be in [0, 1) s";
        return false;
    }
    if (!std::isnan(park) && !(park >= joint.min && park <= joint.max)) {
        *why = "the park position " + std::to_string(park) + " is outside the joint's range [" +
            std::to_string(joint.min) + ", " + std::to_string(joint.max) + "]";
        return false;
    }
    return joint.valid(why) && pid.valid(why) && homing.valid(why);
}

bool AxisController::configure(const AxisParams& params, std::string* why)
{
    if (!params.valid(why)) {
        return false;
    }
    params_ = params;
    params_.homing.home_position = params.joint.home_position;
    params_.homing.direction = params.joint.home_direction;
    params_.homing.method = params.joint.home_line.empty() ? HomingMethod::Drive : HomingMethod::Switch;
    PidGains g = params.pid;
    g.output_limit = std::min(g.output_limit, params.joint.max_velocity);
    params_.pid = g;
    pid_ = Pid(g);
    homing_ = Homing(params_.homing);
    mode_ = params.require_homing ? AxisMode::Unhomed : AxisMode::Hold;
    homed_ = !params.require_homing;
    offset_ = 0.0;
    last_ns_ = -1;
    hold_primed_ = false;
    configured_ = true;
    return true;
}

void AxisController::set_homed(double offset)
{
    offset_ = offset;
    homed_ = true;
    mode_ = AxisMode::Hold;
    hold_primed_ = false;
}

CommandResult AxisController::home(int64_t t_ns)
{
    if (!configured_) {
        return CommandResult::NotPresent;
    }
    if (mode_ == AxisMode::Fault) {
        return CommandResult::Faulted;
    }
    homed_ = false;
    offset_ = 0.0;
    homing_.start(t_ns);
    mode_ = AxisMode::Homing;
    limit_hit_ = false;
    return CommandResult::Ok;
}

double AxisController::min_move_duration_s(double target) const
{
    return TrapezoidProfile::min_duration_s(
        target - setpoint_, params_.joint.max_velocity, params_.joint.max_acceleration);
}

CommandResult AxisController::move_to(double target, int64_t t_ns, double duration_s)
{
    if (!configured_) {
        return CommandResult::NotPresent;
    }
    if (!std::isfinite(target) || !std::isfinite(duration_s)) {
        return CommandResult::Invalid;
    }
    if (mode_ == AxisMode::Fault) {
        return CommandResult::Faulted;
    }
    if (!homed_ || mode_ == AxisMode::Homing) {
        return CommandResult::NotHomed;
    }
    if (target < params_.joint.min || target > params_.joint.max) {
        return CommandResult::OutOfRange;
    }
    if (mode_ == AxisMode::Hold && !hold_primed_) {
        setpoint_ = position();
    }
    profile_.plan_duration(setpoint_, target, params_.joint.max_velocity, params_.joint.max_acceleration, duration_s);
    profile_start_ns_ = t_ns;
    mode_ = AxisMode::Profile;
    limit_hit_ = false;
    return CommandResult::Ok;
}

CommandResult AxisController::move_velocity(double velocity, int64_t t_ns)
{
    (void)t_ns;
    if (!configured_) {
        return CommandResult::NotPresent;
    }
    if (!std::isfinite(velocity)) {
        return CommandResult::Invalid;
    }
    if (mode_ == AxisMode::Fault) {
        return CommandResult::Faulted;
    }
    if (!homed_ || mode_ == AxisMode::Homing) {
        return CommandResult::NotHomed;
    }
    if (std::abs(velocity) > params_.joint.max_velocity) {
        return CommandResult::OutOfRange;
    }
    if (mode_ == AxisMode::Hold && !hold_primed_) {
        setpoint_ = position();
    }
    if (mode_ != AxisMode::Velocity) {
        ff_velocity_ = mode_ == AxisMode::Profile ? ff_velocity_ : 0.0;
    }
    want_velocity_ = velocity;
    mode_ = AxisMode::Velocity;
    return CommandResult::Ok;
}

void AxisController::stop(int64_t t_ns)
{
    if (mode_ == AxisMode::Profile || mode_ == AxisMode::Velocity) {
        (void)move_velocity(0.0, t_ns);
    } else if (mode_ == AxisMode::Homing) {
        mode_ = AxisMode::Unhomed;
    }
}

void AxisController::clear_fault(int64_t t_ns)
{
    (void)t_ns;
    if (mode_ == AxisMode::Fault) {
        mode_ = homed_ ? AxisMode::Hold : AxisMode::Unhomed;
        hold_primed_ = false;
        ff_velocity_ = want_velocity_ = 0.0;
    }
}

bool AxisController::settled(double window) const
{
    return mode_ == AxisMode::Hold && std::abs(position() - setpoint_) <= window &&
        std::abs(velocity_) <= kHoldVelocityFraction * params_.joint.max_velocity;
}

double AxisController::brake_to_limits(double v) const
{
    const double a = params_.joint.max_acceleration;
    const double up = std::sqrt(2.0 * a * std::max(0.0, params_.joint.max - setpoint_));
    const double down = std::sqrt(2.0 * a * std::max(0.0, setpoint_ - params_.joint.min));
    return std::clamp(v, -down, up);
}

AxisCommand AxisController::output_velocity(double v, double dt)
{
    (void)dt;
    return {AxisCommand::Kind::Velocity, std::clamp(v, -params_.joint.max_velocity, params_.joint.max_velocity)};
}

AxisCommand AxisController::step(const AxisFeedback& in)
{
    using K = AxisCommand::Kind;
    const double dt = last_ns_ < 0 ? 0.0 : static_cast<double>(in.t_ns - last_ns_) * kNsToS;
    last_ns_ = in.t_ns;
    encoder_ = in.encoder + in.velocity * params_.feedback_delay_s;
    velocity_ = in.velocity;
    if (!configured_) {
        return {};
    }
    if (mode_ == AxisMode::Fault) {
        return {};
    }
    if (mode_ == AxisMode::Unhomed) {
        if (!homed_) {
            return {};
        }
    }
    if (!in.drive_operational) {
        if (mode_ != AxisMode::Unhomed) {
            mode_ = AxisMode::Fault;
        }
        return {};
    }

    if (mode_ == AxisMode::Homing) {
        const int dir = params_.homing.direction;
        const bool blocked = (dir > 0 && in.limit_positive) || (dir < 0 && in.limit_negative);
        HomingInputs hi;
        hi.t_ns = in.t_ns;
        hi.position = in.encoder;
        hi.home_switch = in.home_switch;
        hi.drive_attained = in.drive_homing_attained;
        hi.drive_error = in.drive_homing_error;
        const HomingOutput out = homing_.step(hi);
        if (blocked && !in.home_switch && homing_.state() == HomingState::Search) {
            mode_ = AxisMode::Unhomed;
            limit_hit_ = true;
            return {K::Velocity, 0.0};
        }
        if (homing_.done()) {
            homed_ = true;
            offset_ = homing_.offset();
            mode_ = AxisMode::Hold;
            setpoint_ = position();
            hold_primed_ = true;
            ff_velocity_ = want_velocity_ = 0.0;
            pid_.reset(position());
            if (!std::isnan(params_.park)) {
                profile_.plan(setpoint_, params_.park, params_.joint.max_velocity, params_.joint.max_acceleration);
                profile_start_ns_ = in.t_ns;
                mode_ = AxisMode::Profile;
            }
        } else if (homing_.failed()) {
            mode_ = AxisMode::Unhomed;
            return {K::Velocity, 0.0};
        }
        switch (out.action) {
        case HomingOutput::Action::Velocity: return {K::Velocity, out.velocity};
        case HomingOutput::Action::StartDriveHoming: return {K::StartDriveHoming, 0.0};
        case HomingOutput::Action::Stop:
            if (!params_.joint.velocity_commanded) {
                return {K::Position, setpoint_ - offset_};
            }
            return {K::Velocity, 0.0};
        case HomingOutput::Action::None: break;
        }
        return {};
    }

    if (!hold_primed_) {
        setpoint_ = position();
        pid_.reset(position());
        hold_primed_ = true;
    }

    if (mode_ == AxisMode::Profile) {
        const double t_s = static_cast<double>(in.t_ns - profile_start_ns_) * kNsToS;
        const ProfileSample s = profile_.sample(t_s);
        setpoint_ = s.position;
        ff_velocity_ = s.velocity;
        if (t_s >= profile_.duration_s()) {
            mode_ = AxisMode::Hold;
            ff_velocity_ = 0.0;
        }
    } else if (mode_ == AxisMode::Velocity) {
        const double dv = params_.joint.max_acceleration * dt;
        ff_velocity_ += std::clamp(want_velocity_ - ff_velocity_, -dv, dv);
        ff_velocity_ = brake_to_limits(ff_velocity_);
        setpoint_ = std::clamp(setpoint_ + ff_velocity_ * dt, params_.joint.min, params_.joint.max);
        if (want_velocity_ == 0.0 && ff_velocity_ == 0.0) {
            mode_ = AxisMode::Hold;
        }
    } else {
        ff_velocity_ = 0.0;
    }

    // Limit switches: nothing moves further into an active switch.
    const bool into_pos = in.limit_positive && (ff_velocity_ > 0.0 || setpoint_ > position());
    const bool into_neg = in.limit_negative && (ff_velocity_ < 0.0 || setpoint_ < position());
    if (into_pos || into_neg) {
        limit_hit_ = true;
        mode_ = AxisMode::Hold;
        setpoint_ = position();
        ff_velocity_ = want_velocity_ = 0.0;
        pid_.reset(position());
    }

    if (!params_.joint.velocity_commanded) {
        return {K::Position, setpoint_ - offset_};
    }
    return output_velocity(pid_.update(setpoint_, position(), dt, ff_velocity_), dt);
}

bool HeadMotionParams::valid(std::string* why) const
{
    if (!model.valid(why) || !pid.valid(why)) {
        return false;
    }
    if (!(homing_search_fraction > 0 && homing_search_fraction <= 1 && homing_latch_fraction > 0 &&
            homing_latch_fraction <= homing_search_fraction)) {
        *why = "homing speed fractions must be in (0, 1] with the latch fraction at most the search fraction";
        return false;
    }
    return true;
}

bool HeadMotion::configure(const HeadMotionParams& params, std::string* why)
{
    if (!params.valid(why)) {
        return false;
    }
    model_ = params.model;
    for (std::size_t i = 0; i < kAxisCount; ++i) {
        const JointSpec& j = model_.joints[i];
        axes_[i] = AxisController();
        if (!j.present) {
            continue;
        }
        AxisParams a;
        a.joint = j;
        a.pid = params.pid;
        a.pid.output_limit = j.max_velocity;
        a.require_homing = params.require_homing;
        a.feedback_delay_s = params.feedback_delay_s;
        a.park = model_.geometry.oca_centred_m(static_cast<Axis>(i)); // a lens: its centred position
        const double range = j.max - j.min;
        a.homing.search_speed = params.homing_search_fraction * j.max_velocity;
        a.homing.latch_speed = params.homing_latch_fraction * j.max_velocity;
        a.homing.backoff = kBackoffFraction * range;
        a.homing.max_travel = kTravelMargin * range + a.homing.backoff;
        if (!axes_[i].configure(a, why)) {
            *why = std::string(to_string(static_cast<Axis>(i))) + ": " + *why;
            return false;
        }
    }
    return true;
}

CommandResult HeadMotion::home_all(int64_t t_ns)
{
    for (std::size_t i = 0; i < kAxisCount; ++i) {
        if (model_.joints[i].present) {
            if (const CommandResult r = axes_[i].home(t_ns); r != CommandResult::Ok) {
                return r;
            }
        }
    }
    return CommandResult::Ok;
}

CommandResult HeadMotion::move(std::span<const JointTarget> targets, int64_t t_ns, std::size_t* bad)
{
    double duration = 0.0;
    for (std::size_t k = 0; k < targets.size(); ++k) {
        const JointTarget& t = targets[k];
        const std::size_t i = index(t.axis);
        CommandResult r = CommandResult::Ok;
        if (i >= kAxisCount || !model_.joints[i].present) {
            r = CommandResult::NotPresent;
        } else if (!std::isfinite(t.position)) {
            r = CommandResult::Invalid;
        } else if (axes_[i].mode() == AxisMode::Fault) {
            r = CommandResult::Faulted;
        } else if (!axes_[i].homed() || axes_[i].mode() == AxisMode::Homing) {
            r = CommandResult::NotHomed;
        } else if (t.position < model_.joints[i].min || t.position > model_.joints[i].max) {
            r = CommandResult::OutOfRange;
        }
        if (r != CommandResult::Ok) {
            if (bad != nullptr) {
                *bad = k;
            }
            return r;
        }
        duration = std::max(duration, axes_[i].min_move_duration_s(t.position));
    }
    for (const JointTarget& t : targets) {
        (void)axes_[index(t.axis)].move_to(t.position, t_ns, duration);
    }
    return CommandResult::Ok;
}

CommandResult HeadMotion::move_velocity(Axis a, double velocity, int64_t t_ns)
{
    if (index(a) >= kAxisCount || !model_.joint(a).present) {
        return CommandResult::NotPresent;
    }
    return axes_[index(a)].move_velocity(velocity, t_ns);
}

void HeadMotion::stop_all(int64_t t_ns)
{
    for (std::size_t i = 0; i < kAxisCount; ++i) {
        if (model_.joints[i].present) {
            axes_[i].stop(t_ns);
        }
    }
}

void HeadMotion::clear_faults(int64_t t_ns)
{
    for (auto& a : axes_) {
        a.clear_fault(t_ns);
    }
}

bool HeadMotion::all_homed() const
{
    for (std::size_t i = 0; i < kAxisCount; ++i) {
        if (model_.joints[i].present && !axes_[i].homed()) {
            return false;
        }
    }
    return true;
}

bool HeadMotion::any_homing() const
{
    for (const auto& a : axes_) {
        if (a.mode() == AxisMode::Homing) {
            return true;
        }
    }
    return false;
}

bool HeadMotion::any_fault() const
{
    for (const auto& a : axes_) {
        if (a.mode() == AxisMode::Fault) {
            return true;
        }
    }
    return false;
}

} // namespace ocellus::head
