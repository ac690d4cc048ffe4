// The head closed loop on simulated CiA 402 drives over the virtual CAN bus, in simulated time: homing
// (drive homing mode and home-switch search), a step move's overshoot and settling time, a synchronised
// move, soft limits, a limit switch, e-stop -> quick stop, a drive fault, and smooth pursuit of a
// moving synthetic target with the gaze controller.
#include "head/gaze.h"
#include "head/kinematics.h"
#include "head_rig.h"

#include <algorithm>
#include <cmath>
#include <deque>

using namespace head_rig;

namespace {

bool home(Rig& rig, double* seconds = nullptr)
{
    const double t0 = rig.seconds();
    const bool ok = rig.run_until([&] { return rig.head.homed(); }, 20000);
    if (seconds != nullptr) {
        *seconds = rig.seconds() - t0;
    }
    return ok;
}

struct Step {
    double overshoot = 0.0;
    double settle_s = 0.0; // from the command to the last time outside the window
    double final_error = 0.0;
};

Step step_move(Rig& rig, Axis axis, double target, double window, int run_ms)
{
    const double from = rig.head.sim_true_position(axis);
    const JointTarget t[] = {{axis, target}};
    REQUIRE(rig.head.motion().move(t, rig.t_ns) == CommandResult::Ok);
    const double t0 = rig.seconds();
    Step s;
    double last_outside = t0;
    const double dir = target > from ? 1.0 : -1.0;
    for (int i = 0; i < run_ms; ++i) {
        rig.step();
        const double x = rig.head.sim_true_position(axis);
        s.overshoot = std::max(s.overshoot, dir * (x - target));
        if (std::abs(x - target) > window) {
            last_outside = rig.seconds();
        }
    }
    s.settle_s = last_outside - t0;
    s.final_error = rig.head.sim_true_position(axis) - target;
    return s;
}

} // namespace

TEST_CASE("homing at start in CiA 402 homing mode")
{
    HeadDrivesOptions o = four_joints();
    o.sim_start[index(Axis::NeckPan)] = 0.4;
    o.sim_start[index(Axis::NeckTilt)] = -0.2;
    o.sim_start[index(Axis::LeftPan)] = 0.1;
    o.sim_start[index(Axis::RightPan)] = -0.3;
    Rig rig(o);
    CHECK_FALSE(rig.head.homed());
    double s = 0;
    REQUIRE(home(rig, &s));
    MESSAGE("drive homing of 4 joints from up to 0.4 rad away: " << s << " s");
    CHECK(s < 3.0);
    rig.run(20);
    for (Axis a : {Axis::NeckPan, Axis::NeckTilt, Axis::LeftPan, Axis::RightPan}) {
        CAPTURE(to_string(a));
        // The joint now reads its true position.
        CHECK(rig.head.motion().axis(a).position() ==
            doctest::Approx(rig.head.sim_true_position(a)).epsilon(0).scale(1).epsilon(2e-4));
        CHECK(std::abs(rig.head.motion().axis(a).position() - rig.head.sim_true_position(a)) < 2e-4);
    }
}

TEST_CASE("homing with a home switch: search, back-off, latch")
{
    HeadDrivesOptions o = four_joints("neck_pan:-110,110,360,2000,277.7777778,1,pan_home,-40");
    o.sim_start[index(Axis::NeckPan)] = 0.3;
    Rig rig(o);
    double s = 0;
    REQUIRE(home(rig, &s));
    const AxisController& pan = rig.head.motion().axis(Axis::NeckPan);
    MESSAGE("home-switch homing of neck_pan over " << (0.3 + 40 * M_PI / 180) << " rad: " << s << " s");
    CHECK(pan.homing().state() == HomingState::Done);
    rig.run(50);
    // The latch speed (0.02 v_max) times the feedback delay (about two SYNC periods) bounds the error.
    CHECK(std::abs(pan.position() - rig.head.sim_true_position(Axis::NeckPan)) < 1.5e-3);
}

TEST_CASE("a step move: overshoot and settling time on the simulated drive")
{
    Rig rig(four_joints());
    REQUIRE(home(rig));
    rig.run(100);
    const Step s = step_move(rig, Axis::NeckPan, 0.5, 1e-3, 600);
    const double t_profile = TrapezoidProfile::min_duration_s(0.5, 2 * M_PI, 2000 * M_PI / 180);
    MESSAGE("neck_pan 0 -> 0.5 rad: profile " << t_profile << " s, overshoot " << s.overshoot * 1e3
                                              << " mrad, settled within 1 mrad after " << s.settle_s
                                              << " s, final error " << s.final_error * 1e3 << " mrad");
    CHECK(s.overshoot < 5e-3);
    CHECK(s.settle_s < t_profile + 0.15);
    CHECK(std::abs(s.final_error) < 3e-4);
    CHECK(rig.head.motion().axis(Axis::NeckPan).settled(1e-3));
}

TEST_CASE("a joint on a profile-position drive follows the streamed set-points")
{
    HeadDrivesOptions o = four_joints();
    o.motion.model.joint(Axis::RightPan).velocity_commanded = false;
    Rig rig(o);
    REQUIRE(home(rig));
    rig.run(50);
    const Step s = step_move(rig, Axis::RightPan, -0.4, 1e-3, 500);
    MESSAGE("right_pan in profile position mode 0 -> -0.4 rad: overshoot "
        << s.overshoot * 1e3 << " mrad, settled after " << s.settle_s << " s");
    CHECK(s.overshoot < 1e-3);
    CHECK(std::abs(s.final_error) < 2e-4);
    CHECK(rig.head.drive(Axis::RightPan)->mode() == canopen::OperationMode::ProfilePosition);
}

TEST_CASE("a synchronised move of three joints finishes together")
{
    Rig rig(four_joints());
    REQUIRE(home(rig));
    rig.run(100);
    const JointTarget t[] = {{Axis::NeckPan, 0.8}, {Axis::NeckTilt, -0.2}, {Axis::LeftPan, 0.3}};
    REQUIRE(rig.head.motion().move(t, rig.t_ns) == CommandResult::Ok);
    const double t0 = rig.seconds();
    double arrive[3] = {-1, -1, -1};
    for (int i = 0; i < 500; ++i) {
        rig.step();
        for (int k = 0; k < 3; ++k) {
            if (arrive[k] < 0 && std::abs(rig.head.sim_true_position(t[k].axis) - t[k].position) < 2e-3) {
                arrive[k] = rig.seconds() - t0;
            }
        }
    }
    MESSAGE(
        "arrival within 2 mrad: pan " << arrive[0] << " s, tilt " << arrive[1] << " s, left eye " << arrive[2] << " s");
    for (double a : arrive) {
        CHECK(a > 0);
        CHECK(std::abs(a - arrive[0]) < 0.03);
    }
}

TEST_CASE("soft limits: a target outside is refused, a velocity move stops at the limit")
{
    Rig rig(four_joints());
    REQUIRE(home(rig));
    HeadMotion& m = rig.head.motion();
    const JointTarget out[] = {{Axis::NeckTilt, 0.7}}; // +40 deg, the range is +-32
    CHECK(m.move(out, rig.t_ns) == CommandResult::OutOfRange);
    REQUIRE(m.move_velocity(Axis::NeckTilt, 3.0, rig.t_ns) == CommandResult::Ok);
    double peak = -1;
    for (int i = 0; i < 600; ++i) {
        rig.step();
        peak = std::max(peak, rig.head.sim_true_position(Axis::NeckTilt));
    }
    const double max = 32 * M_PI / 180;
    MESSAGE("velocity move into the +32 deg soft limit: peak " << peak * 180 / M_PI << " deg");
    CHECK(peak <= max + 3e-3); // the set-point stops at the limit; the drive follows it within 3 mrad
    CHECK(peak > max - 5e-3);
    CHECK_FALSE(rig.head.motion().axis(Axis::NeckTilt).limit_hit());
}

TEST_CASE("a limit switch inside the soft range stops the axis and allows motion away")
{
    HeadDrivesOptions o = four_joints();
    o.sim_limit_margin = -0.1; // the switches sit 0.1 rad inside the soft limits
    Rig rig(o);
    REQUIRE(home(rig));
    HeadMotion& m = rig.head.motion();
    REQUIRE(m.move_velocity(Axis::LeftPan, 2.0, rig.t_ns) == CommandResult::Ok);
    rig.run(700);
    const AxisController& ax = m.axis(Axis::LeftPan);
    const double max = 45 * M_PI / 180;
    const double stopped = rig.head.sim_true_position(Axis::LeftPan);
    MESSAGE("left_pan stopped at " << stopped << " rad by its limit switch at " << max - 0.1 << " rad");
    CHECK(ax.limit_hit());
    CHECK(ax.mode() == AxisMode::Hold);
    CHECK(stopped > max - 0.1 - 0.01); // held where the switch was seen (the feedback is a SYNC old)
    CHECK(stopped < max - 0.1 + 0.05); // braked from 2 rad/s at 1.5 x 70 rad/s^2 after the feedback delay
    REQUIRE(m.move_velocity(Axis::LeftPan, -1.0, rig.t_ns) == CommandResult::Ok);
    rig.run(300);
    CHECK(rig.head.sim_true_position(Axis::LeftPan) < max - 0.2);
}

TEST_CASE("e-stop: every drive quick-stops, axes fault, and come back after release and reset")
{
    Rig rig(four_joints());
    REQUIRE(home(rig));
    HeadMotion& m = rig.head.motion();
    REQUIRE(m.move_velocity(Axis::NeckPan, 1.5, rig.t_ns) == CommandResult::Ok);
    REQUIRE(m.move_velocity(Axis::LeftPan, -1.0, rig.t_ns) == CommandResult::Ok);
    rig.run(300);
    rig.head.press_estop(rig.t_ns);
    const double t0 = rig.seconds();
    const double v0 = rig.head.sim_drive(Axis::NeckPan)->velocity_counts_s();
    REQUIRE(v0 > 0);
    REQUIRE(rig.run_until(
        [&] {
            return rig.head.sim_drive(Axis::NeckPan)->velocity_counts_s() == 0 &&
                rig.head.sim_drive(Axis::LeftPan)->velocity_counts_s() == 0;
        },
        1000));
    const double stop_s = rig.seconds() - t0;
    MESSAGE("e-stop to standstill from 1.5 rad/s: " << stop_s * 1e3 << " ms");
    CHECK(stop_s < 1.5 / (4 * 2000 * M_PI / 180) + 0.02);
    CHECK(rig.head.tripped());
    CHECK(rig.head.stop_reason() == canopen::StopReason::Estop);
    rig.run(10);
    for (Axis a : {Axis::NeckPan, Axis::NeckTilt, Axis::LeftPan, Axis::RightPan}) {
        CHECK(rig.head.sim_drive(a)->state() == canopen::DriveState::QuickStopActive);
        CHECK(m.axis(a).mode() == AxisMode::Fault);
    }
    const JointTarget t[] = {{Axis::NeckPan, 0.0}};
    CHECK(m.move(t, rig.t_ns) == CommandResult::Faulted);
    CHECK(rig.head.reset(rig.t_ns) == -EBUSY); // still pressed
    rig.head.release_estop(rig.t_ns);
    rig.run(5);
    REQUIRE(rig.head.reset(rig.t_ns) == 0);
    REQUIRE(rig.run_until([&] { return m.axis(Axis::NeckPan).mode() == AxisMode::Hold; }, 500));
    CHECK(m.axis(Axis::NeckPan).homed()); // the encoders kept counting: no new homing needed
    REQUIRE(m.move(t, rig.t_ns) == CommandResult::Ok);
    rig.run(800);
    CHECK(std::abs(rig.head.sim_true_position(Axis::NeckPan)) < 1e-3);
}

TEST_CASE("a drive fault quick-stops the other drives")
{
    Rig rig(four_joints());
    REQUIRE(home(rig));
    HeadMotion& m = rig.head.motion();
    REQUIRE(m.move_velocity(Axis::NeckPan, 1.0, rig.t_ns) == CommandResult::Ok);
    REQUIRE(m.move_velocity(Axis::NeckTilt, 0.3, rig.t_ns) == CommandResult::Ok);
    rig.run(200);
    rig.head.sim_drive(Axis::LeftPan)->inject_fault(canopen::SimFault::OverCurrent);
    rig.run(100);
    CHECK(rig.head.sim_drive(Axis::LeftPan)->state() == canopen::DriveState::Fault);
    CHECK(rig.head.sim_drive(Axis::NeckPan)->state() == canopen::DriveState::QuickStopActive);
    CHECK(rig.head.sim_drive(Axis::NeckPan)->velocity_counts_s() == 0);
    CHECK(m.any_fault());
    CHECK(rig.head.counters().faults >= 4);
}

TEST_CASE("smooth pursuit of a moving target through the gaze controller")
{
    Rig rig(four_joints());
    REQUIRE(home(rig));
    HeadMotion& m = rig.head.motion();
    GazeParams gp;
    gp.command_latency_s = 0.004;
    GazeController gc;
    std::string why;
    REQUIRE(gc.configure(gp, &why));
    // The target: a point 3 m ahead sweeping in azimuth at 0.4 rad/s with a sinusoid in elevation.
    const auto target_pan = [](double t) { return -0.3 + 0.4 * t; };
    const auto target_tilt = [](double t) { return 0.1 * std::sin(2.0 * t); };
    const int kFrameMs = 33, kLatencyMs = 30, kRunMs = 2500;
    std::deque<GazeObservation> pending;
    double sum2 = 0, worst = 0;
    int n = 0;
    const double t0 = rig.seconds();
    for (int ms = 0; ms < kRunMs; ++ms) {
        rig.step();
        const double t = rig.seconds() - t0;
        if (ms % kFrameMs == 0) {
            const double pan = rig.head.sim_true_position(Axis::NeckPan);
            const double tilt = rig.head.sim_true_position(Axis::NeckTilt);
            GazeObservation o;
            o.t_capture_ns = rig.t_ns;
            o.target_valid = true;
            o.u_px = gp.cx_px - gp.fx_px * std::tan(target_pan(t) - pan); // left of centre: the target is to the left
            o.v_px = gp.cy_px - gp.fy_px * std::tan(target_tilt(t) - tilt);
            o.pan_rad = m.axis(Axis::NeckPan).position();
            o.tilt_rad = m.axis(Axis::NeckTilt).position();
            pending.push_back(o);
        }
        if (!pending.empty() && rig.t_ns - pending.front().t_capture_ns >= kLatencyMs * 1'000'000LL) {
            const GazeCommand c = gc.update(
                pending.front(), rig.t_ns, m.axis(Axis::NeckPan).position(), m.axis(Axis::NeckTilt).position());
            pending.pop_front();
            if (c.kind == GazeCommand::Kind::Saccade) {
                const JointTarget jt[] = {{Axis::NeckPan, c.pan}, {Axis::NeckTilt, c.tilt}};
                CHECK(m.move(jt, rig.t_ns) == CommandResult::Ok);
            } else if (c.kind == GazeCommand::Kind::Pursuit) {
                CHECK(m.move_velocity(Axis::NeckPan, c.pan, rig.t_ns) == CommandResult::Ok);
                CHECK(m.move_velocity(Axis::NeckTilt, c.tilt, rig.t_ns) == CommandResult::Ok);
            }
        }
        if (ms >= kRunMs - 1500) {
            const double e = std::hypot(target_pan(t) - rig.head.sim_true_position(Axis::NeckPan),
                target_tilt(t) - rig.head.sim_true_position(Axis::NeckTilt));
            sum2 += e * e;
            worst = std::max(worst, e);
            ++n;
        }
    }
    const double rms = std::sqrt(sum2 / n);
    MESSAGE("pursuit of a 0.4 rad/s sweep with a 0.1 rad 2 rad/s elevation sinusoid, 30 ms latency: rms "
        << rms * 1e3 << " mrad, worst " << worst * 1e3 << " mrad, saccades " << gc.counters().saccades);
    CHECK(gc.counters().saccades >= 1); // the target starts 0.3 rad off
    CHECK(rms < 6e-3);
    CHECK(worst < 1e-2);
}

TEST_CASE("vergence from stereo disparity fixates a target approaching in depth")
{
    Rig rig(four_joints());
    REQUIRE(home(rig));
    HeadMotion& m = rig.head.motion();
    GazeParams gp;
    GazeController gc;
    std::string why;
    REQUIRE(gc.configure(gp, &why));
    const HeadGeometry& g = m.model().geometry;
    // Straight ahead of the eyes at their height, from 1.5 m to 0.6 m in 2 s, slightly to the left.
    const auto target = [](double t) { return Eigen::Vector3d(0.08 + 1.5 - 0.45 * t, 0.05, 0.14); };
    const auto project = [&](const CameraPose& cam, const Eigen::Vector3d& p, double* u, double* v) {
        const Eigen::Vector3d c = to_camera(cam, p);
        *u = gp.cx_px + gp.fx_px * c.x() / c.z();
        *v = gp.cy_px + gp.fy_px * c.y() / c.z();
    };
    const double t0 = rig.seconds();
    double first_disparity = NAN, last_disparity = NAN;
    for (int ms = 0; ms < 2000; ++ms) {
        rig.step();
        if (ms % 33 != 0) {
            continue;
        }
        const double t = rig.seconds() - t0;
        JointVector q {};
        for (Axis a : {Axis::NeckPan, Axis::NeckTilt, Axis::LeftPan, Axis::RightPan}) {
            q[index(a)] = rig.head.sim_true_position(a);
        }
        const HeadPoses h = forward_kinematics(g, q);
        double ul, vl, ur, vr;
        project(h.left, target(t), &ul, &vl);
        project(h.right, target(t), &ur, &vr);
        GazeObservation o;
        o.t_capture_ns = rig.t_ns;
        o.target_valid = true;
        o.u_px = ul;
        o.v_px = vl;
        o.disparity_px = ul - ur;
        o.pan_rad = m.axis(Axis::NeckPan).position();
        o.tilt_rad = m.axis(Axis::NeckTilt).position();
        o.vergence_rad = m.axis(Axis::RightPan).position() - m.axis(Axis::LeftPan).position();
        if (std::isnan(first_disparity)) {
            first_disparity = o.disparity_px;
        }
        last_disparity = o.disparity_px;
        const GazeCommand c = gc.update(o, rig.t_ns, o.pan_rad, o.tilt_rad);
        if (c.kind == GazeCommand::Kind::Pursuit) {
            CHECK(m.move_velocity(Axis::NeckPan, c.pan, rig.t_ns) == CommandResult::Ok);
            CHECK(m.move_velocity(Axis::NeckTilt, c.tilt, rig.t_ns) == CommandResult::Ok);
        }
        REQUIRE(c.vergence);
        CHECK(m.move_velocity(Axis::LeftPan, c.left_pan_velocity, rig.t_ns) == CommandResult::Ok);
        CHECK(m.move_velocity(Axis::RightPan, c.right_pan_velocity, rig.t_ns) == CommandResult::Ok);
    }
    JointVector q {};
    for (Axis a : {Axis::NeckPan, Axis::NeckTilt, Axis::LeftPan, Axis::RightPan}) {
        q[index(a)] = rig.head.sim_true_position(a);
    }
    const HeadPoses h = forward_kinematics(g, q);
    const Eigen::Vector3d p = target(rig.seconds() - t0);
    const Eigen::Vector3d l = to_camera(h.left, p), r = to_camera(h.right, p);
    MESSAGE("vergence on a target approaching from 1.5 to 0.6 m: disparity "
        << first_disparity << " px -> " << last_disparity << " px; offsets left " << gp.fx_px * l.x() / l.z()
        << " px, right " << gp.fx_px * r.x() / r.z() << " px");
    CHECK(std::abs(first_disparity) > 30);
    CHECK(std::abs(last_disparity) < 5);
    CHECK(std::abs(gp.fx_px * l.x() / l.z()) < 5);
    CHECK(std::abs(gp.fx_px * r.x() / r.z()) < 5);
    CHECK(q[index(Axis::LeftPan)] < 0); // converged: the left eye turned right, the right eye left
    CHECK(q[index(Axis::RightPan)] > 0);
}
