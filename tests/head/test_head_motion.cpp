// Motion primitives: trapezoidal and triangular profiles and their synchronisation, the PID step
// response, anti-windup and derivative on measurement, the homing state machine, and the axis
// controller's soft limits, limit switches and fault handling.
#include "head/axis_control.h"
#include "head/homing.h"
#include "head/pid.h"
#include "head/profile.h"

#include <doctest/doctest.h>

#include <algorithm>
#include <cmath>
#include <deque>
#include <vector>

using namespace ocellus::head;

TEST_CASE("trapezoidal and triangular profiles have the hand-computed timing")
{
    struct Case {
        double from, to, v, a;
        double t_accel, t_cruise, peak;
        bool triangular;
    };
    const Case cases[] = {
        {0, 1, 1, 4, 0.25, 0.75, 1, false}, // 0.125 + 0.75 + 0.125
        {0, -1, 1, 4, 0.25, 0.75, -1, false},
        {2, 2.1, 1, 4, std::sqrt(0.1 / 4), 0, std::sqrt(0.4), true}, // too short for v_max
        {0, 0.25, 1, 4, 0.25, 0, 1, true}, // exactly reaches v_max
    };
    for (const Case& c : cases) {
        CAPTURE(c.to);
        TrapezoidProfile p;
        REQUIRE(p.plan(c.from, c.to, c.v, c.a));
        CHECK(p.accel_time_s() == doctest::Approx(c.t_accel));
        CHECK(p.cruise_time_s() == doctest::Approx(c.t_cruise).epsilon(1e-9));
        CHECK(p.peak_velocity() == doctest::Approx(c.peak));
        CHECK(p.triangular() == c.triangular);
        CHECK(p.duration_s() == doctest::Approx(TrapezoidProfile::min_duration_s(c.to - c.from, c.v, c.a)));
        CHECK(p.sample(0).position == c.from);
        CHECK(p.sample(p.duration_s() + 1).position == c.to);
        CHECK(p.sample(0.5 * p.duration_s()).position == doctest::Approx(0.5 * (c.from + c.to)));
        // Continuous, within limits, and the velocity is the derivative of the position.
        const double dt = 1e-4;
        for (double t = 0; t < p.duration_s(); t += 0.01) {
            const ProfileSample s = p.sample(t);
            CHECK(std::abs(s.velocity) <= c.v + 1e-12);
            const double numeric = (p.sample(t + dt).position - p.sample(t - dt).position) / (2 * dt);
            CHECK(numeric == doctest::Approx(s.velocity).epsilon(1e-3).scale(1));
        }
    }
    TrapezoidProfile p;
    CHECK_FALSE(p.plan(0, 1, 0, 4));
    CHECK_FALSE(p.plan(0, NAN, 1, 4));
    CHECK(p.duration_s() == 0);
}

TEST_CASE("synchronised moves finish together")
{
    const AxisMove moves[] = {{0, 1, 1, 4}, {0, 0.2, 2, 8}, {1, 0.5, 1, 2}, {0.3, 0.3, 1, 1}};
    TrapezoidProfile out[4];
    const double T = plan_synchronised(moves, out);
    // Slowest: axis 0, 1.25 s; axis 2 alone would take 0.5 m at a=2: 2 sqrt(0.25) = 1.0 s.
    CHECK(T == doctest::Approx(1.25));
    for (int i = 0; i < 4; ++i) {
        CAPTURE(i);
        CHECK(out[i].duration_s() == doctest::Approx(moves[i].from == moves[i].to ? 0.0 : T));
        CHECK(out[i].sample(T).position == moves[i].to);
        CHECK(std::abs(out[i].peak_velocity()) <= moves[i].v_max + 1e-12);
        // monotonic
        double last = moves[i].from;
        for (double t = 0; t <= T; t += 0.005) {
            const double x = out[i].sample(t).position;
            CHECK((x - last) * (moves[i].to - moves[i].from) >= -1e-12);
            last = x;
        }
    }
    const AxisMove bad[] = {{0, 1, -1, 4}};
    TrapezoidProfile one[1];
    CHECK(plan_synchronised(bad, one) == -1.0);
}

namespace {
// A velocity-commanded axis: the drive ramps its velocity to the command at a_max, and the position
// feedback arrives `delay` samples late.
struct Plant {
    double a_max = 50.0;
    double position = 0.0, velocity = 0.0;
    std::deque<double> feedback;
    std::size_t delay = 5;
    double step(double v_cmd, double dt)
    {
        const double dv = std::clamp(v_cmd - velocity, -a_max * dt, a_max * dt);
        velocity += dv;
        position += velocity * dt;
        feedback.push_back(position);
        if (feedback.size() > delay) {
            feedback.pop_front();
        }
        return feedback.front();
    }
};
struct StepResponse {
    double overshoot = 0.0;
    double settle_s = -1.0;
};
StepResponse step_response(const PidGains& g, double step, double window, double dt = 0.001, double t_end = 2.0)
{
    Pid pid(g);
    Plant plant;
    double meas = 0.0;
    StepResponse r;
    double last_outside = 0.0;
    for (double t = 0; t < t_end; t += dt) {
        meas = plant.step(pid.update(step, meas, dt), dt);
        r.overshoot = std::max(r.overshoot, plant.position - step);
        if (std::abs(plant.position - step) > window) {
            last_outside = t;
        }
    }
    r.settle_s = last_outside;
    return r;
}
} // namespace

TEST_CASE("PID step response: settles without much overshoot; anti-windup and no derivative kick")
{
    PidGains g;
    g.kp = 25;
    g.ki = 1;
    g.kd = 0.0;
    g.output_limit = 2.0;
    g.integral_limit = 0.05;
    const StepResponse r = step_response(g, 0.5, 0.001);
    MESSAGE("PID on the lagged plant: overshoot " << r.overshoot << ", settling " << r.settle_s << " s");
    CHECK(r.overshoot < 0.01 * 0.5);
    CHECK(r.settle_s < 0.5);

    SUBCASE("anti-windup keeps the overshoot after a long saturation small")
    {
        PidGains w = g;
        w.ki = 20;
        w.integral_limit = 1.0;
        const StepResponse big = step_response(w, 3.0, 0.003, 0.001, 5.0);
        MESSAGE("saturated step: overshoot " << big.overshoot);
        CHECK(big.overshoot < 0.05);
        CHECK(big.settle_s < 3.0);
    }
    SUBCASE("derivative on measurement: a set-point step gives only the proportional term")
    {
        PidGains d = g;
        d.kd = 1.0;
        d.ki = 0;
        d.output_limit = 100;
        Pid pid(d);
        pid.update(0, 0, 0.001);
        const double out = pid.update(1.0, 0.0, 0.001); // set-point jumps by 1
        CHECK(out == doctest::Approx(d.kp * 1.0));
        const double moving = pid.update(1.0, 0.01, 0.001); // measurement moves 10 units/s
        CHECK(moving < d.kp * 0.99);
    }
    SUBCASE("the output is clamped and the integral is bounded")
    {
        Pid pid(g);
        double out = 0;
        for (int i = 0; i < 10000; ++i) {
            out = pid.update(100.0, 0.0, 0.001);
        }
        CHECK(out == g.output_limit);
        CHECK(pid.saturated());
        CHECK(std::abs(pid.integral()) <= g.integral_limit);
    }
}

namespace {
// Integrates velocity commands; the home switch is active below switch_at.
struct SwitchAxis {
    double position = 0.3;
    double switch_at = -0.2;
    bool on() const { return position < switch_at; }
};
} // namespace

TEST_CASE("homing with a home switch: search, back-off, latch, zero")
{
    HomingParams p;
    p.method = HomingMethod::Switch;
    p.direction = -1;
    p.search_speed = 0.5;
    p.latch_speed = 0.02;
    p.backoff = 0.02;
    p.max_travel = 2.0;
    p.home_position = -0.25; // the joint reads this at the switch
    for (double start : {0.3, -0.5}) { // off the switch, and already on it
        CAPTURE(start);
        SwitchAxis ax;
        ax.position = start;
        Homing h(p);
        h.start(0);
        std::vector<HomingState> seen;
        const double dt = 0.001;
        int64_t t = 0;
        for (int i = 0; i < 20000 && !h.done() && !h.failed(); ++i) {
            t += 1'000'000;
            const HomingOutput o = h.step({t, ax.position, ax.on(), false, false});
            if (seen.empty() || seen.back() != h.state()) {
                seen.push_back(h.state());
            }
            if (o.action == HomingOutput::Action::Velocity) {
                ax.position += o.velocity * dt;
            }
        }
        REQUIRE(h.done());
        CHECK(seen.back() == HomingState::Done);
        CHECK(std::find(seen.begin(), seen.end(), HomingState::BackOff) != seen.end());
        CHECK(std::find(seen.begin(), seen.end(), HomingState::Latch) != seen.end());
        // The latch approaches at 0.02/s, so the edge is found to within one step of it.
        CHECK(ax.position + h.offset() == doctest::Approx(p.home_position).epsilon(1e-9));
        CHECK(std::abs(ax.switch_at + h.offset() - p.home_position) <= p.latch_speed * dt * 1.01);
    }
    SUBCASE("no switch: fails after the maximum travel")
    {
        SwitchAxis ax;
        ax.switch_at = -100;
        Homing h(p);
        h.start(0);
        int64_t t = 0;
        for (int i = 0; i < 100000 && !h.failed(); ++i) {
            t += 1'000'000;
            const HomingOutput o = h.step({t, ax.position, ax.on(), false, false});
            ax.position += o.velocity * 0.001;
        }
        CHECK(h.failed());
        CHECK(h.error().find("maximum distance") != std::string::npos);
    }
    SUBCASE("drive homing mode: start once, done on attained, failed on error")
    {
        HomingParams d = p;
        d.method = HomingMethod::Drive;
        Homing h(d);
        h.start(0);
        CHECK(h.step({1, 0.0, false, false, false}).action == HomingOutput::Action::StartDriveHoming);
        CHECK(h.step({2, 0.0, false, false, false}).action == HomingOutput::Action::None);
        CHECK(h.step({3, 0.0, false, true, false}).action == HomingOutput::Action::Stop);
        CHECK(h.done());
        CHECK(h.offset() == d.home_position);
        Homing e(d);
        e.start(0);
        e.step({1, 0.0, false, false, false});
        e.step({2, 0.0, false, false, true});
        CHECK(e.failed());
    }
}

namespace {
AxisParams pan_axis()
{
    AxisParams a;
    a.joint.present = true;
    a.joint.min = -1.0;
    a.joint.max = 1.0;
    a.joint.max_velocity = 2.0;
    a.joint.max_acceleration = 10.0;
    a.joint.counts_per_unit = 10000;
    a.joint.node = 1;
    a.pid.kp = 30;
    a.pid.output_limit = 2.0;
    return a;
}
// An ideal velocity drive.
struct Ideal {
    double position = 0.0;
    double velocity = 0.0;
    void apply(const AxisCommand& c, double dt)
    {
        if (c.kind == AxisCommand::Kind::Velocity) {
            velocity = c.value;
        } else if (c.kind == AxisCommand::Kind::Position) {
            velocity = (c.value - position) / dt;
        }
        position += velocity * dt;
    }
};
} // namespace

TEST_CASE("an axis with a park position goes there every time it is homed")
{
    AxisParams p = pan_axis();
    p.joint.home_position = -0.8; // drive homing: the drive reads 0 at its switch
    p.park = 0.35;
    AxisController ax;
    std::string why;
    REQUIRE_MESSAGE(ax.configure(p, &why), why);
    Ideal drive;
    drive.position = 0.4;
    int64_t t = 0;
    const auto home_and_run = [&] {
        REQUIRE(ax.home(t) == CommandResult::Ok);
        bool attained = false;
        for (int i = 0; i < 3000; ++i) {
            t += 1'000'000;
            AxisFeedback fb;
            fb.t_ns = t;
            fb.encoder = drive.position;
            fb.velocity = drive.velocity;
            fb.drive_homing_attained = attained;
            const AxisCommand c = ax.step(fb);
            if (c.kind == AxisCommand::Kind::StartDriveHoming) {
                drive = Ideal {}; // the drive homes at once and reads 0 at its switch
                attained = true;
            } else {
                drive.apply(c, 1e-3);
            }
        }
    };
    home_and_run();
    CHECK(ax.homed());
    CHECK(ax.settled(1e-3));
    CHECK(ax.position() == doctest::Approx(0.35).epsilon(1e-3));
    REQUIRE(ax.move_to(-0.5, t) == CommandResult::Ok);
    home_and_run(); // homed again from elsewhere: parked again
    CHECK(ax.settled(1e-3));
    CHECK(ax.position() == doctest::Approx(0.35).epsilon(1e-3));

    p.park = 1.5;
    CHECK_FALSE(ax.configure(p, &why));
    CHECK(why == "the park position 1.500000 is outside the joint's range [-1.000000, 1.000000]");
}

TEST_CASE("axis controller: moves, soft limits, limit switches, faults")
{
    AxisController ax;
    std::string why;
    REQUIRE_MESSAGE(ax.configure(pan_axis(), &why), why);
    CHECK(ax.move_to(0.5, 0) == CommandResult::NotHomed);
    ax.set_homed(0.0);
    Ideal drive;
    int64_t t = 0;
    auto run = [&](int ms, AxisFeedback fb = {}) {
        for (int i = 0; i < ms; ++i) {
            t += 1'000'000;
            fb.t_ns = t;
            fb.encoder = drive.position;
            fb.velocity = drive.velocity;
            drive.apply(ax.step(fb), 0.001);
        }
    };
    run(5);
    SUBCASE("a profile move ends on target and holds")
    {
        REQUIRE(ax.move_to(0.5, t) == CommandResult::Ok);
        run(static_cast<int>(ax.profile().duration_s() * 1000) + 200);
        CHECK(ax.mode() == AxisMode::Hold);
        CHECK(drive.position == doctest::Approx(0.5).epsilon(1e-3));
        CHECK(ax.settled(1e-3));
    }
    SUBCASE("soft limits: a target outside is refused, a velocity move brakes at the limit")
    {
        CHECK(ax.move_to(1.2, t) == CommandResult::OutOfRange);
        CHECK(ax.move_velocity(3.0, t) == CommandResult::OutOfRange);
        REQUIRE(ax.move_velocity(2.0, t) == CommandResult::Ok);
        double peak = 0;
        for (int i = 0; i < 2000; ++i) {
            run(1);
            peak = std::max(peak, drive.position);
        }
        CHECK(peak <= 1.0 + 0.01);
        CHECK(drive.position == doctest::Approx(1.0).epsilon(0.01));
    }
    SUBCASE("a limit switch stops motion towards it and allows motion away")
    {
        REQUIRE(ax.move_velocity(1.0, t) == CommandResult::Ok);
        run(200);
        AxisFeedback fb;
        fb.limit_positive = true;
        run(1, fb);
        CHECK(ax.limit_hit());
        CHECK(ax.mode() == AxisMode::Hold);
        const double at = drive.position;
        run(50, fb);
        CHECK(drive.position <= at + 0.01);
        REQUIRE(ax.move_velocity(-0.5, t) == CommandResult::Ok);
        run(100, fb);
        CHECK(drive.position < at - 0.02);
        CHECK(ax.mode() == AxisMode::Velocity);
    }
    SUBCASE("a drive that leaves Operation Enabled faults the axis until cleared")
    {
        REQUIRE(ax.move_velocity(1.0, t) == CommandResult::Ok);
        AxisFeedback fb;
        fb.drive_operational = false;
        run(1, fb);
        CHECK(ax.mode() == AxisMode::Fault);
        CHECK(ax.move_to(0.0, t) == CommandResult::Faulted);
        ax.clear_fault(t);
        CHECK(ax.mode() == AxisMode::Hold);
        CHECK(ax.move_to(0.0, t) == CommandResult::Ok);
    }
}

TEST_CASE("head motion: a synchronised move of several joints finishes together")
{
    HeadMotionParams p;
    p.model = isr_head_model();
    p.require_homing = false;
    HeadMotion m;
    std::string why;
    REQUIRE_MESSAGE(m.configure(p, &why), why);
    const JointTarget targets[] = {{Axis::NeckPan, 1.0}, {Axis::NeckTilt, 0.1}, {Axis::LeftPan, -0.3}};
    REQUIRE(m.move(targets, 0) == CommandResult::Ok);
    const double T = m.axis(Axis::NeckPan).profile().duration_s();
    CHECK(m.axis(Axis::NeckTilt).profile().duration_s() == doctest::Approx(T));
    CHECK(m.axis(Axis::LeftPan).profile().duration_s() == doctest::Approx(T));
    const JointTarget bad[] = {{Axis::NeckPan, 0.2}, {Axis::NeckTilt, 2.0}};
    std::size_t which = 99;
    CHECK(m.move(bad, 0, &which) == CommandResult::OutOfRange);
    CHECK(which == 1);
    CHECK(m.axis(Axis::NeckPan).profile().to() == 1.0); // the refused move changed nothing
}
