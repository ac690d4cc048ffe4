#include "actuators/gpio_estop.h"

#include <cerrno>

namespace ocellus {

GpioEstop::GpioEstop(GpioLines& lines, int index, int reset_index) :
    lines_(lines), index_(index), reset_index_(reset_index)
{
    bool active = false;
    if (lines_.get(index_, active) == 0) {
        pressed_.store(active, std::memory_order_release);
    }
}

int GpioEstop::read(canopen::EstopEvent& out)
{
    GpioEvent event;
    for (;;) {
        const int err = lines_.wait(event, 0);
        if (err < 0) {
            return err; // -EAGAIN: nothing waits
        }
        if (event.line == reset_index_ && reset_index_ >= 0) {
            if (event.active) {
                reset_presses_.fetch_add(1, std::memory_order_acq_rel);
            }
            continue;
        }
        if (event.line != index_) {
            other_events_.fetch_add(1, std::memory_order_relaxed);
            continue;
        }
        pressed_.store(event.active, std::memory_order_release);
        out.pressed = event.active;
        out.t_ns = event.t_ns;
        return 0;
    }
}

bool open_gpio_estop(
    const Config& config, std::unique_ptr<GpioLines>* lines, std::unique_ptr<GpioEstop>* estop, std::string* why)
{
    lines->reset();
    estop->reset();
    if (config.gpio.estop_line.empty()) {
        return true;
    }
    GpioOptions go;
    go.chip = config.gpio.chip;
    LineConfig line;
    line.name = "estop";
    line.line = config.gpio.estop_line;
    line.direction = LineDirection::Input;
    line.active_low = config.gpio.estop_active_low;
    line.debounce = DebounceMode::Leading;
    go.lines.push_back(line);
    if (!config.gpio.reset_line.empty()) {
        LineConfig reset;
        reset.name = "reset";
        reset.line = config.gpio.reset_line;
        reset.direction = LineDirection::Input;
        reset.active_low = config.gpio.reset_active_low;
        reset.debounce = DebounceMode::Leading; // as the e-stop: a press counts at once
        go.lines.push_back(reset);
    }
    if (open_gpio_lines(config.gpio.backend, go, *lines, why) < 0) {
        *why = "gpio.estop_line \"" + config.gpio.estop_line + "\"" +
            (config.gpio.reset_line.empty() ? "" : ", gpio.reset_line \"" + config.gpio.reset_line + "\"") + ": " +
            *why;
        return false;
    }
    *estop = std::make_unique<GpioEstop>(
        **lines, (*lines)->find("estop"), config.gpio.reset_line.empty() ? -1 : (*lines)->find("reset"));
    return true;
}

} // namespace ocellus
