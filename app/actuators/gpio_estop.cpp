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

} // namespace ocellus
