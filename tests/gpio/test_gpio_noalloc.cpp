// Proves that the steady-state paths of the GPIO lines and of the display composition allocate nothing:
// waiting for debounced events, setting and reading lines, checking and composing a frame. A control case
// shows that the counter sees allocations.

#include "alloc_counter.h"
#include "display/display.h"
#include "gpio/sim_gpio.h"

#include <doctest/doctest.h>

#include <string>
#include <vector>

using namespace ocellus;

namespace {

constexpr int64_t kMs = 1'000'000;
constexpr int kPresses = 200;

} // namespace

TEST_CASE("sim gpio: waiting, debouncing, set and get allocate nothing once open")
{
    GpioOptions options;
    LineConfig estop;
    estop.name = "estop";
    estop.line = "ESTOP";
    estop.active_low = true;
    estop.debounce = DebounceMode::Leading;
    estop.debounce_ns = 2 * kMs;
    LineConfig home = estop;
    home.name = "home";
    home.line = "HOME";
    home.debounce = DebounceMode::Stable;
    LineConfig led;
    led.name = "led";
    led.line = "7";
    led.direction = LineDirection::Output;
    options.lines = {estop, home, led};
    std::unique_ptr<SimGpioLines> gpio;
    std::string why;
    REQUIRE_MESSAGE(open_sim_gpio(options, {}, gpio, &why) == 0, why);

    std::vector<SimInput> script;
    for (int i = 0; i < kPresses; ++i) {
        const int64_t t = (i + 1) * 10 * kMs;
        const bool press = i % 2 == 0;
        for (const char* line : {"estop", "home"}) {
            // Each change with two bounces.
            script.push_back({t, line, !press});
            script.push_back({t + 100'000, line, press});
            script.push_back({t + 200'000, line, !press});
        }
    }
    REQUIRE(gpio->script(script) == 0);
    const int led_index = gpio->find("led");

    test::reset_allocation_count();
    test::set_allocation_counting(true);
    int events = 0;
    GpioEvent ev;
    bool level = false;
    while (gpio->wait(ev, 50) == 0) {
        ++events;
        gpio->set(led_index, ev.active);
        gpio->get(ev.line, level);
    }
    test::set_allocation_counting(false);
    CHECK(test::allocation_count() == 0);
    CHECK(events == 2 * kPresses);
    CHECK(gpio->counters().bounces == static_cast<uint64_t>(2 * kPresses * 2));
}

TEST_CASE("display: checking and composing a frame allocate nothing")
{
    constexpr int kWidth = 64;
    constexpr int kHeight = 48;
    std::vector<uint8_t> screen(kWidth * kHeight * 4);
    std::vector<uint8_t> grey(32 * 24, 77);
    const DisplayImage image {grey.data(), 32, 32, 24, DisplayFormat::Grey8};
    test::reset_allocation_count();
    test::set_allocation_counting(true);
    std::string why;
    const int rc = check_image(image, kWidth, kHeight, &why);
    compose_xrgb(image, screen.data(), kWidth * 4, kWidth, kHeight);
    test::set_allocation_counting(false);
    CHECK(rc == 0);
    CHECK(test::allocation_count() == 0);
    CHECK(screen[(24 * kWidth + 32) * 4] == 77);
}

TEST_CASE("the allocation counter sees allocations: an error message allocates")
{
    std::vector<uint8_t> grey(16, 0);
    const DisplayImage too_big {grey.data(), 4, 4, 4, DisplayFormat::Grey8};
    test::reset_allocation_count();
    test::set_allocation_counting(true);
    std::string why;
    const int rc = check_image(too_big, 2, 2, &why);
    test::set_allocation_counting(false);
    CHECK(rc < 0);
    CHECK(test::allocation_count() > 0);
}
