// Guest test for the arm64 VM: the libgpiod backend against a real kernel GPIO driver, the PL061 that
// QEMU's `virt` machine puts at 0x9030000 (gpiochip0, 8 lines, label "9030000.pl061").
//
//   test_gpio_pl061 [--button-ms N] [chip]      chip defaults to gpiochip0
//
// Requests lines 0-2 as outputs and 3 as an input, drives the outputs through a pattern and reads each
// back through the driver, checks that active-low inverts at the pin, that a line cannot be requested
// twice, that unknown names and offsets give clear errors, and that closing drives the safe levels (read
// back by requesting the lines again as-is through libgpiod directly). QEMU's virt machine wires PL061
// line 3 to its power button (a "gpio-key" that pulses the line high for about 100 ms on the monitor's
// `system_powerdown`; nothing in the guest acts on it while gpio-keys is not loaded). With --button-ms N
// the test prints "OCELLUS-GPIO-WAITING", and expects that pulse within N ms as a debounced rising and
// falling event with kernel timestamps inside the wait. Exits 0 on success, 1 on a failure, 77 when
// there is no GPIO chip (the harness reports that as skipped).

#include "gpio/gpiod_lines.h"

#include <gpiod.hpp>

#include <cerrno>
#include <cstdio>
#include <cstdlib>
#include <ctime>
#include <exception>
#include <memory>
#include <string>
#include <unistd.h>
#include <vector>

using namespace ocellus;

namespace {

constexpr int kSkip = 77;
constexpr int64_t kButtonDebounceNs = 5'000'000; // QEMU's gpio-key pulse is clean; 5 ms runs the filter
constexpr int64_t kMinPulseNs = 20'000'000; // 100 ms nominal; the guest clock drifts under emulation
constexpr int64_t kMaxPulseNs = 2'000'000'000;

int64_t monotonic_ns()
{
    timespec ts {};
    clock_gettime(CLOCK_MONOTONIC, &ts);
    return static_cast<int64_t>(ts.tv_sec) * 1'000'000'000 + ts.tv_nsec;
}
int failures = 0;

void check(bool ok, const std::string& what)
{
    std::printf("%s: %s\n", ok ? "ok" : "FAIL", what.c_str());
    if (!ok) {
        ++failures;
    }
}

LineConfig line(std::string name, std::string spec, LineDirection direction, bool safe = false, bool active_low = false)
{
    LineConfig c;
    c.name = std::move(name);
    c.line = std::move(spec);
    c.direction = direction;
    c.safe_level = safe;
    c.active_low = active_low;
    return c;
}

} // namespace

int main(int argc, char** argv)
{
    std::string chip = "gpiochip0";
    int button_ms = 0;
    for (int i = 1; i < argc; ++i) {
        const std::string arg = argv[i];
        if (arg == "--button-ms" && i + 1 < argc) {
            button_ms = std::atoi(argv[++i]);
        } else {
            chip = arg;
        }
    }
    const std::string node = chip.rfind("/dev/", 0) == 0 ? chip : "/dev/" + chip;
    if (access(node.c_str(), F_OK) != 0) {
        std::printf("skipped: no %s\n", node.c_str());
        return kSkip;
    }

    GpioOptions options;
    options.chip = chip;
    options.consumer = "ocellus-test";
    options.lines = {
        line("projector_enable", "0", LineDirection::Output, false),
        line("strobe", "1", LineDirection::Output, false),
        line("drive_enable", "2", LineDirection::Output, false, true),
        line("button", "3", LineDirection::Input),
    };
    options.lines[3].debounce_ns = kButtonDebounceNs;
    std::unique_ptr<GpioLines> gpio;
    std::string why;
    int err = open_gpiod_lines(options, gpio, &why);
    check(err == 0, "request 3 outputs and 1 input on " + chip + (err == 0 ? "" : ": " + why));
    if (err != 0) {
        return 1;
    }

    const int patterns[][3] = {{1, 0, 0}, {0, 1, 0}, {0, 0, 1}, {1, 1, 1}, {0, 0, 0}, {1, 0, 1}};
    for (const auto& pattern : patterns) {
        std::string name = "pattern";
        for (int i = 0; i < 3; ++i) {
            err = gpio->set(i, pattern[i] != 0);
            name += " " + std::to_string(pattern[i]);
        }
        bool all = true;
        for (int i = 0; i < 3; ++i) {
            bool active = false;
            all = all && gpio->get(i, active) == 0 && active == (pattern[i] != 0);
        }
        check(all, name + " reads back");
    }
    bool button = false;
    check(gpio->get(3, button) == 0, "read the input line");
    GpioEvent event;
    check(gpio->wait(event, 20) == -EAGAIN, "no input event within 20 ms");
    check(gpio->fd() >= 0, "poll-able fd");

    if (button_ms > 0) {
        std::printf("OCELLUS-GPIO-WAITING\n");
        std::fflush(stdout);
        const int64_t t_wait = monotonic_ns();
        GpioEvent press;
        GpioEvent release;
        const bool pressed = gpio->wait(press, button_ms) == 0;
        const bool released = pressed && gpio->wait(release, button_ms) == 0;
        const int64_t t_done = monotonic_ns();
        check(pressed && press.line == 3 && press.active, "button press event");
        check(released && release.line == 3 && !release.active, "button release event");
        if (pressed && released) {
            check(press.t_ns >= t_wait && release.t_ns <= t_done && press.t_ns < release.t_ns,
                "kernel timestamps inside the wait, in order");
            const int64_t width_ns = release.t_ns - press.t_ns;
            std::printf("button pulse %.1f ms, delivered %.1f ms after its edge\n", width_ns / 1e6,
                (t_done - release.t_ns) / 1e6);
            check(width_ns >= kMinPulseNs && width_ns <= kMaxPulseNs, "pulse width plausible");
        }
        check(gpio->wait(press, 0) == -EAGAIN, "no further events");
    }

    // A second request of a taken line is refused by the kernel.
    {
        GpioOptions again;
        again.chip = chip;
        again.lines = {line("again", "0", LineDirection::Output)};
        std::unique_ptr<GpioLines> other;
        err = open_gpiod_lines(again, other, &why);
        check(err == -EBUSY, "a taken line is busy (" + why + ")");
    }
    {
        GpioOptions bad;
        bad.chip = chip;
        bad.lines = {line("nope", "NO_SUCH_LINE", LineDirection::Input)};
        std::unique_ptr<GpioLines> other;
        err = open_gpiod_lines(bad, other, &why);
        check(err == -ENOENT && why.find("NO_SUCH_LINE") != std::string::npos, "unknown line name: " + why);
        bad.lines = {line("nope", "4096", LineDirection::Input)};
        err = open_gpiod_lines(bad, other, &why);
        check(err == -EINVAL && why.find("out of range") != std::string::npos, "offset out of range: " + why);
        bad.chip = "gpiochip99";
        err = open_gpiod_lines(bad, other, &why);
        check(err == -ENODEV && why.find("gpiochip99") != std::string::npos, "unknown chip: " + why);
    }

    // Close drives the safe levels: 0 on projector_enable, inactive (pin high) on the active-low
    // drive_enable. Released lines stay outputs at their last level; request them as-is, which keeps the
    // direction, and read the pins straight through libgpiod.
    check(gpio->set(0, true) == 0 && gpio->set(2, true) == 0, "enable before close");
    gpio->close();
    check(gpio->state() == GpioState::Closed, "closed");
    try {
        gpiod::chip raw(chip);
        gpiod::line p0 = raw.get_line(0);
        gpiod::line p2 = raw.get_line(2);
        p0.request({"ocellus-test", gpiod::line_request::DIRECTION_AS_IS, 0});
        p2.request({"ocellus-test", gpiod::line_request::DIRECTION_AS_IS, 0});
        check(p0.get_value() == 0, "projector_enable pin low after close");
        check(p2.get_value() == 1, "drive_enable pin high (inactive, active-low) after close");
    } catch (const std::exception& e) {
        check(false, std::string("read back the pins after close: ") + e.what());
    }
    const GpioCounters counters = gpio->counters();
    std::printf("counters: writes %llu errors %llu edges %llu\n", static_cast<unsigned long long>(counters.writes),
        static_cast<unsigned long long>(counters.errors), static_cast<unsigned long long>(counters.edges));
    std::printf("%s: %d failure(s)\n", failures == 0 ? "PASS" : "FAIL", failures);
    return failures == 0 ? 0 : 1;
}
