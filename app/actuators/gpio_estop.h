#pragma once
// GpioEstop: the e-stop input of the CANopen safety supervisor (canopen::EstopInput) read from a GPIO
// input line (drivers/gpio, libgpiod or the simulated backend). fd() is the lines' poll-able descriptor,
// read() hands out the debounced edges of the e-stop line, pressed() is the level after the last edge
// read. An optional second line on the same chip is the operator's reset button: its presses (edges to
// active) are counted in reset_presses(); edges of any other line are dropped and counted. Used from the
// CANopen thread only, except pressed() and the counters, which any thread may read.

#include "canopen/supervisor.h"
#include "config/config.h"
#include "gpio/gpio.h"

#include <atomic>
#include <cstdint>
#include <memory>
#include <string>

namespace ocellus {

class GpioEstop final : public canopen::EstopInput {
public:
    // `lines` must outlive this; `index` is the e-stop input among them.
    GpioEstop(GpioLines& lines, int index, int reset_index = -1);
    int fd() const override { return lines_.fd(); }
    int read(canopen::EstopEvent& out) override;
    bool pressed() const override { return pressed_.load(std::memory_order_acquire); }
    uint64_t other_events() const { return other_events_.load(std::memory_order_relaxed); }
    uint64_t reset_presses() const { return reset_presses_.load(std::memory_order_acquire); }

private:
    GpioLines& lines_;
    const int index_;
    const int reset_index_;
    std::atomic<bool> pressed_ {false};
    std::atomic<uint64_t> other_events_ {0};
    std::atomic<uint64_t> reset_presses_ {0};
};

// The lines named "estop" (gpio.estop_line) and, with gpio.reset_line, "reset" on gpio.backend and
// gpio.chip, and a GpioEstop reading them. Without gpio.estop_line: true, nothing opened.
bool open_gpio_estop(
    const Config& config, std::unique_ptr<GpioLines>* lines, std::unique_ptr<GpioEstop>* estop, std::string* why);

} // namespace ocellus
