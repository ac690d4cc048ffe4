#pragma once
// GpioEstop: the e-stop input of the CANopen safety supervisor (canopen::EstopInput) read from a GPIO
// input line (drivers/gpio, libgpiod or the simulated backend). fd() is the lines' poll-able descriptor,
// read() hands out the debounced edges of the e-stop line (edges of other lines are dropped and counted),
// pressed() is the level after the last edge read. Used from the CANopen thread only, except pressed(),
// which any thread may call.

#include "canopen/supervisor.h"
#include "gpio/gpio.h"

#include <atomic>
#include <cstdint>

namespace ocellus {

class GpioEstop final : public canopen::EstopInput {
public:
    // `lines` must outlive this; `index` is the e-stop input among them.
    GpioEstop(GpioLines& lines, int index);
    int fd() const override { return lines_.fd(); }
    int read(canopen::EstopEvent& out) override;
    bool pressed() const override { return pressed_.load(std::memory_order_acquire); }
    uint64_t other_events() const { return other_events_.load(std::memory_order_relaxed); }

private:
    GpioLines& lines_;
    const int index_;
    std::atomic<bool> pressed_ {false};
    std::atomic<uint64_t> other_events_ {0};
};

} // namespace ocellus
