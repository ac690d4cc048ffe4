#pragma once
// Homing of an axis with an incremental encoder (section 2.1 of Batista et al.: "optical encoders ...
// require initialization procedures each time the system is powered up"). Two methods:
//   Switch: the host searches the home switch (a GPIO line) at search speed in home_direction, backs
//     off until the switch releases plus backoff distance, approaches again at the slow latch speed and
//     takes the encoder position at the switch edge as the joint's home_position. Starting on the
//     switch skips the first search.
//   Drive: the drive's own CiA 402 homing mode (method 0x6098): the state machine asks for it once and
//     waits for "homing attained" (the drive then reads 0 at its switch) or "homing error".
// Either way the result is an offset with joint position = encoder position + offset. A search that
// travels further than max_travel or lasts longer than timeout_ns fails, as does a drive homing error.
// Pure: step() takes the inputs of one control period and returns what to command.

#include <cstdint>
#include <string>

namespace ocellus::head {

enum class HomingMethod : uint8_t { Switch, Drive };

struct HomingParams {
    HomingMethod method = HomingMethod::Drive;
    int direction = -1; // search direction, -1 or +1
    double search_speed = 0.5; // units/s
    double latch_speed = 0.05; // units/s, the final approach
    double backoff = 0.02; // units past the release point
    double max_travel = 4.0; // units of travel in one search before failing
    double home_position = 0.0; // joint position at the switch edge
    int64_t timeout_ns = 20'000'000'000;
    bool valid(std::string* why) const;
};

enum class HomingState : uint8_t { Idle, Search, BackOff, Latch, DriveHoming, Done, Failed };
const char* to_string(HomingState s);

struct HomingInputs {
    int64_t t_ns = 0;
    double position = 0.0; // encoder position, units
    bool home_switch = false; // Switch method: the line is active
    bool drive_attained = false; // Drive method: statusword bit 12 in homing mode
    bool drive_error = false; // Drive method: statusword bit 13 or a failed method write
};

struct HomingOutput {
    enum class Action : uint8_t { None, Velocity, StartDriveHoming, Stop } action = Action::None;
    double velocity = 0.0; // for Action::Velocity
};

class Homing {
public:
    explicit Homing(HomingParams params = {}) : params_(params) { }
    void start(int64_t t_ns);
    HomingOutput step(const HomingInputs& in);
    HomingState state() const { return state_; }
    bool done() const { return state_ == HomingState::Done; }
    bool failed() const { return state_ == HomingState::Failed; }
    double offset() const { return offset_; } // joint = encoder + offset, valid once done()
    int64_t elapsed_ns() const { return end_ns_ - start_ns_; } // start to done/failed
    const std::string& error() const { return error_; }

private:
    HomingOutput fail(const HomingInputs& in, const char* why);
    HomingParams params_;
    HomingState state_ = HomingState::Idle;
    int64_t start_ns_ = 0;
    int64_t end_ns_ = 0;
    double segment_start_ = 0.0;
    bool segment_primed_ = false;
    bool released_ = false;
    double release_position_ = 0.0;
    double offset_ = 0.0;
    bool drive_started_ = false;
    std::string error_;
};

} // namespace ocellus::head
