// Guest test for the VM: wheel odometry heard listen-only on real SocketCAN, as the slam mode hears it
// on a robot whose own controller drives the wheels. The agv mode's WheelDrives is that controller here:
// its CANopen master on one raw socket of vcan0, two simulated CiA 402 wheel drives on sockets of their
// own (stepped every millisecond by a thread), and WheelOdometry on a fourth socket with its kernel
// filter. Checks: the body speeds heard are the commanded ones; the listener received only the two
// velocity TPDOs (the kernel filter) and sent nothing; each sample's time, the kernel's receive time moved
// to CLOCK_MONOTONIC, is not in the future and at most 200 ms old when polled; once the master has stopped
// (its SYNC ends, so do the drives' TPDOs) the listener says which drive went silent.
//
//   test_wheel_odometry_vcan [--interface vcan0]
//
// Exits 0 when every check passes, 1 otherwise, 77 without the interface.

#include "actuators/wheel_drives.h"
#include "actuators/wheel_odometry.h"
#include "can/socketcan_bus.h"
#include "canopen/sim_drive.h"
#include "config/config.h"

#include <atomic>
#include <cerrno>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <memory>
#include <mutex>
#include <string>
#include <thread>
#include <vector>

using namespace ocellus;

namespace {

constexpr int kSkip = 77;
constexpr int64_t kMs = 1'000'000;
constexpr double kV = 0.4;
constexpr double kOmega = 0.3;
// The poll period is 10 ms, but a software-emulated guest on a busy host oversleeps by tens of ms (29 ms
// seen). A wrong clock conversion would be off by the realtime-to-monotonic offset: years, or negative.
constexpr int64_t kMaxSampleAgeNs = 200 * kMs;

class DrivePeer {
public:
    bool open(const std::string& interface, const Config& config, std::string* why)
    {
        const int nodes[2] = {config.canopen.left_node, config.canopen.right_node};
        for (int i = 0; i < 2; ++i) {
            can::SocketCanOptions so;
            so.interface = interface;
            so.filters = {{0x000, 0x7FF}, {0x080, 0x7FF}, {static_cast<uint32_t>(nodes[i]), 0x07F}};
            so.receive_buffer_bytes = 1 << 20;
            buses_[i] = std::make_unique<can::SocketCanBus>(so);
            if (buses_[i]->open() < 0) {
                *why = buses_[i]->last_error();
                return false;
            }
            canopen::SimDriveOptions sim;
            sim.node = static_cast<uint8_t>(nodes[i]);
            sims_[i] = std::make_unique<canopen::SimulatedDrive>(*buses_[i], sim);
        }
        thread_ = std::thread([this] {
            while (!stop_.load()) {
                const int64_t now = can::monotonic_ns();
                for (auto& s : sims_) {
                    s->step(now);
                }
                std::this_thread::sleep_for(std::chrono::milliseconds(1));
            }
        });
        return true;
    }
    void stop()
    {
        stop_.store(true);
        if (thread_.joinable()) {
            thread_.join();
        }
    }
    ~DrivePeer() { stop(); }

private:
    std::unique_ptr<can::SocketCanBus> buses_[2];
    std::unique_ptr<canopen::SimulatedDrive> sims_[2];
    std::thread thread_;
    std::atomic<bool> stop_ {false};
};

} // namespace

int main(int argc, char** argv)
{
    std::string interface = "vcan0";
    for (int i = 1; i < argc; ++i) {
        const std::string a = argv[i];
        if (a == "--interface" && i + 1 < argc) {
            interface = argv[++i];
        } else {
            std::fprintf(stderr, "usage: test_wheel_odometry_vcan [--interface vcan0]\n");
            return 2;
        }
    }
    Config config;
    config.can.backend = "socketcan";
    config.can.interface = interface;
    std::string why;

    {
        can::SocketCanOptions so;
        so.interface = interface;
        can::SocketCanBus probe(so);
        if (const int err = probe.open(); err < 0) {
            std::printf("test_wheel_odometry_vcan: %s: skipped\n", probe.last_error().c_str());
            return err == -ENODEV || err == -EAFNOSUPPORT ? kSkip : 1;
        }
    }
    WheelOdometry odometry;
    if (!odometry.configure(config, &why)) {
        std::fprintf(stderr, "test_wheel_odometry_vcan: %s\n", why.c_str());
        return 1;
    }
    DrivePeer peer;
    if (!peer.open(interface, config, &why)) {
        std::fprintf(stderr, "test_wheel_odometry_vcan: the drives' sockets: %s\n", why.c_str());
        return 1;
    }
    WheelDrives drives;
    if (!drives.configure(config, &why)) {
        std::fprintf(stderr, "test_wheel_odometry_vcan: the wheel drives' master: %s\n", why.c_str());
        return 1;
    }
    drives.start();

    std::vector<OdometrySample> samples;
    int failures = 0;
    auto fail = [&](const std::string& what) {
        std::printf("test_wheel_odometry_vcan: FAIL: %s\n", what.c_str());
        ++failures;
    };
    int64_t worst_age_ns = 0;
    const auto t_end = std::chrono::steady_clock::now() + std::chrono::seconds(3);
    while (std::chrono::steady_clock::now() < t_end) {
        (void)drives.command({.t_ns = 0, .v_mps = kV, .omega_radps = kOmega});
        const std::size_t before = samples.size();
        if (odometry.poll(&samples) < 0) {
            fail("poll: " + odometry.last_error());
            break;
        }
        const int64_t now = can::monotonic_ns();
        for (std::size_t i = before; i < samples.size(); ++i) {
            const int64_t age = now - samples[i].t_ns;
            worst_age_ns = std::max(worst_age_ns, age);
            if (age < 0) {
                fail("a sample stamped " + std::to_string(-age) + " ns in the future");
            }
        }
        std::this_thread::sleep_for(std::chrono::milliseconds(10));
    }
    drives.stop();
    const WheelOdometryCounters c = odometry.counters();
    std::printf("test_wheel_odometry_vcan: on %s: %zu samples, %llu/%llu TPDOs left/right, %llu frames, %llu bad, "
                "%llu unpaired; last v %.4f m/s omega %.4f rad/s; worst age at poll %.2f ms; listener tx %llu\n",
        interface.c_str(), samples.size(), static_cast<unsigned long long>(c.left),
        static_cast<unsigned long long>(c.right), static_cast<unsigned long long>(c.frames),
        static_cast<unsigned long long>(c.bad), static_cast<unsigned long long>(c.stale),
        samples.empty() ? 0.0 : samples.back().v_mps, samples.empty() ? 0.0 : samples.back().omega_radps,
        static_cast<double>(worst_age_ns) / kMs, static_cast<unsigned long long>(odometry.bus()->counters().tx_frames));
    if (samples.size() < 100) {
        fail("fewer than 100 samples in 3 s at a 10 ms SYNC");
    } else if (std::abs(samples.back().v_mps - kV) > 0.01 * kV ||
        std::abs(samples.back().omega_radps - kOmega) > 0.01 * kOmega) {
        fail("the body speeds heard are not the commanded ones");
    }
    for (std::size_t i = 1; i < samples.size(); ++i) {
        if (samples[i].t_ns <= samples[i - 1].t_ns) {
            fail("samples out of time order at " + std::to_string(i));
            break;
        }
    }
    if (worst_age_ns > kMaxSampleAgeNs) {
        fail("a sample was older than 200 ms when polled: its receive time is off");
    }
    if (c.frames != c.left + c.right + c.bad) {
        fail("the kernel filter let other frames through");
    }
    if (odometry.bus()->counters().tx_frames != 0) {
        fail("the listener sent frames");
    }
    // The master has stopped: no more SYNC, no more TPDOs.
    std::this_thread::sleep_for(std::chrono::milliseconds(300));
    (void)odometry.poll(&samples);
    const std::string stale = odometry.staleness(can::monotonic_ns());
    std::printf("test_wheel_odometry_vcan: after the master stopped: %s\n", stale.c_str());
    if (stale.find("no velocity TPDO from node 1 (0x281) for") == std::string::npos) {
        fail("the silence after the master stopped is not named");
    }
    peer.stop();
    std::printf("test_wheel_odometry_vcan: %s\n", failures == 0 ? "PASS" : "FAIL");
    return failures == 0 ? 0 : 1;
}
