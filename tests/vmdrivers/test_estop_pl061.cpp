// Guest test for the arm64 VM: e-stop latency on the real kernel, from a PL061 GPIO edge to the quick-stop
// frame on vcan0.
//
//   test_estop_pl061 [--trials N] [--wait-ms N] [--max-ms X]
//
// The e-stop input is PL061 line 3 of QEMU's virt machine (its power button: the monitor's
// `system_powerdown` pulses it high for about 100 ms) read through the libgpiod backend, with no software
// debounce; the CANopen master, its safety supervisor and the simulated CiA 402 drive each use their own
// raw socket on vcan0, and a third socket watches the bus. For each trial the drive is enabled, the test
// prints "OCELLUS-ESTOP-ARMED-<n>" (the host answers with system_powerdown), and measures from the edge's
// kernel timestamp (CLOCK_MONOTONIC) to the SO_TIMESTAMP of the quick-stop RPDO1 at the watching socket
// (CLOCK_REALTIME, converted with the offset between the clocks). Exits 0 when every trial tripped and
// the quick stop reached the bus within X ms (default 5, the goal that the host measurement
// test_estop_latency asserts; a software-emulated guest on a shared host needs more headroom), 1
// otherwise, 77 without gpiochip0 or vcan0.

#include "can/socketcan_bus.h"
#include "canopen/cia402.h"
#include "canopen/sim_drive.h"
#include "canopen/supervisor.h"
#include "gpio/gpiod_lines.h"

#include <algorithm>
#include <atomic>
#include <cerrno>
#include <chrono>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <functional>
#include <memory>
#include <net/if.h>
#include <string>
#include <thread>
#include <unistd.h>
#include <vector>

using namespace ocellus;
using namespace ocellus::canopen;

namespace {

constexpr int kSkip = 77;

// The e-stop as a GPIO input line: edges with kernel timestamps through GpioLines::wait().
class GpioEstop final : public EstopInput {
public:
    explicit GpioEstop(GpioLines& lines) : lines_(lines) { }
    int fd() const override { return lines_.fd(); }
    int read(EstopEvent& out) override
    {
        GpioEvent e;
        const int rc = lines_.wait(e, 0);
        if (rc != 0) {
            return rc == -ETIMEDOUT ? -EAGAIN : rc;
        }
        level_.store(e.active);
        out.pressed = e.active;
        out.t_ns = e.t_ns;
        edge_ns_.store(e.active ? e.t_ns : edge_ns_.load());
        return 0;
    }
    bool pressed() const override { return level_.load(); }
    int64_t last_press_ns() const { return edge_ns_.load(); }

private:
    GpioLines& lines_;
    std::atomic<bool> level_ {false};
    std::atomic<int64_t> edge_ns_ {0};
};

bool wait_for(const std::function<bool()>& done, int timeout_ms)
{
    const auto until = std::chrono::steady_clock::now() + std::chrono::milliseconds(timeout_ms);
    while (std::chrono::steady_clock::now() < until) {
        if (done()) {
            return true;
        }
        std::this_thread::sleep_for(std::chrono::microseconds(500));
    }
    return done();
}

int failures = 0;

void check(bool ok, const std::string& what)
{
    std::printf("%s %s\n", ok ? "ok  " : "FAIL", what.c_str());
    if (!ok) {
        ++failures;
    }
}

} // namespace

int main(int argc, char** argv)
{
    int trials = 3;
    int wait_ms = 10'000;
    double max_ms = 5.0;
    for (int i = 1; i < argc; ++i) {
        const std::string arg = argv[i];
        if (arg == "--trials" && i + 1 < argc) {
            trials = std::atoi(argv[++i]);
        } else if (arg == "--wait-ms" && i + 1 < argc) {
            wait_ms = std::atoi(argv[++i]);
        } else if (arg == "--max-ms" && i + 1 < argc) {
            max_ms = std::atof(argv[++i]);
        } else {
            std::fprintf(stderr, "test_estop_pl061: unknown or incomplete argument '%s'\n", arg.c_str());
            return 2;
        }
    }
    if (access("/dev/gpiochip0", F_OK) != 0 || if_nametoindex("vcan0") == 0) {
        std::printf("skipped: needs /dev/gpiochip0 and vcan0\n");
        return kSkip;
    }

    GpioOptions go;
    go.chip = "gpiochip0";
    go.consumer = "ocellus-estop";
    LineConfig button;
    button.name = "estop";
    button.line = "3";
    button.direction = LineDirection::Input;
    go.lines = {button};
    std::unique_ptr<GpioLines> gpio;
    std::string why;
    if (open_gpiod_lines(go, gpio, &why) != 0) {
        std::printf("FAIL: e-stop line: %s\n", why.c_str());
        return 1;
    }
    GpioEstop estop(*gpio);

    can::SocketCanOptions o;
    o.interface = "vcan0";
    can::SocketCanOptions watch = o;
    watch.receive_buffer_bytes = 1 << 20;
    can::SocketCanBus master_bus(o), drive_bus(o), monitor(watch);
    const int rc_master = master_bus.open();
    const int rc_drive = drive_bus.open();
    const int rc_monitor = monitor.open();
    if (rc_master != 0 || rc_drive != 0 || rc_monitor != 0) {
        std::printf("FAIL: open vcan0: %s%s%s\n", master_bus.last_error().c_str(), drive_bus.last_error().c_str(),
            monitor.last_error().c_str());
        return 1;
    }
    SimulatedDrive sim(drive_bus);
    Cia402Drive drive(master_bus, DriveOptions {});
    SupervisorOptions so;
    so.command_timeout_ns = 0; // the e-stop alone trips here: under emulation on a shared host a
    so.stop_on_heartbeat_loss = false; // heartbeat can come late, and that is not what is measured
    SafetySupervisor supervisor({&drive}, &estop, so);
    CanopenMaster master(master_bus);
    master.add(drive);
    master.set_supervisor(&supervisor, &estop);

    std::atomic<bool> stop {false};
    std::atomic<bool> want_enable {false};
    std::atomic<int> state {static_cast<int>(DriveState::Unknown)};
    std::atomic<bool> configured {false};
    std::atomic<bool> tripped {false};
    std::thread drive_thread([&] {
        while (!stop.load()) {
            sim.step(can::monotonic_ns());
            drive_bus.wait(1);
        }
    });
    // The watching node: the SO_TIMESTAMP of the first quick-stop RPDO1 after each arming.
    std::atomic<bool> armed {false};
    std::atomic<int64_t> wire_real_ns {0};
    std::thread monitor_thread([&] {
        can::CanFrame f;
        while (!stop.load()) {
            if (monitor.wait(5) != 0) {
                continue;
            }
            while (monitor.receive(f) == 0) {
                const uint16_t word = static_cast<uint16_t>(f.data[0] | f.data[1] << 8);
                if (f.id == 0x201 && f.len >= 2 && (word & cw::kCommandMask) == cw::kQuickStop &&
                    armed.exchange(false)) {
                    wire_real_ns.store(f.t_ns);
                }
            }
        }
    });
    std::thread master_thread([&] {
        drive.configure(can::monotonic_ns());
        while (!stop.load()) {
            // reset() refuses while a heartbeat is late (which a loaded emulated guest sees): retry.
            if (want_enable.load() && supervisor.reset(can::monotonic_ns()) == 0) {
                want_enable.store(false);
                drive.enable();
            }
            master.spin_once(2);
            configured.store(drive.configured());
            state.store(static_cast<int>(drive.state()));
            tripped.store(supervisor.tripped());
        }
    });

    std::vector<double> latencies_ms;
    if (!wait_for([&] { return configured.load(); }, 10'000)) {
        check(false, "drive configured over vcan0");
    }
    bool ready = configured.load();
    for (int trial = 1; trial <= trials && ready; ++trial) {
        want_enable.store(true);
        ready = wait_for(
            [&] { return state.load() == static_cast<int>(DriveState::OperationEnabled) && !tripped.load(); }, 5000);
        check(ready, "trial " + std::to_string(trial) + ": drive enabled");
        if (!ready) {
            break;
        }
        wire_real_ns.store(0);
        armed.store(true);
        const int64_t offset_ns = can::realtime_ns() - can::monotonic_ns();
        std::printf("OCELLUS-ESTOP-ARMED-%d\n", trial);
        std::fflush(stdout);
        const bool trip = wait_for([&] { return tripped.load(); }, wait_ms);
        check(trip, "trial " + std::to_string(trial) + ": the e-stop edge tripped the supervisor");
        if (!trip) {
            break;
        }
        const int64_t edge_ns = estop.last_press_ns();
        const bool seen = wait_for([&] { return wire_real_ns.load() != 0; }, 1000);
        const int64_t wire_ns = seen ? wire_real_ns.load() - offset_ns : 0;
        check(seen, "trial " + std::to_string(trial) + ": quick-stop RPDO1 seen on vcan0");
        if (wire_ns != 0) {
            const double ms = static_cast<double>(wire_ns - edge_ns) * 1e-6;
            latencies_ms.push_back(ms);
            std::printf("trial %d: e-stop edge -> quick-stop frame on vcan0 %.3f ms\n", trial, ms);
            char bound[32];
            std::snprintf(bound, sizeof bound, "%.1f", max_ms);
            check(ms > -0.5 && ms < max_ms, "trial " + std::to_string(trial) + ": under " + bound + " ms");
        }
        check(wait_for([&] { return state.load() == static_cast<int>(DriveState::QuickStopActive); }, 2000),
            "trial " + std::to_string(trial) + ": drive in quick stop");
        ready = wait_for([&] { return !estop.pressed(); }, 3000);
        check(ready, "trial " + std::to_string(trial) + ": released");
    }
    stop.store(true);
    drive_thread.join();
    master_thread.join();
    monitor_thread.join();
    if (!drive.configured()) {
        std::printf("drive not configured: %s (SDO transfers %llu, config failed %d)\n", drive.last_error().c_str(),
            static_cast<unsigned long long>(drive.counters().sdo_transfers), drive.config_failed() ? 1 : 0);
    }
    check(static_cast<int>(latencies_ms.size()) == trials, std::to_string(latencies_ms.size()) + " trials measured");
    if (!latencies_ms.empty()) {
        std::sort(latencies_ms.begin(), latencies_ms.end());
        std::printf("figures: e-stop edge (PL061 line 3) -> quick-stop frame on vcan0: median %.3f ms, max %.3f ms "
                    "(%zu trials); %s\n",
            latencies_ms[latencies_ms.size() / 2], latencies_ms.back(), latencies_ms.size(),
            format_counters(supervisor.counters()).c_str());
    }
    std::printf("%s: %d failure(s)\n", failures == 0 ? "PASS" : "FAIL", failures);
    return failures == 0 ? 0 : 1;
}
