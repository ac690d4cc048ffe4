#pragma once
// GPIO lines on a real chip through the libgpiod 1.6 C++ API (GPIO character device, uAPI v1).
//
// Lines are found by name on their chip (gpiod::chip::find_line) or taken by offset (get_line), and
// requested one by one: outputs with DIRECTION_OUTPUT at their safe level, inputs with EVENT_BOTH_EDGES
// so that the debouncer sees every edge. Active-low is applied here, not with FLAG_ACTIVE_LOW, so that
// the raw kernel edges are physical and the simulated backend behaves identically. Edge events are read
// straight from each line's event fd (struct gpioevent_data, no allocation per event); one epoll fd
// gathers them together with a timerfd armed at the next debounce deadline, and is what fd() returns.
// The timestamps are the kernel's, CLOCK_MONOTONIC since Linux 5.7 (Debian 12 runs 6.1).

#include "gpio/gpio.h"

#include <memory>
#include <string>

namespace ocellus {

// Opens the chips and requests the lines: 0 with `out` in state Configured, or a negative errno with
// *why naming the chip, line or option at fault (-ENODEV: no such chip, -ENOENT: no such line name,
// -EINVAL: offset out of range, -EBUSY: line used by someone else).
int open_gpiod_lines(const GpioOptions& options, std::unique_ptr<GpioLines>& out, std::string* why);

} // namespace ocellus
