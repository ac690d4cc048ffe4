#include "head/homing.h"

#include <cmath>

namespace ocellus::head {

bool HomingParams::valid(std::string* why) const
{
    if (direction != -1 && direction != 1) {
        *why = "homing direction must be -1 or +1";
        return false;
    }
    if (!(search_speed > 0 && latch_speed > 0 && latch_speed <= search_speed && std::isfinite(search_speed))) {
        *why = "homing speeds must be positive with the latch speed at most the search speed";
        return false;
    }
    if (!(backoff >= 0 && max_travel > backoff && std::isfinite(max_travel))) {
        *why = "homing back-off must be non-negative and below the maximum travel";
        return false;
    }
    if (!std::isfinite(home_position) || timeout_ns <= 0) {
        *why = "homing needs a finite home position and a positive timeout";
        return false;
    }
    return true;
}

const char* to_string(HomingState s)
{
    switch (s) {
    case HomingState::Idle: return "idle";
    case HomingState::Search: return "search";
    case HomingState::BackOff: return "back-off";
    case HomingState::Latch: return "latch";
    case HomingState::DriveHoming: return "drive-homing";
    case HomingState::Done: return "done";
    case HomingState::Failed: return "failed";
    }
    return "?";
}

void Homing::start(int64_t t_ns)
{
    start_ns_ = end_ns_ = t_ns;
    state_ = params_.method == HomingMethod::Drive ? HomingState::DriveHoming : HomingState::Search;
    segment_primed_ = false;
    released_ = false;
    drive_started_ = false;
    offset_ = 0.0;
    error_.clear();
}

HomingOutput Homing::fail(const HomingInputs& in, const char* why)
{
    state_ = HomingState::Failed;
    end_ns_ = in.t_ns;
    error_ = why;
    return {HomingOutput::Action::Stop, 0.0};
}

HomingOutput Homing::step(const HomingInputs& in)
{
    using A = HomingOutput::Action;
    if (state_ == HomingState::Idle || state_ == HomingState::Done || state_ == HomingState::Failed) {
        return {};
    }
    if (in.t_ns - start_ns_ > params_.timeout_ns) {
        return fail(in, "homing timed out");
    }
    if (!segment_primed_) {
        segment_start_ = in.position;
        segment_primed_ = true;
    }
    if (std::abs(in.position - segment_start_) > params_.max_travel) {
        return fail(in, "homing travelled its maximum distance without finding the switch");
    }
    const double toward = static_cast<double>(params_.direction);
    switch (state_) {
    case HomingState::DriveHoming:
        if (in.drive_error) {
            return fail(in, "the drive reported a homing error");
        }
        if (drive_started_ && in.drive_attained) {
            offset_ = params_.home_position; // the drive reads 0 at its switch
            state_ = HomingState::Done;
            end_ns_ = in.t_ns;
            return {A::Stop, 0.0};
        }
        if (!drive_started_) {
            drive_started_ = true;
            return {A::StartDriveHoming, 0.0};
        }
        return {};
    case HomingState::Search:
        if (in.home_switch) {
            state_ = HomingState::BackOff;
            segment_start_ = in.position;
            released_ = false;
            return {A::Velocity, -toward * params_.search_speed};
        }
        return {A::Velocity, toward * params_.search_speed};
    case HomingState::BackOff:
        if (!in.home_switch && !released_) {
            released_ = true;
            release_position_ = in.position;
        }
        if (released_ && std::abs(in.position - release_position_) >= params_.backoff) {
            state_ = HomingState::Latch;
            segment_start_ = in.position;
            return {A::Velocity, toward * params_.latch_speed};
        }
        return {A::Velocity, -toward * params_.search_speed};
    case HomingState::Latch:
        if (in.home_switch) {
            offset_ = params_.home_position - in.position;
            state_ = HomingState::Done;
            end_ns_ = in.t_ns;
            return {A::Stop, 0.0};
        }
        return {A::Velocity, toward * params_.latch_speed};
    default: return {};
    }
}

} // namespace ocellus::head
