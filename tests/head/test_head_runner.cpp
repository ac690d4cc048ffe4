// HeadRunner: the head's drives stepped on a thread of their own in real time (simulated drives on the
// virtual bus, stepped by the same thread), and stepped by the owner in the head's own time.
#include "actuators/head_runner.h"
#include "head_rig.h"
#include "runner_scenario.h"

#include <doctest/doctest.h>

using namespace ocellus;
using head::Axis;

TEST_CASE("a head on its own thread: homes, moves, e-stops, resets and is left quick-stopped")
{
    HeadRunnerOptions o;
    o.drives = head_rig::four_joints();
    o.drives.sim_start[head::index(Axis::NeckPan)] = 0.2;
    o.drives.sim_start[head::index(Axis::LeftPan)] = -0.1;
    o.realtime = true;
    HeadRunner runner;
    std::string why;
    REQUIRE_MESSAGE(runner.configure(o, &why), why);
    CHECK(runner.realtime());
    const int64_t started = runner.now_ns();
    runner.start();
    CHECK(runner.running());
    // The simulated drives live inside the runner: read them between two of its steps.
    head_scenario::DriveSide side;
    side.true_position = [&](Axis a) {
        return runner.with([a](const HeadDrives& d, int64_t) { return d.sim_true_position(a); });
    };
    side.state = [&](Axis a) { return runner.with([a](HeadDrives& d, int64_t) { return d.sim_drive(a)->state(); }); };
    head_scenario::Result r;
    const bool ok = head_scenario::run(runner, side, &r);
    MESSAGE("real-time runner, simulated drives: homing "
        << r.homing_s << " s, move " << r.move_s << " s (error " << r.move_error << " rad), e-stop " << r.estop_ms
        << " ms, reset " << r.reset_ms << " ms; " << r.reads << " reads; " << r.counters.steps << " steps, "
        << r.counters.late_steps << " late, worst " << r.counters.max_late_ns * 1e-6 << " ms");
    REQUIRE_MESSAGE(ok, r.failure);
    CHECK_FALSE(runner.running());
    CHECK(r.reads > 100);
    // About 0.5 s of 1 ms steps. A step that wakes late is not made up by a burst of steps (the drives
    // see the true time), so a loaded machine has fewer; never more than the time allows.
    const double elapsed_steps = static_cast<double>(runner.now_ns() - started) / static_cast<double>(o.step_ns);
    CHECK(static_cast<double>(r.counters.steps) <= elapsed_steps + 1);
    if (r.counters.late_steps == 0) {
        CHECK(r.counters.steps > 300);
    }
    // stop() quick-stopped every drive and got it on the wire before the thread ended.
    for (const Axis a : head_scenario::kJoints) {
        CAPTURE(head::to_string(a));
        CHECK(runner.drives().sim_drive(a)->state() == canopen::DriveState::QuickStopActive);
    }
    CHECK(runner.drives().shut_down());
}

TEST_CASE("a stepped runner advances the head's clock one step at a time, and nothing else does")
{
    HeadRunnerOptions o;
    o.drives = head_rig::four_joints();
    HeadRunner runner;
    std::string why;
    REQUIRE_MESSAGE(runner.configure(o, &why), why);
    CHECK_FALSE(runner.realtime());
    runner.start(); // stepped: no thread
    CHECK_FALSE(runner.running());
    CHECK(runner.now_ns() == 0);
    runner.advance_to(250'000'000);
    CHECK(runner.now_ns() == 250'000'000);
    CHECK(runner.counters().steps == 250);
    runner.advance_to(100'000'000); // the past: nothing
    CHECK(runner.counters().steps == 250);
    CHECK(runner.with([](const HeadDrives& d, int64_t now) { return d.ready() && now == 250'000'000; }));
    // Polled before every step.
    int polls = 0;
    o.poll_inputs = [&](HeadDrives&) { ++polls; };
    REQUIRE_MESSAGE(runner.configure(o, &why), why);
    runner.advance_to(10'000'000);
    CHECK(polls == 10);
}

TEST_CASE("runner options are checked")
{
    HeadRunnerOptions o;
    o.drives = head_rig::four_joints();
    o.step_ns = 0;
    HeadRunner runner;
    std::string why;
    CHECK_FALSE(runner.configure(o, &why));
    CHECK(why.find("step period") != std::string::npos);
    o.step_ns = 5'000'000; // longer than the 2 ms SYNC period
    CHECK_FALSE(runner.configure(o, &why));
    o.step_ns = 1'000'000;
    o.drives.simulated = false; // real drives without a bus
    CHECK_FALSE(runner.configure(o, &why));
    CHECK(why.find("CAN bus") != std::string::npos);
}
