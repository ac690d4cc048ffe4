// Guest test for the VM: the head on real SocketCAN. The head mode's HeadRunner steps the CANopen
// master of four joints in real time on its own raw socket on vcan0, as it does on a robot; four
// simulated CiA 402 drives answer on sockets of their own, stepped every millisecond by a second
// thread. The scenario of tests/head/runner_scenario.h runs on top: homing (CiA 402 homing mode), a
// synchronised move checked against the drives' true positions, an e-stop that quick-stops every drive,
// release and reset, and the quick stop that stopping the runner leaves on the drives.
//
//   test_head_vcan [--interface vcan0] [--max-estop-ms X]
//
// Exits 0 when the scenario passes and the e-stop reached every drive within X ms (default 50: a
// software-emulated guest with one CPU for three threads), 1 otherwise, 77 without the interface.

#include "actuators/head_runner.h"
#include "can/socketcan_bus.h"
#include "canopen/sim_drive.h"
#include "four_joints.h"
#include "runner_scenario.h"

#include <cerrno>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <memory>
#include <mutex>
#include <string>
#include <thread>

using namespace ocellus;
using head::Axis;

namespace {

constexpr int kSkip = 77;
constexpr int64_t kPeerStepNs = 1'000'000;
constexpr double kShutdownWaitS = 1.0;
constexpr int kDriveReceiveBufferBytes = 1 << 20;
constexpr int64_t kSyncPeriodNs = 10'000'000; // canopen.sync_period_ms's default, as the head mode runs

// The simulated drives on their own sockets, stepped by their own thread.
class DrivePeer {
public:
    bool open(const std::string& interface, const HeadDrivesOptions& options, std::string* why)
    {
        for (const Axis a : head_scenario::kJoints) {
            const std::size_t i = head::index(a);
            // As a drive's controller would, each takes only NMT, SYNC and its own node's frames from
            // the kernel, and has room for a burst while its thread waits for the CPU.
            const canopen::SimDriveOptions sim = sim_drive_options(options, a);
            can::SocketCanOptions so;
            so.interface = interface;
            so.filters = {{0x000, 0x7FF}, {0x080, 0x7FF}, {sim.node, 0x07F}};
            so.receive_buffer_bytes = kDriveReceiveBufferBytes;
            buses_[i] = std::make_unique<can::SocketCanBus>(so);
            if (const int err = buses_[i]->open(); err < 0) {
                *why = buses_[i]->last_error();
                return false;
            }
            sims_[i] = std::make_unique<canopen::SimulatedDrive>(*buses_[i], sim);
        }
        options_ = options;
        return true;
    }
    void start()
    {
        thread_ = std::thread([this] {
            while (!stop_.load()) {
                {
                    std::lock_guard lock(mutex_);
                    const int64_t now = can::monotonic_ns();
                    for (auto& s : sims_) {
                        if (s) {
                            s->step(now);
                        }
                    }
                }
                std::this_thread::sleep_for(std::chrono::nanoseconds(kPeerStepNs));
            }
        });
    }
    void stop()
    {
        stop_.store(true);
        if (thread_.joinable()) {
            thread_.join();
        }
    }
    can::CanCounters counters()
    {
        std::lock_guard lock(mutex_);
        can::CanCounters sum;
        for (auto& b : buses_) {
            if (b) {
                const can::CanCounters c = b->counters();
                sum.rx_drops += c.rx_drops;
                sum.tx_overflow += c.tx_overflow;
                sum.tx_expired += c.tx_expired;
                sum.tx_errors += c.tx_errors;
            }
        }
        return sum;
    }
    head_scenario::DriveSide side()
    {
        head_scenario::DriveSide s;
        s.true_position = [this](Axis a) {
            std::lock_guard lock(mutex_);
            return sim_joint_position(options_, a, sims_[head::index(a)]->physical_counts());
        };
        s.state = [this](Axis a) {
            std::lock_guard lock(mutex_);
            return sims_[head::index(a)]->state();
        };
        return s;
    }

private:
    HeadDrivesOptions options_;
    std::array<std::unique_ptr<can::SocketCanBus>, head::kAxisCount> buses_;
    std::array<std::unique_ptr<canopen::SimulatedDrive>, head::kAxisCount> sims_;
    std::mutex mutex_;
    std::thread thread_;
    std::atomic<bool> stop_ {false};
};

} // namespace

int main(int argc, char** argv)
{
    std::string interface = "vcan0";
    double max_estop_ms = 50.0;
    for (int i = 1; i < argc; ++i) {
        const std::string a = argv[i];
        if (a == "--interface" && i + 1 < argc) {
            interface = argv[++i];
        } else if (a == "--max-estop-ms" && i + 1 < argc) {
            max_estop_ms = std::atof(argv[++i]);
        } else {
            std::fprintf(stderr, "usage: test_head_vcan [--interface vcan0] [--max-estop-ms X]\n");
            return 2;
        }
    }
    HeadRunnerOptions o;
    std::string why;
    if (!head_rig::four_joint_options(&o.drives, &why)) {
        std::fprintf(stderr, "test_head_vcan: %s\n", why.c_str());
        return 1;
    }
    o.drives.sim_start[head::index(Axis::NeckPan)] = 0.2;
    o.drives.sim_start[head::index(Axis::LeftPan)] = -0.1;
    o.drives.simulated = false;
    o.drives.sync_period_ns = kSyncPeriodNs;
    o.realtime = true;

    can::SocketCanOptions so;
    so.interface = interface;
    can::SocketCanBus master(so);
    if (const int err = master.open(); err < 0) {
        std::printf("test_head_vcan: %s: skipped\n", master.last_error().c_str());
        return err == -ENODEV || err == -EAFNOSUPPORT ? kSkip : 1;
    }
    DrivePeer peer;
    if (!peer.open(interface, o.drives, &why)) {
        std::fprintf(stderr, "test_head_vcan: the drives' sockets: %s\n", why.c_str());
        return 1;
    }
    peer.start();
    o.drives.bus = &master;
    HeadRunner runner;
    if (!runner.configure(o, &why)) {
        std::fprintf(stderr, "test_head_vcan: %s\n", why.c_str());
        peer.stop();
        return 1;
    }
    runner.start();
    const head_scenario::DriveSide side = peer.side();
    head_scenario::Result r;
    const bool ok = head_scenario::run(runner, side, &r);
    runner.stop();
    std::printf("test_head_vcan: on %s: homing %.3f s, move %.3f s (error %.2e rad), e-stop %.2f ms, reset %.1f ms; "
                "%llu steps, %llu late, worst %.2f ms; %llu reads, tx %llu rx %llu frames\n",
        interface.c_str(), r.homing_s, r.move_s, r.move_error, r.estop_ms, r.reset_ms,
        static_cast<unsigned long long>(r.counters.steps), static_cast<unsigned long long>(r.counters.late_steps),
        static_cast<double>(r.counters.max_late_ns) * 1e-6, static_cast<unsigned long long>(r.reads),
        static_cast<unsigned long long>(master.counters().tx_frames),
        static_cast<unsigned long long>(master.counters().rx_frames));
    int rc = 0;
    if (!ok) {
        std::printf("test_head_vcan: FAIL: %s\n", r.failure.c_str());
        const can::CanCounters m = master.counters();
        const can::CanCounters p = peer.counters();
        std::printf("test_head_vcan: master rx_drops %llu tx_overflow %llu tx_expired %llu tx_errors %llu; drives "
                    "rx_drops %llu tx_overflow %llu tx_expired %llu tx_errors %llu\n",
            (unsigned long long)m.rx_drops, (unsigned long long)m.tx_overflow, (unsigned long long)m.tx_expired,
            (unsigned long long)m.tx_errors, (unsigned long long)p.rx_drops, (unsigned long long)p.tx_overflow,
            (unsigned long long)p.tx_expired, (unsigned long long)p.tx_errors);
        for (const Axis a : head_scenario::kJoints) {
            const canopen::Cia402Drive* d = runner.drives().drive(a);
            std::printf("test_head_vcan: %s: %s%s, %s (0x%04x), peer %s; %s %s\n", head::to_string(a),
                d->configured() ? "configured" : "not configured", d->held() ? ", held" : "",
                canopen::to_string(d->state()), d->statusword(), canopen::to_string(side.state(a)),
                canopen::format_counters(d->counters()).c_str(), d->last_error().c_str());
        }
        rc = 1;
    } else if (r.estop_ms > max_estop_ms) {
        std::printf("test_head_vcan: FAIL: the e-stop took %.2f ms to stop every drive (bound %.0f ms)\n", r.estop_ms,
            max_estop_ms);
        rc = 1;
    } else {
        // Stopping the runner quick-stopped every drive: the peer, still stepping, must see it.
        const int64_t until = can::monotonic_ns() + static_cast<int64_t>(kShutdownWaitS * 1e9);
        // Quick Stop Active, or Switch On Disabled when the stop came before a drive was enabled again
        // after the reset (CiA 402 transitions 7 and 10): either way no torque, and only the master's
        // stop puts a drive there.
        const auto stopped = [&] {
            for (const Axis a : head_scenario::kJoints) {
                const canopen::DriveState st = side.state(a);
                if (st != canopen::DriveState::QuickStopActive && st != canopen::DriveState::SwitchOnDisabled) {
                    return false;
                }
            }
            return true;
        };
        while (!stopped() && can::monotonic_ns() < until) {
            std::this_thread::sleep_for(std::chrono::milliseconds(2));
        }
        if (!stopped()) {
            std::string states;
            for (const Axis a : head_scenario::kJoints) {
                states += std::string(" ") + head::to_string(a) + ": " + canopen::to_string(side.state(a)) + ";";
            }
            std::printf(
                "test_head_vcan: FAIL: the drives are not in quick stop after the runner stopped:%s\n", states.c_str());
            rc = 1;
        }
    }
    peer.stop();
    if (rc == 0) {
        std::printf("test_head_vcan: ok\n");
    }
    return rc;
}
