// WheelOdometry, the listen-only reader of the wheel drives' velocity TPDOs: beside a CANopen master
// driving two simulated CiA 402 drives it hears the body speeds the drives report and sends nothing;
// a drive that goes silent leaves a gap instead of samples built on its stale speed; receive times move
// from CLOCK_REALTIME to CLOCK_MONOTONIC; bad mappings and buses are refused, naming what is wrong.

#include "actuators/wheel_drives.h"
#include "actuators/wheel_odometry.h"
#include "can/virtual_can.h"
#include "canopen/cia402.h"
#include "canopen/sim_drive.h"
#include "canopen/supervisor.h"
#include "config/config.h"
#include "scripted_can_bus.h"

#include <doctest/doctest.h>

#include <cmath>
#include <numbers>
#include <string>
#include <vector>

using namespace ocellus;

namespace {

constexpr int64_t kMs = 1'000'000;
constexpr double kCountsPerRev = 4096.0;
constexpr double kWheelRadiusM = 0.1;
constexpr double kTrackM = 0.5;

WheelOdometryOptions options()
{
    WheelOdometryOptions o;
    o.left_node = 1;
    o.right_node = 2;
    o.counts_per_rev = kCountsPerRev;
    o.wheel_radius_m = kWheelRadiusM;
    o.track_m = kTrackM;
    o.stale_ns = 100 * kMs;
    return o;
}

int32_t counts_per_s(double radps)
{
    return static_cast<int32_t>(std::lround(radps * kCountsPerRev / (2.0 * std::numbers::pi)));
}

} // namespace

TEST_CASE("beside a CANopen master, the listener hears the body speeds the wheel drives report and sends nothing")
{
    can::VirtualCanOptions big;
    big.rx_queue_frames = 1 << 14;
    can::VirtualCanHub hub("vcan0");
    can::VirtualCanBus master_bus(hub);
    can::VirtualCanBus left_bus(hub);
    can::VirtualCanBus right_bus(hub);
    can::VirtualCanBus listen_bus(hub, big);
    canopen::SimDriveOptions sl;
    sl.node = 1;
    canopen::SimDriveOptions sr;
    sr.node = 2;
    canopen::SimulatedDrive sim_left(left_bus, sl);
    canopen::SimulatedDrive sim_right(right_bus, sr);
    canopen::DriveOptions d;
    d.scale.counts_per_unit = kCountsPerRev / (2.0 * std::numbers::pi);
    d.profile_acceleration = 20.0;
    d.node = 1;
    canopen::Cia402Drive left(master_bus, d);
    d.node = 2;
    canopen::Cia402Drive right(master_bus, d);
    canopen::CanopenMaster master(master_bus);
    master.add(left);
    master.add(right);

    WheelOdometry odometry;
    std::string why;
    REQUIRE_MESSAGE(odometry.configure(listen_bus, options(), &why), why);

    constexpr double kV = 0.5;
    constexpr double kOmega = 0.4;
    const WheelSpeeds target = wheel_speeds(kV, kOmega, kWheelRadiusM, kTrackM);
    int64_t t = 1'000'000'000;
    REQUIRE(left.configure(t) == 0);
    REQUIRE(right.configure(t) == 0);
    bool enabled = false;
    bool commanded = false;
    std::vector<OdometrySample> samples;
    for (int step = 0; step < 3000; ++step) {
        t += kMs;
        sim_left.step(t);
        sim_right.step(t);
        master.step(t);
        if (!enabled && left.configured() && right.configured()) {
            REQUIRE(left.enable() == 0);
            REQUIRE(right.enable() == 0);
            enabled = true;
        }
        if (!commanded && left.state() == canopen::DriveState::OperationEnabled &&
            right.state() == canopen::DriveState::OperationEnabled) {
            REQUIRE(left.set_velocity(target.left_radps) == 0);
            REQUIRE(right.set_velocity(target.right_radps) == 0);
            commanded = true;
        }
        if (step % 10 == 0) {
            REQUIRE(odometry.poll(&samples) >= 0);
        }
    }
    REQUIRE(commanded);
    REQUIRE(odometry.poll(&samples) >= 0);
    REQUIRE(samples.size() > 100);
    // The drives report their speeds on every SYNC; after the ramp the body speeds are the commanded ones.
    CHECK(samples.back().v_mps == doctest::Approx(kV).epsilon(0.01));
    CHECK(samples.back().omega_radps == doctest::Approx(kOmega).epsilon(0.01));
    // And what the master reads from the same frames.
    const OdometrySample master_view = body_speeds(0, {left.velocity(), right.velocity()}, kWheelRadiusM, kTrackM);
    CHECK(samples.back().v_mps == doctest::Approx(master_view.v_mps).epsilon(1e-9));
    for (std::size_t i = 1; i < samples.size(); ++i) {
        REQUIRE(samples[i].t_ns > samples[i - 1].t_ns);
    }
    CHECK(odometry.counters().left > 100);
    CHECK(odometry.counters().right > 100);
    CHECK(odometry.counters().bad == 0);
    // Listen-only: not one frame went out of the listener's endpoint.
    CHECK(listen_bus.counters().tx_frames == 0);
    CHECK(odometry.fresh(can::monotonic_ns()));
}

TEST_CASE("a silent drive leaves a gap, named, instead of samples built on its stale speed")
{
    test::ScriptedCanBus bus;
    WheelOdometry odometry;
    std::string why;
    REQUIRE_MESSAGE(odometry.configure(bus, options(), &why), why);
    std::vector<OdometrySample> samples;
    CHECK(odometry.staleness(0).find("node 1 (0x281) yet") != std::string::npos);

    const int64_t t0 = can::monotonic_ns() - 10'000 * kMs; // the past: receive times are never in the future
    const double left_radps = 2.0;
    const double right_radps = 3.0;
    // The first left speed has no right speed to pair with: no sample.
    bus.push(test::velocity_tpdo(1, counts_per_s(left_radps)), t0);
    bus.push(test::velocity_tpdo(2, counts_per_s(right_radps)), t0 + 1 * kMs);
    REQUIRE(odometry.poll(&samples) == 1);
    CHECK(odometry.counters().stale == 1);
    const OdometrySample expected = body_speeds(0,
        {counts_per_s(left_radps) * 2.0 * std::numbers::pi / kCountsPerRev,
            counts_per_s(right_radps) * 2.0 * std::numbers::pi / kCountsPerRev},
        kWheelRadiusM, kTrackM);
    CHECK(samples[0].v_mps == doctest::Approx(expected.v_mps).epsilon(1e-12));
    CHECK(samples[0].omega_radps == doctest::Approx(expected.omega_radps).epsilon(1e-12));
    // The receive time, moved to CLOCK_MONOTONIC, within the clocks' reading jitter.
    CHECK(std::abs(samples[0].t_ns - (t0 + kMs)) < kMs);
    CHECK(odometry.fresh(t0 + 50 * kMs));

    // Every 10 ms both wheels for 100 ms; then only the left wheel: the right drive went silent.
    for (int i = 1; i <= 10; ++i) {
        bus.push(test::velocity_tpdo(1, counts_per_s(left_radps)), t0 + i * 10 * kMs);
        bus.push(test::velocity_tpdo(2, counts_per_s(right_radps)), t0 + i * 10 * kMs + kMs);
    }
    for (int i = 11; i <= 30; ++i) {
        bus.push(test::velocity_tpdo(1, counts_per_s(-left_radps)), t0 + i * 10 * kMs);
    }
    samples.clear();
    REQUIRE(odometry.poll(&samples) >= 20);
    // Left speeds within 100 ms of the last right one still pair with it; later ones make no sample.
    for (const OdometrySample& s : samples) {
        CHECK(s.t_ns < t0 + 205 * kMs);
    }
    CHECK(odometry.counters().stale == 1 + 10);
    const int64_t t_end = t0 + 300 * kMs;
    CHECK_FALSE(odometry.fresh(t_end));
    const std::string stale = odometry.staleness(t_end);
    CAPTURE(stale);
    CHECK(stale.find("no velocity TPDO from node 2 (0x282) for 19") != std::string::npos); // 199 ms, or 198

    // A TPDO shorter than its mapping is counted, not read; frames of other identifiers are ignored.
    can::CanFrame short_frame = test::velocity_tpdo(2, 100);
    short_frame.len = 2;
    bus.push(short_frame, t0 + 301 * kMs);
    bus.push(test::velocity_tpdo(3, 100), t0 + 302 * kMs);
    samples.clear();
    REQUIRE(odometry.poll(&samples) == 0);
    CHECK(odometry.counters().bad == 1);
    CHECK(bus.sends() == 0);
}

TEST_CASE("bad options and buses are refused, naming what is wrong")
{
    test::ScriptedCanBus bus;
    std::string why;
    {
        WheelOdometryOptions o = options();
        o.right_node = 1;
        WheelOdometry odometry;
        CHECK_FALSE(odometry.configure(bus, o, &why));
        CHECK(why.find("same node id 1") != std::string::npos);
    }
    {
        WheelOdometryOptions o = options();
        o.left_tpdo.cob_id = 0x281;
        o.left_tpdo.add(canopen::od::kPositionActual, 0, 32);
        WheelOdometry odometry;
        CHECK_FALSE(odometry.configure(bus, o, &why));
        CHECK(why.find("does not map velocity actual (0x606C") != std::string::npos);
    }
    {
        WheelOdometryOptions o = options();
        o.counts_per_rev = 0;
        WheelOdometry odometry;
        CHECK_FALSE(odometry.configure(bus, o, &why));
        CHECK(why.find("counts per revolution") != std::string::npos);
    }
    {
        Config config;
        config.can.backend = "sim";
        WheelOdometry odometry;
        CHECK_FALSE(odometry.configure(config, &why));
        CHECK(why.find("can.backend = \"sim\"") != std::string::npos);
    }
    {
        Config config;
        config.can.backend = "socketcan";
        config.can.interface = "ocellus-no-such-can";
        WheelOdometry odometry;
        CHECK_FALSE(odometry.configure(config, &why));
        CHECK(why.find("can.interface \"ocellus-no-such-can\"") != std::string::npos);
    }
    WheelOdometry unconfigured;
    std::vector<OdometrySample> samples;
    CHECK(unconfigured.poll(&samples) < 0);
}
