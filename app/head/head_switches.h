#pragma once
// HeadSwitches: the head's home and limit switches read from GPIO input lines (drivers/gpio: libgpiod
// or the simulated backend) and handed to HeadDrives::set_switches() before each drive step. The home
// switch of a joint is its home_line in head.joints; limit switches come from head.limit_lines,
// "joint:negative_line,positive_line; ..." ("-" where a joint has no switch on that side). All lines
// are inputs on gpio.chip with one polarity (head.switches_active_low: a closed switch pulls the line
// low), debounced as stable levels over debounce_ns. poll() drains the lines' debounced events and
// reads every level, so a switch that changed between two drive steps is seen at the next one.
// Used on the thread that steps the drives. Errors: false with a message naming the key and entry.

#include "actuators/head_drives.h"
#include "gpio/gpio.h"
#include "head/head_model.h"

#include <array>
#include <memory>
#include <string>
#include <string_view>

namespace ocellus {

struct HeadSwitchLines {
    std::string home; // "" = none
    std::string limit_negative;
    std::string limit_positive;
};
using HeadSwitchMap = std::array<HeadSwitchLines, head::kAxisCount>;

// The home lines of `model` plus the limit lines of `limit_lines`; every named joint must be present.
bool parse_switch_lines(const head::HeadModel& model, std::string_view limit_lines, HeadSwitchMap* out, std::string* why);

struct HeadSwitchesOptions {
    std::string backend = "sim"; // gpio.backend
    std::string chip = "gpiochip0"; // gpio.chip
    bool active_low = true;
    int64_t debounce_ns = 2'000'000;
};

class HeadSwitches {
public:
    // Opens the lines of `map` (nothing to open is fine: configured() stays false).
    bool configure(const HeadSwitchMap& map, const HeadSwitchesOptions& options, std::string* why);
    bool configured() const { return lines_ != nullptr; }
    // Reads every switch and hands the levels to `drives`. 0 or the first read's negative errno.
    int poll(HeadDrives& drives);
    GpioLines* lines() { return lines_.get(); }
    const SwitchLevels& levels(head::Axis axis) const { return levels_[head::index(axis)]; }
    uint64_t read_errors() const { return read_errors_; }

private:
    struct Indices {
        int home = -1;
        int limit_negative = -1;
        int limit_positive = -1;
    };
    std::unique_ptr<GpioLines> lines_;
    std::array<Indices, head::kAxisCount> indices_ {};
    std::array<SwitchLevels, head::kAxisCount> levels_ {};
    uint64_t read_errors_ = 0;
};

} // namespace ocellus
