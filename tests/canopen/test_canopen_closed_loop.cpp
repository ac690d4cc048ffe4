// The CANopen client, the CiA 402 drive client, the supervisor and the simulated drive in closed
// loop on the virtual bus, in simulated time.
#include "rig.h"

#include <doctest/doctest.h>

#include <algorithm>
#include <cmath>
#include <cstring>
#include <string>

using namespace rig;

namespace {

// Runs one SDO transfer from a separate client endpoint while the rig steps.
SdoClient::Status transfer(
    Rig& r, can::VirtualCanBus& tool, SdoClient& client, const can::CanFrame& first, int max_ms = 500)
{
    tool.send(first);
    for (int i = 0; i < max_ms && client.status() == SdoClient::Status::Busy; ++i) {
        r.step();
        can::CanFrame f, out;
        while (tool.receive(f) == 0) {
            if (client.on_frame(f, r.t_ns, &out)) {
                tool.send(out);
            }
        }
        if (client.on_tick(r.t_ns, &out)) {
            tool.send(out);
        }
    }
    return client.status();
}

// A drive 1500 counts from power-up zero with its home switch at -300.
SimDriveOptions switch_at_minus_300()
{
    SimDriveOptions so;
    so.start_position_counts = 1500;
    so.home_switch_counts = -300;
    return so;
}

// Steps the master alone for `ms`, and the drive misses every frame sent meanwhile.
void drive_deaf_for(Rig& r, int ms)
{
    can::CanFrame f;
    for (int i = 0; i < ms; ++i) {
        r.t_ns += Rig::kStepNs;
        r.master.step(r.t_ns);
        while (r.drive_bus.receive(f) == 0) { }
    }
}

uint16_t controlword_of(const can::CanFrame& rpdo1)
{
    return static_cast<uint16_t>(rpdo1.data[0] | rpdo1.data[1] << 8);
}

} // namespace

TEST_CASE("NMT boot-up, configuration over SDO and heartbeat")
{
    Rig r;
    REQUIRE(r.configure());
    r.run(50);
    CHECK(r.sim.nmt_state() == NmtState::Operational);
    CHECK(r.drive.nmt_state() == NmtState::Operational);
    CHECK_FALSE(r.drive.heartbeat_lost());
    CHECK(r.drive.counters().sdo_transfers >= 20);
    CHECK(r.drive.counters().sdo_aborts == 0);
    CHECK(r.drive.counters().tpdo > 0);
    CHECK(r.drive.state() == DriveState::SwitchOnDisabled);
    const auto wire = r.wire();
    const auto count = [&](uint32_t id) {
        return std::count_if(wire.begin(), wire.end(), [&](const can::CanFrame& f) { return f.id == id; });
    };
    CHECK(count(0x701) >= 2); // boot-up plus heartbeats every 20 ms
    CHECK(count(0x080) >= 5); // SYNC every 10 ms
    CHECK(count(0x181) >= 5); // TPDO1 on SYNC
    CHECK(wire[0].id == 0x000); // NMT enter pre-operational opens the configuration
    CHECK(wire[1].id == 0x701);
    CHECK(wire[1].data[0] == 0x00); // boot-up

    // NMT stop: the drive goes quiet except for its heartbeat, which reports "stopped".
    r.master_bus.send(make_nmt(NmtCommand::Stop, 1));
    r.run(50);
    CHECK(r.sim.nmt_state() == NmtState::Stopped);
    CHECK(r.drive.nmt_state() == NmtState::Stopped);
    r.wire();
    r.run(30);
    const auto quiet = r.wire();
    CHECK(std::none_of(quiet.begin(), quiet.end(), [](const can::CanFrame& f) { return f.id == 0x181; }));
    r.master_bus.send(make_nmt(NmtCommand::Start, 0)); // broadcast
    r.run(30);
    CHECK(r.sim.nmt_state() == NmtState::Operational);
}

TEST_CASE("a configuration write the drive does not answer is sent again, a few times at most")
{
    // The drive misses every frame of the first `lost_ms` milliseconds of the configuration.
    const auto lose_then_run = [](Rig& r, int lost_ms) {
        r.drive.configure(r.t_ns);
        drive_deaf_for(r, lost_ms);
        return r.run_until([&] { return r.drive.configured() || r.drive.config_failed(); }, 2000);
    };
    {
        Rig r; // one request lost: one 50 ms timeout, one retry, configured
        REQUIRE(lose_then_run(r, 20));
        CHECK(r.drive.configured());
        CHECK(r.drive.counters().sdo_timeouts == 1);
        CHECK(r.drive.counters().sdo_retries == 1);
    }
    {
        Rig r; // lost for longer than the first try and both retries
        REQUIRE(lose_then_run(r, 160));
        CHECK(r.drive.config_failed());
        CHECK(r.drive.counters().sdo_retries == 2);
        CHECK(r.drive.last_error().find("timed out") != std::string::npos);
    }
    {
        DriveOptions o;
        o.sdo_retries = 0; // the first timeout fails the configuration
        Rig r(o);
        REQUIRE(lose_then_run(r, 20));
        CHECK(r.drive.config_failed());
        CHECK(r.drive.counters().sdo_retries == 0);
    }
}

TEST_CASE("a homing-method write the drive does not answer is sent again")
{
    Rig r({}, switch_at_minus_300());
    REQUIRE(r.configure());
    REQUIRE(r.enable());
    REQUIRE(r.drive.home(17) == 0);
    drive_deaf_for(r, 20); // the drive misses the write
    REQUIRE(r.run_until([&] { return r.drive.homing_attained() || r.drive.homing_failed(); }, 10000));
    CHECK(r.drive.homing_attained());
    CHECK(r.drive.counters().sdo_retries == 1);
    CHECK(r.sim.position_counts() == 0);
}

TEST_CASE("SDO through the bus: expedited, segmented, aborts, timeout")
{
    Rig r;
    REQUIRE(r.configure());
    can::VirtualCanBus tool(r.hub);
    SdoClient client(1, 256, 50'000'000);
    can::CanFrame req;

    REQUIRE(client.start_upload(od::kDeviceType, 0, r.t_ns, &req) == 0);
    REQUIRE(transfer(r, tool, client, req) == SdoClient::Status::Done);
    CHECK(client.value_u32() == 0x00020192);
    client.finish();

    REQUIRE(client.start_upload(od::kDeviceName, 0, r.t_ns, &req) == 0);
    REQUIRE(transfer(r, tool, client, req) == SdoClient::Status::Done);
    CHECK(
        std::string(reinterpret_cast<const char*>(client.data()), client.size()) == "Ocellus simulated CiA 402 drive");
    client.finish();

    const std::string blob = "calibration table v3, 40 bytes long....";
    REQUIRE(client.start_download(
                0x2000, 0, reinterpret_cast<const uint8_t*>(blob.data()), blob.size(), r.t_ns, &req) == 0);
    REQUIRE(transfer(r, tool, client, req) == SdoClient::Status::Done);
    client.finish();
    REQUIRE(client.start_upload(0x2000, 0, r.t_ns, &req) == 0);
    REQUIRE(transfer(r, tool, client, req) == SdoClient::Status::Done);
    CHECK(std::string(reinterpret_cast<const char*>(client.data()), client.size()) == blob);
    client.finish();

    REQUIRE(client.start_download_u32(od::kStatusword, 0, 0, 2, r.t_ns, &req) == 0);
    REQUIRE(transfer(r, tool, client, req) == SdoClient::Status::Aborted);
    CHECK(client.abort_code() == sdo_abort::kReadOnly);
    client.finish();
    REQUIRE(client.start_download_u32(od::kModesOfOperation, 0, 42, 1, r.t_ns, &req) == 0);
    REQUIRE(transfer(r, tool, client, req) == SdoClient::Status::Aborted);
    CHECK(client.abort_code() == sdo_abort::kValueRange);
    client.finish();
    REQUIRE(client.start_download_u32(od::kProfileVelocity, 0, 5, 2, r.t_ns, &req) == 0); // 2 bytes to a u32
    REQUIRE(transfer(r, tool, client, req) == SdoClient::Status::Aborted);
    CHECK(client.abort_code() == sdo_abort::kLengthMismatch);
    client.finish();
    REQUIRE(client.start_upload(0x1A00, 9, r.t_ns, &req) == 0);
    REQUIRE(transfer(r, tool, client, req) == SdoClient::Status::Aborted);
    CHECK(client.abort_code() == sdo_abort::kNoSubindex);
    client.finish();
    // A mapping change while the PDO is valid is refused (CiA 301 7.2.2.4).
    REQUIRE(client.start_download_u32(0x1A00, 0, 1, 1, r.t_ns, &req) == 0);
    REQUIRE(transfer(r, tool, client, req) == SdoClient::Status::Aborted);
    CHECK(client.abort_code() == sdo_abort::kDeviceState);
    client.finish();

    r.sim.silence(true);
    r.monitor.receive(req);
    r.wire();
    REQUIRE(client.start_upload(od::kDeviceType, 0, r.t_ns, &req) == 0);
    const int64_t t0 = r.t_ns;
    REQUIRE(transfer(r, tool, client, req) == SdoClient::Status::TimedOut);
    CHECK(r.t_ns - t0 >= 50'000'000);
    CHECK(r.t_ns - t0 <= 52'000'000);
    CHECK(client.timeouts() == 1);
    const auto wire = r.wire();
    CHECK(std::any_of(wire.begin(), wire.end(), [](const can::CanFrame& f) {
        return f.id == 0x601 && f.data[0] == 0x80 && f.data[7] == 0x05 && f.data[6] == 0x04;
    }));
}

TEST_CASE("a configuration the drive refuses names the object")
{
    DriveOptions o;
    o.rpdo2.cob_id = 0x301;
    o.rpdo2.add(0x2222, 0, 32); // no such object: not mappable
    Rig r(o);
    CHECK_FALSE(r.configure());
    CHECK(r.drive.config_failed());
    CHECK(r.drive.last_error().find("0x1601:0") != std::string::npos);
    CHECK(r.drive.last_error().find("cannot be mapped") != std::string::npos);

    DriveOptions bad;
    bad.tpdo1.cob_id = 0x181;
    bad.tpdo1.add(0x6041, 0, 12);
    Rig r2(bad);
    CHECK(r2.drive.configure(r2.t_ns) == -EINVAL);
    CHECK(r2.drive.last_error().find("12 bits") != std::string::npos);
}

TEST_CASE("CiA 402 enable sequence through every state")
{
    Rig r;
    REQUIRE(r.configure());
    r.run(20);
    std::vector<DriveState> seen {r.drive.state()};
    r.drive.enable();
    REQUIRE(r.run_until(
        [&] {
            if (r.drive.state() != seen.back()) {
                seen.push_back(r.drive.state());
            }
            return r.drive.state() == DriveState::OperationEnabled;
        },
        500));
    const std::vector<DriveState> expected = {DriveState::SwitchOnDisabled, DriveState::ReadyToSwitchOn,
        DriveState::SwitchedOn, DriveState::OperationEnabled};
    CHECK(seen == expected);
    CHECK(r.sim.state() == DriveState::OperationEnabled);
    r.drive.disable();
    REQUIRE(r.run_until([&] { return r.drive.state() == DriveState::SwitchOnDisabled; }, 200));
}

TEST_CASE("profile position move, closed loop, within the velocity and acceleration limits")
{
    DriveOptions o;
    o.profile_velocity = 1.0; // rad/s
    o.profile_acceleration = 4.0; // rad/s^2
    Rig r(o);
    REQUIRE(r.configure());
    REQUIRE(r.enable());
    const int64_t t0 = r.t_ns;
    REQUIRE(r.drive.move_to(1.0) == 0);
    double peak = 0;
    double last_v = 0;
    double peak_accel = 0;
    REQUIRE(r.run_until(
        [&] {
            peak = std::max(peak, std::abs(r.drive.velocity()));
            const double v = r.sim.velocity_counts_s() / o.scale.counts_per_unit;
            peak_accel = std::max(peak_accel, std::abs(v - last_v) / 1e-3);
            last_v = v;
            return !r.drive.moving_to_target() && r.drive.target_reached();
        },
        5000));
    const double took_s = static_cast<double>(r.t_ns - t0) * 1e-9;
    MESSAGE("1 rad move took " << took_s << " s, peak velocity " << peak << " rad/s");
    CHECK(r.drive.position() == doctest::Approx(1.0).epsilon(0.002));
    CHECK(r.sim.position_counts() == o.scale.to_counts(1.0));
    CHECK(peak <= 1.0 + 0.01);
    CHECK(peak >= 0.95);
    CHECK(peak_accel <= 4.0 * 1.01);
    CHECK(took_s == doctest::Approx(1.0 / 1.0 + 1.0 / 4.0).epsilon(0.1)); // trapezoid: d/v + v/a
    CHECK(r.drive.mode() == OperationMode::ProfilePosition);

    // A second, backwards move.
    REQUIRE(r.drive.move_to(-0.5) == 0);
    REQUIRE(r.run_until([&] { return !r.drive.moving_to_target() && r.drive.target_reached(); }, 5000));
    CHECK(r.drive.position() == doctest::Approx(-0.5).epsilon(0.004));
    CHECK(r.drive.move_to(NAN) == -EINVAL);
}

TEST_CASE("profile velocity mode")
{
    Rig r;
    REQUIRE(r.configure());
    REQUIRE(r.enable());
    REQUIRE(r.drive.set_velocity(0.5) == 0);
    const int64_t t0 = r.t_ns;
    REQUIRE(r.run_until([&] { return std::abs(r.drive.velocity() - 0.5) < 0.005; }, 2000));
    CHECK(static_cast<double>(r.t_ns - t0) * 1e-9 == doctest::Approx(0.5 / 4.0).epsilon(0.25)); // v / a
    CHECK(r.drive.mode() == OperationMode::ProfileVelocity);
    const double p0 = r.drive.position();
    r.run(1000);
    CHECK(r.drive.position() - p0 == doctest::Approx(0.5).epsilon(0.02));
    REQUIRE(r.drive.set_velocity(0) == 0);
    REQUIRE(r.run_until([&] { return std::abs(r.drive.velocity()) < 1e-3; }, 2000));
}

TEST_CASE("homing finds the switch and makes it position 0")
{
    Rig r({}, switch_at_minus_300());
    REQUIRE(r.configure());
    REQUIRE(r.enable());
    REQUIRE(r.drive.home(17) == 0);
    REQUIRE(r.run_until([&] { return r.drive.homing_attained(); }, 10000));
    r.run(30);
    CHECK(r.drive.mode() == OperationMode::Homing);
    CHECK(r.sim.position_counts() == 0);
    CHECK(r.drive.position() == doctest::Approx(0.0));
    CHECK(r.drive.home(0) == -EINVAL);
    // A method the drive does not offer: the SDO write is refused and homing never starts.
    REQUIRE(r.drive.home(1) == 0);
    REQUIRE(r.run_until([&] { return r.drive.homing_failed(); }, 200));
    CHECK(r.drive.last_error().find("invalid value") != std::string::npos);
    CHECK(r.sim.position_counts() == 0);
    // Position moves now count from home.
    REQUIRE(r.drive.move_to(0.25) == 0);
    REQUIRE(r.run_until([&] { return !r.drive.moving_to_target() && r.drive.target_reached(); }, 5000));
    CHECK(r.drive.position() == doctest::Approx(0.25).epsilon(0.01));
}

TEST_CASE("faults: EMCY, Fault state, fault reset")
{
    Rig r;
    REQUIRE(r.configure());
    REQUIRE(r.enable());

    SUBCASE("over-current on demand")
    {
        r.sim.inject_fault(SimFault::OverCurrent);
        REQUIRE(r.run_until([&] { return r.drive.state() == DriveState::Fault; }, 100));
        CHECK(r.drive.last_emcy_code() == 0x2310);
        CHECK(r.drive.counters().emcy == 1);
        CHECK(r.drive.counters().faults == 1);
        // enable() alone does not clear a fault...
        r.drive.enable();
        r.run(50);
        CHECK(r.drive.state() == DriveState::Fault);
        // ...a fault reset does, and the drive says so with an EMCY "error reset".
        r.drive.fault_reset();
        r.drive.enable();
        REQUIRE(r.run_until([&] { return r.drive.state() == DriveState::OperationEnabled; }, 500));
        CHECK(r.drive.last_emcy_code() == 0x0000);
        CHECK(r.drive.counters().emcy == 2);
    }
    SUBCASE("following error from a jammed axis")
    {
        r.sim.jam(true);
        REQUIRE(r.drive.move_to(20.0) == 0);
        REQUIRE(r.run_until([&] { return r.drive.state() == DriveState::Fault; }, 10000));
        CHECK(r.drive.last_emcy_code() == 0x8611);
        CHECK((r.drive.statusword() & sw::kFollowingError) != 0);
        CHECK(std::string(describe_emcy(r.drive.last_emcy_code())) == "following error");
    }
}

TEST_CASE("custom PDO mapping is configured and used")
{
    DriveOptions o;
    o.tpdo1.cob_id = 0x181;
    o.tpdo1.add(od::kPositionActual, 0, 32);
    o.tpdo1.add(od::kStatusword, 0, 16);
    o.tpdo2.cob_id = 0x281;
    o.tpdo2.add(od::kModesDisplay, 0, 8);
    o.tpdo2.add(od::kVelocityActual, 0, 32);
    o.rpdo1.cob_id = 0x201;
    o.rpdo1.add(od::kTargetPosition, 0, 32);
    o.rpdo1.add(od::kControlword, 0, 16);
    o.rpdo1.add(od::kModesOfOperation, 0, 8);
    Rig r(o);
    REQUIRE(r.configure());
    REQUIRE(r.enable());
    REQUIRE(r.drive.move_to(0.3) == 0);
    REQUIRE(r.run_until([&] { return !r.drive.moving_to_target() && r.drive.target_reached(); }, 5000));
    CHECK(r.drive.position() == doctest::Approx(0.3).epsilon(0.01));
    r.wire();
    r.run(20);
    const auto wire = r.wire();
    const auto tpdo1 = std::find_if(wire.begin(), wire.end(), [](const can::CanFrame& f) { return f.id == 0x181; });
    REQUIRE(tpdo1 != wire.end());
    CHECK(tpdo1->len == 6);
    int32_t pos = 0;
    std::memcpy(&pos, tpdo1->data.data(), 4); // position first, as mapped
    CHECK(pos == r.sim.position_counts());
}

TEST_CASE("a lost heartbeat puts the drive into quick stop")
{
    Rig r;
    REQUIRE(r.configure());
    REQUIRE(r.enable());
    REQUIRE(r.drive.set_velocity(1.0) == 0);
    r.run(400);
    r.wire();
    r.sim.silence(true);
    const int64_t t0 = r.t_ns;
    REQUIRE(r.run_until([&] { return r.supervisor.tripped(); }, 1000));
    CHECK(r.supervisor.reason() == StopReason::HeartbeatLost);
    const double lost_after_ms = static_cast<double>(r.t_ns - t0) * 1e-6;
    CHECK(lost_after_ms >= 80); // last heartbeat up to 20 ms before silence, timeout 100 ms
    CHECK(lost_after_ms <= 102);
    CHECK(r.drive.counters().heartbeat_losses == 1);
    CHECK(format_counters(r.drive.counters()).find("heartbeat_losses=1") != std::string::npos);
    r.run(5);
    const auto wire = r.wire();
    const auto qs = std::find_if(wire.begin(), wire.end(), [](const can::CanFrame& f) {
        return f.id == 0x201 && (controlword_of(f) & cw::kCommandMask) == cw::kQuickStop;
    });
    REQUIRE(qs != wire.end());
    CHECK(r.sim.state() == DriveState::QuickStopActive); // the drive still listens
    REQUIRE(r.run_until([&] { return r.sim.velocity_counts_s() == 0; }, 1000));
    CHECK(r.supervisor.reset(r.t_ns) == -EBUSY); // heartbeat still missing
    r.sim.silence(false);
    r.run(50);
    CHECK(r.supervisor.reset(r.t_ns) == 0);
    REQUIRE(r.enable());
}

TEST_CASE("e-stop and command watchdog trip a quick stop")
{
    SUBCASE("e-stop edge")
    {
        Rig r;
        REQUIRE(r.configure());
        REQUIRE(r.enable());
        REQUIRE(r.drive.set_velocity(2.0) == 0);
        r.run(600);
        r.wire();
        r.estop.press(r.t_ns);
        r.step();
        CHECK(r.supervisor.reason() == StopReason::Estop);
        const auto wire = r.wire();
        REQUIRE_FALSE(wire.empty());
        // The quick-stop frame is the first thing on the wire after the edge.
        CHECK(wire[0].id == 0x201);
        CHECK((controlword_of(wire[0]) & cw::kCommandMask) == cw::kQuickStop);
        // The simulated drive decelerates at its quick-stop deceleration (20 rad/s^2): 2 rad/s in 0.1 s.
        REQUIRE(r.run_until([&] { return r.sim.velocity_counts_s() == 0; }, 300));
        CHECK(r.sim.state() == DriveState::QuickStopActive);
        // Only the supervisor releases its stop: enable() is refused while it holds the drive.
        CHECK(r.drive.held());
        CHECK(r.drive.enable() == -EBUSY);
        CHECK(r.drive.last_error().find("safety supervisor") != std::string::npos);
        r.run(50);
        CHECK(r.sim.state() == DriveState::QuickStopActive);
        CHECK(r.supervisor.reset(r.t_ns) == -EBUSY); // still pressed
        r.estop.release(r.t_ns);
        r.step();
        CHECK(r.drive.enable() == -EBUSY); // released, but not reset yet
        CHECK(r.supervisor.reset(r.t_ns) == 0);
        CHECK_FALSE(r.drive.held());
        REQUIRE(r.enable());
        CHECK(r.supervisor.counters().estop_trips == 1);
        CHECK(r.supervisor.counters().estop_edges == 2);
        CHECK(format_counters(r.supervisor.counters()).find("estop_trips=1") != std::string::npos);
    }
    SUBCASE("command timeout")
    {
        SupervisorOptions so;
        so.command_timeout_ns = 50'000'000;
        Rig r({}, {}, so);
        REQUIRE(r.configure());
        r.supervisor.feed(r.t_ns);
        REQUIRE(r.enable());
        for (int i = 0; i < 200; ++i) {
            r.supervisor.feed(r.t_ns); // commands keep coming
            r.step();
        }
        CHECK_FALSE(r.supervisor.tripped());
        const int64_t t0 = r.t_ns;
        REQUIRE(r.run_until([&] { return r.supervisor.tripped(); }, 200));
        CHECK(r.supervisor.reason() == StopReason::CommandTimeout);
        CHECK(static_cast<double>(r.t_ns - t0) * 1e-6 == doctest::Approx(51).epsilon(0.05));
        r.run(5);
        CHECK(r.sim.state() == DriveState::QuickStopActive);
    }
}

TEST_CASE("a reset right after an e-stop re-enables the drive without stepping from a stale statusword")
{
    // The drive reaches Quick Stop Active before the master has a statusword that shows it, and the
    // reset comes in that gap, one step before a SYNC. Stepping from its stale view, the master would
    // send Enable Operation with that SYNC; the drive answers the SYNC first (it wins the arbitration),
    // still in Quick Stop Active, then takes transition 16 to Operation Enabled; and the master, stepping
    // from that answer, would send Disable Voltage to a drive that is running again. It waits instead
    // for an answer to a SYNC sent after its last command, and walks the drive up once.
    Rig r;
    REQUIRE(r.configure());
    REQUIRE(r.enable());
    r.run(100);
    const uint64_t syncs = r.sim.counters().sync;
    REQUIRE(r.run_until([&] { return r.sim.counters().sync > syncs; }, 20)); // one step after a SYNC
    r.estop.press(r.t_ns);
    r.step(); // the supervisor trips: the quick stop goes out
    r.step(); // the drive stops
    REQUIRE(r.sim.state() == DriveState::QuickStopActive);
    r.estop.release(r.t_ns);
    r.run(6); // the next SYNC goes out with the next step (MasterOptions: every 10 ms)
    REQUIRE(r.sim.counters().sync == syncs + 1);
    REQUIRE(r.supervisor.reset(r.t_ns) == 0);
    REQUIRE(r.drive.state() == DriveState::OperationEnabled); // the master's view: stale
    REQUIRE(r.drive.enable() == 0);
    CHECK_FALSE(r.drive.command_confirmed());
    bool running_again = false;
    int confirmed_running = 0;
    for (int i = 0; i < 150; ++i) {
        r.step();
        CAPTURE(i);
        if (r.sim.state() == DriveState::OperationEnabled) {
            running_again = true;
        } else {
            CHECK_FALSE(running_again); // once running again, it stays so
        }
        if (r.drive.command_confirmed() && r.drive.state() == DriveState::OperationEnabled) {
            ++confirmed_running;
        }
    }
    CHECK(r.sim.counters().sync > syncs + 1);
    CHECK(r.sim.state() == DriveState::OperationEnabled);
    CHECK(confirmed_running > 50);
}

TEST_CASE("bus-off holds the drive's frames until the controller restarts")
{
    Rig r;
    REQUIRE(r.configure());
    REQUIRE(r.enable());
    r.hub.go_bus_off();
    r.run(20);
    CHECK(r.master_bus.bus_state() == can::BusState::BusOff);
    CHECK(r.master_bus.tx_pending() > 0);
    r.hub.restart();
    r.run(200);
    CHECK(r.master_bus.bus_state() == can::BusState::Active);
    CHECK(r.master_bus.counters().bus_off == 1);
    CHECK(r.master_bus.counters().restarts == 1);
    REQUIRE(r.drive.move_to(0.1) == 0);
    REQUIRE(r.run_until([&] { return !r.drive.moving_to_target() && r.drive.target_reached(); }, 3000));
}
