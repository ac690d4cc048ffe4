// Time from an e-stop edge to the quick-stop frame on the bus, with the CANopen master, the
// simulated drive and a monitor each on their own thread on the virtual bus, in real time. The edge
// comes from the simulated e-stop input, or from a simulated GPIO input line (real-time clock, edges
// injected from the test thread) read through GpioEstop, as the wheel drives read the e-stop line.
// Prints the median and maximum over the trials; asserts the median and 90th percentile < 5 ms
// (the goal). "edge -> wire" is the hub's time stamp of the frame (CLOCK_REALTIME, like
// SO_TIMESTAMP) minus the edge's; "edge -> receiver" adds the monitor thread's wake-up.
#include "rig.h"

#include "actuators/gpio_estop.h"
#include "gpio/sim_gpio.h"

#include <doctest/doctest.h>

#include <algorithm>
#include <atomic>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <thread>
#include <vector>

using namespace rig;

namespace {

double percentile(std::vector<double> v, double p)
{
    std::sort(v.begin(), v.end());
    const auto i = static_cast<std::size_t>(std::lround(p * static_cast<double>(v.size() - 1)));
    return v[i];
}

bool wait_for(const std::function<bool()>& done, int timeout_ms)
{
    const auto until = std::chrono::steady_clock::now() + std::chrono::milliseconds(timeout_ms);
    while (std::chrono::steady_clock::now() < until) {
        if (done()) {
            return true;
        }
        std::this_thread::sleep_for(std::chrono::microseconds(200));
    }
    return done();
}

} // namespace

TEST_CASE("e-stop edge to quick-stop frame on the bus")
{
    constexpr int kTrials = 30;
    constexpr double kGoalMs = 5.0;
    can::VirtualCanHub hub("vcan0");
    can::VirtualCanBus master_bus(hub), drive_bus(hub), monitor(hub, big_queue());
    SimulatedDrive sim(drive_bus);
    Cia402Drive drive(master_bus, DriveOptions {});

    SimulatedEstop sim_estop;
    std::unique_ptr<SimGpioLines> lines;
    std::unique_ptr<GpioEstop> gpio_estop;
    EstopInput* estop = &sim_estop;
    std::function<void(bool)> set_estop = [&](bool pressed) {
        if (pressed) {
            sim_estop.press(can::monotonic_ns());
        } else {
            sim_estop.release(can::monotonic_ns());
        }
    };
    const char* source = "simulated e-stop input";
    SUBCASE("simulated e-stop input") { }
    SUBCASE("simulated GPIO line through GpioEstop")
    {
        GpioOptions go;
        LineConfig line;
        line.name = "estop";
        line.line = "estop";
        line.direction = LineDirection::Input;
        line.active_low = true;
        line.debounce = DebounceMode::Leading;
        go.lines.push_back(line);
        SimGpioOptions so;
        so.real_time = true;
        std::string why;
        REQUIRE_MESSAGE(open_sim_gpio(go, so, lines, &why) == 0, why);
        gpio_estop = std::make_unique<GpioEstop>(*lines, lines->find("estop"));
        estop = gpio_estop.get();
        set_estop = [&](bool pressed) { REQUIRE(lines->inject("estop", !pressed) == 0); }; // active low
        source = "simulated GPIO line";
    }
    SafetySupervisor supervisor({&drive}, estop, no_watchdog());
    CanopenMaster master(master_bus);
    master.add(drive);
    master.set_supervisor(&supervisor, estop);

    std::atomic<bool> stop {false};
    std::atomic<bool> want_enable {false};
    std::atomic<int> drive_state {static_cast<int>(DriveState::Unknown)};
    std::atomic<bool> configured {false};
    std::atomic<int> stop_reason {static_cast<int>(StopReason::None)};
    std::atomic<uint64_t> heartbeat_trips {0};
    std::atomic<bool> armed {false};
    std::atomic<int64_t> rx_mono_ns {0};
    std::atomic<int64_t> wire_real_ns {0};

    std::thread drive_thread([&] {
        while (!stop.load()) {
            sim.step(can::monotonic_ns());
            drive_bus.wait(1);
        }
    });
    std::thread master_thread([&] {
        drive.configure(can::monotonic_ns());
        while (!stop.load()) {
            // Re-enable only once the supervisor accepted the reset: until the release of the last press
            // has been read, reset() refuses (-EBUSY), and a drive enabled anyway would make the next
            // press a repeat of the stop still in force (not a new trip). Until the drive is enabled, as
            // another stop may come first: on a host too busy to run the simulated drive's thread for
            // 100 ms its heartbeat is lost, and the supervisor stops the drive for that.
            if (want_enable.load() && drive.state() != DriveState::OperationEnabled &&
                supervisor.reset(can::monotonic_ns()) == 0) {
                drive.enable();
            }
            master.spin_once(2);
            configured.store(drive.configured());
            drive_state.store(static_cast<int>(drive.state()));
            stop_reason.store(static_cast<int>(supervisor.reason()));
            heartbeat_trips.store(supervisor.counters().heartbeat_trips);
        }
    });
    std::thread monitor_thread([&] {
        can::CanFrame f;
        while (!stop.load()) {
            if (monitor.wait(5) != 0) {
                continue;
            }
            while (monitor.receive(f) == 0) {
                const uint16_t word = static_cast<uint16_t>(f.data[0] | f.data[1] << 8);
                if (f.id == 0x201 && (word & cw::kCommandMask) == cw::kQuickStop && armed.exchange(false)) {
                    rx_mono_ns.store(can::monotonic_ns());
                    wire_real_ns.store(f.t_ns);
                }
            }
        }
    });

    // A failed REQUIRE below leaves by an exception: the threads are stopped and joined on the way out, so
    // the failure is reported instead of ending in std::terminate.
    struct StopAndJoin {
        std::atomic<bool>& stop;
        std::thread* threads[3];
        ~StopAndJoin()
        {
            stop.store(true);
            for (std::thread* t : threads) {
                if (t->joinable()) {
                    t->join();
                }
            }
        }
    } stop_and_join {stop, {&drive_thread, &master_thread, &monitor_thread}};

    REQUIRE(wait_for([&] { return configured.load(); }, 5000));
    std::vector<double> to_wire_ms, to_receiver_ms;
    for (int trial = 0; trial < kTrials; ++trial) {
        want_enable.store(true);
        const bool enabled =
            wait_for([&] { return drive_state.load() == static_cast<int>(DriveState::OperationEnabled); }, 5000);
        REQUIRE_MESSAGE(enabled,
            "trial " << trial << ": drive " << to_string(static_cast<DriveState>(drive_state.load()))
                     << ", stopped for " << to_string(static_cast<StopReason>(stop_reason.load())) << ", "
                     << heartbeat_trips.load() << " heartbeat trips");
        want_enable.store(false);
        std::this_thread::sleep_for(std::chrono::microseconds(500 + 317 * (trial % 7))); // off the SYNC phase
        rx_mono_ns.store(0);
        armed.store(true);
        const int64_t edge_real = can::realtime_ns();
        const int64_t edge_mono = can::monotonic_ns();
        set_estop(true);
        REQUIRE(wait_for([&] { return rx_mono_ns.load() != 0; }, 5000));
        to_receiver_ms.push_back(static_cast<double>(rx_mono_ns.load() - edge_mono) * 1e-6);
        to_wire_ms.push_back(static_cast<double>(wire_real_ns.load() - edge_real) * 1e-6);
        REQUIRE(wait_for([&] { return drive_state.load() == static_cast<int>(DriveState::QuickStopActive); }, 5000));
        set_estop(false);
    }
    stop.store(true);
    drive_thread.join();
    master_thread.join();
    monitor_thread.join();

    const double wire_median = percentile(to_wire_ms, 0.5);
    const double wire_p90 = percentile(to_wire_ms, 0.9);
    const double wire_max = percentile(to_wire_ms, 1.0);
    const double rx_median = percentile(to_receiver_ms, 0.5);
    const double rx_max = percentile(to_receiver_ms, 1.0);
    std::printf("%s: e-stop edge -> quick-stop frame on the wire: median %.3f ms, p90 %.3f ms, max %.3f ms "
                "(%d trials)\n",
        source, wire_median, wire_p90, wire_max, kTrials);
    std::printf("e-stop edge -> frame at another node:        median %.3f ms, max %.3f ms (heartbeat trips: %llu)\n",
        rx_median, rx_max, static_cast<unsigned long long>(supervisor.counters().heartbeat_trips));
    CHECK(wire_median < kGoalMs);
    CHECK(wire_p90 < kGoalMs);
    CHECK(rx_median < kGoalMs);
    CHECK(supervisor.counters().estop_trips == kTrials);
}
