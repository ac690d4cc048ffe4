#pragma once
// One scenario for a head whose drives a HeadRunner steps in real time: homing, a synchronised move of
// two joints checked against the drives' true positions, an e-stop that must quick-stop every drive, a
// release and reset back to Operation Enabled, and the quick stop that stop() leaves behind. A second
// thread reads the joints through with() all along. Used on simulated drives stepped by the runner
// (tests/head/test_head_runner.cpp) and on simulated drives behind the kernel's vcan
// (tests/vmdrivers/test_head_vcan.cpp), so it reports failures as text and depends on no test framework.

#include "actuators/head_runner.h"
#include "can/can_bus.h"

#include <atomic>
#include <cmath>
#include <cstdio>
#include <functional>
#include <string>
#include <thread>

namespace head_scenario {

using namespace ocellus;
using head::Axis;

// How the scenario sees the drives' side (the simulated drives wherever they run).
struct DriveSide {
    std::function<double(Axis)> true_position; // joint units
    std::function<canopen::DriveState(Axis)> state;
};

struct Result {
    double homing_s = -1;
    double move_s = -1;
    double move_error = -1; // largest |true position - target| after the move, joint units
    double estop_ms = -1; // from the press to every drive in quick stop
    double reset_ms = -1; // from the reset to every drive back in Operation Enabled
    uint64_t reads = 0; // with() calls of the reader thread
    HeadRunnerCounters counters;
    std::string failure;
};

inline constexpr Axis kJoints[] = {Axis::NeckPan, Axis::NeckTilt, Axis::LeftPan, Axis::RightPan};
inline constexpr double kPanTarget = 0.3;
inline constexpr double kEyeTarget = -0.1;

inline bool wait_for(HeadRunner& runner, const std::function<bool()>& done, double limit_s)
{
    const int64_t until = runner.now_ns() + static_cast<int64_t>(limit_s * 1e9);
    while (!done()) {
        const int64_t now = runner.now_ns();
        if (now >= until) {
            return false;
        }
        runner.advance_to(now + 2'000'000);
    }
    return true;
}

inline bool all_in(const DriveSide& side, canopen::DriveState s)
{
    for (const Axis a : kJoints) {
        if (side.state(a) != s) {
            return false;
        }
    }
    return true;
}

// The runner is configured with the four joints of kJoints present, and started.
inline bool run(HeadRunner& runner, const DriveSide& side, Result* r)
{
    std::atomic<bool> done {false};
    std::atomic<uint64_t> reads {0};
    std::thread reader([&] {
        while (!done.load()) {
            const head::JointVector q = runner.with([](const HeadDrives& d, int64_t) { return d.positions(); });
            if (std::isfinite(q[0])) {
                reads.fetch_add(1);
            }
            std::this_thread::sleep_for(std::chrono::milliseconds(1));
        }
    });
    const auto fail = [&](const std::string& what) {
        r->failure = what + " (" + runner.status_text() + ")";
        for (const Axis a : kJoints) {
            r->failure += std::string("; ") + head::to_string(a) + ": drive " + canopen::to_string(side.state(a)) +
                ", master sees " + runner.with([a](HeadDrives& d, int64_t) {
                    const canopen::Cia402Drive* c = d.drive(a);
                    return std::string(canopen::to_string(c->state())) + (c->held() ? " (held)" : "") + ", axis " +
                        head::to_string(d.motion().axis(a).mode());
                });
        }
        done.store(true);
        reader.join();
        return false;
    };
    const int64_t t0 = runner.now_ns();
    if (!wait_for(
            runner, [&] { return runner.with([](const HeadDrives& d, int64_t) { return d.homed(); }); }, 10.0)) {
        return fail("the head did not home within 10 s");
    }
    r->homing_s = static_cast<double>(runner.now_ns() - t0) * 1e-9;

    const head::JointTarget targets[] = {{Axis::NeckPan, kPanTarget}, {Axis::LeftPan, kEyeTarget}};
    const int64_t t1 = runner.now_ns();
    const bool accepted = runner.with(
        [&](HeadDrives& d, int64_t now) { return d.motion().move(targets, now) == head::CommandResult::Ok; });
    if (!accepted) {
        return fail("the move was refused");
    }
    const auto settled = [&] {
        return runner.with([](const HeadDrives& d, int64_t) {
            return d.motion().axis(Axis::NeckPan).settled(2e-3) && d.motion().axis(Axis::LeftPan).settled(2e-3);
        });
    };
    if (!wait_for(runner, settled, 5.0)) {
        return fail("the move did not settle within 5 s");
    }
    r->move_s = static_cast<double>(runner.now_ns() - t1) * 1e-9;
    runner.advance_to(runner.now_ns() + 100'000'000);
    r->move_error = std::max(std::abs(side.true_position(Axis::NeckPan) - kPanTarget),
        std::abs(side.true_position(Axis::LeftPan) - kEyeTarget));
    if (!(r->move_error < 5e-3)) {
        return fail("the joints ended " + std::to_string(r->move_error) + " from their targets");
    }

    const int64_t t2 = runner.now_ns();
    runner.with([](HeadDrives& d, int64_t now) { d.press_estop(now); });
    if (!wait_for(
            runner, [&] { return all_in(side, canopen::DriveState::QuickStopActive); }, 1.0)) {
        return fail("an e-stop did not quick-stop every drive within 1 s");
    }
    r->estop_ms = static_cast<double>(runner.now_ns() - t2) * 1e-6;
    if (!runner.with([](const HeadDrives& d, int64_t) { return d.tripped(); })) {
        return fail("the drives stopped but the head is not tripped");
    }

    runner.with([](HeadDrives& d, int64_t now) { d.release_estop(now); });
    const auto reset = [&] { return runner.with([](HeadDrives& d, int64_t now) { return d.reset(now) == 0; }); };
    if (!wait_for(runner, reset, 1.0)) {
        return fail("the reset was refused for 1 s after the release");
    }
    const int64_t t3 = runner.now_ns();
    const auto back = [&] {
        return all_in(side, canopen::DriveState::OperationEnabled) &&
            runner.with([](const HeadDrives& d, int64_t) { return !d.tripped() && !d.motion().any_fault(); });
    };
    if (!wait_for(runner, back, 2.0)) {
        return fail("the drives did not come back within 2 s of the reset");
    }
    r->reset_ms = static_cast<double>(runner.now_ns() - t3) * 1e-6;

    done.store(true);
    reader.join();
    r->reads = reads.load();
    r->counters = runner.counters();
    runner.stop();
    return true;
}

} // namespace head_scenario
