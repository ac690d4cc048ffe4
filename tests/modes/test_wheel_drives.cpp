// WheelDrives closed loop on the simulated CAN bus and CiA 402 drives: commands reach the wheels, an
// e-stop puts both drives into quick stop, and releasing it does not restart them: only the operator's
// reset (request_reset() or the GPIO reset button) does, and only with the e-stop released.

#include "actuators/wheel_drives.h"
#include "config/config.h"

#include <doctest/doctest.h>

#include <chrono>
#include <cmath>
#include <functional>
#include <thread>

using namespace ocellus;

namespace {

constexpr double kSpeedMps = 0.3;
constexpr auto kCommandPeriod = std::chrono::milliseconds(10);
constexpr auto kTimeout = std::chrono::seconds(5); // generous: sanitizer builds on a loaded machine

// Sends a speed command every 10 ms (as the frame loop does) until `done` holds or the timeout.
bool drive_until(WheelDrives& drives, double v_mps, const std::function<bool(const WheelDrivesSnapshot&)>& done,
    std::chrono::milliseconds at_least = std::chrono::milliseconds(0))
{
    const auto t0 = std::chrono::steady_clock::now();
    for (;;) {
        const auto now = std::chrono::steady_clock::now();
        (void)drives.command({.t_ns = 0, .v_mps = v_mps, .omega_radps = 0.0});
        if (now - t0 >= at_least && done(drives.snapshot())) {
            return true;
        }
        if (now - t0 > kTimeout) {
            return false;
        }
        std::this_thread::sleep_for(kCommandPeriod);
    }
}

bool moving(const WheelDrivesSnapshot& s)
{
    return s.measured.left_radps > 1.0 && s.measured.right_radps > 1.0;
}

bool standing(const WheelDrivesSnapshot& s)
{
    return std::abs(s.measured.left_radps) < 0.05 && std::abs(s.measured.right_radps) < 0.05;
}

} // namespace

TEST_CASE("after an e-stop the drives restart only on the operator's reset, with the e-stop released")
{
    Config config;
    bool button = false;
    SUBCASE("reset requested (HTTP control endpoint)")
    {
    }
    SUBCASE("reset button on a simulated GPIO line")
    {
        config.gpio.backend = "sim";
        config.gpio.estop_line = "estop";
        config.gpio.reset_line = "reset";
        button = true;
    }
    WheelDrives drives;
    std::string why;
    REQUIRE_MESSAGE(drives.configure(config, &why), why);
    drives.start();
    const auto reset = [&] {
        if (button) {
            drives.press_reset_button();
        } else {
            drives.request_reset();
        }
    };

    REQUIRE(drive_until(drives, kSpeedMps, moving));
    drives.press_estop(0);
    REQUIRE(drive_until(drives, kSpeedMps, [](const WheelDrivesSnapshot& s) { return s.tripped && standing(s); }));
    CHECK(drives.estop_latched());

    // A reset while the e-stop is held is refused.
    reset();
    REQUIRE(drive_until(drives, kSpeedMps, [](const WheelDrivesSnapshot& s) { return s.resets_refused == 1; }));
    CHECK(drives.snapshot().tripped);

    // Released: still stopped, however many commands arrive.
    drives.release_estop(0);
    REQUIRE(drive_until(
        drives, kSpeedMps, [](const WheelDrivesSnapshot& s) { return s.awaiting_reset; },
        std::chrono::milliseconds(300)));
    WheelDrivesSnapshot s = drives.snapshot();
    CHECK(standing(s));
    CHECK(s.resets == 0);
    CHECK(drives.estop_latched());
    CHECK(drives.status_text().find("(awaiting reset)") != std::string::npos);

    // The operator's reset: the next commands drive again.
    reset();
    REQUIRE(drive_until(drives, kSpeedMps, moving));
    s = drives.snapshot();
    CHECK(s.resets == 1);
    CHECK(s.resets_refused == 1);
    CHECK_FALSE(s.tripped);
    CHECK_FALSE(s.awaiting_reset);
    CHECK_FALSE(drives.estop_latched());
    const nlohmann::json report = drives.report();
    CHECK(report["resets"] == 1);
    CHECK(report["reset_button"] == button);
    if (button) {
        // e-stop press and release, two reset presses and releases
        const std::string gpio = report["gpio"];
        CHECK_MESSAGE(gpio.find("events=6") != std::string::npos, gpio);
    }
    drives.stop();
}

TEST_CASE("a command timeout clears on the next command, without a reset")
{
    Config config;
    config.canopen.command_timeout_ms = 100;
    WheelDrives drives;
    std::string why;
    REQUIRE_MESSAGE(drives.configure(config, &why), why);
    drives.start();
    REQUIRE(drive_until(drives, kSpeedMps, moving));
    // No commands for longer than the watchdog: quick stop.
    const auto t0 = std::chrono::steady_clock::now();
    while (!drives.snapshot().tripped && std::chrono::steady_clock::now() - t0 < kTimeout) {
        std::this_thread::sleep_for(kCommandPeriod);
    }
    const WheelDrivesSnapshot s = drives.snapshot();
    REQUIRE(s.tripped);
    CHECK(s.reason == canopen::StopReason::CommandTimeout);
    CHECK_FALSE(s.awaiting_reset);
    REQUIRE(drive_until(drives, kSpeedMps, moving));
    CHECK(drives.snapshot().resets == 0);
    drives.stop();
}
