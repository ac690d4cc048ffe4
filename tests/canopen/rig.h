#pragma once
// A closed-loop test rig: a CANopen master with one CiA 402 drive client and a simulated drive on
// one virtual bus, stepped in simulated time (1 ms per step), plus a monitor endpoint that sees
// every frame on the wire.
#include "can/virtual_can.h"
#include "canopen/cia402.h"
#include "canopen/sim_drive.h"
#include "canopen/supervisor.h"

#include <functional>
#include <utility>
#include <vector>

namespace rig {

using namespace ocellus;
using namespace ocellus::canopen;

inline can::VirtualCanOptions big_queue()
{
    can::VirtualCanOptions o;
    o.rx_queue_frames = 1 << 16;
    return o;
}

inline SupervisorOptions no_watchdog()
{
    SupervisorOptions o;
    o.command_timeout_ns = 0;
    return o;
}

struct Rig {
    can::VirtualCanHub hub {"vcan0"};
    can::VirtualCanBus master_bus {hub};
    can::VirtualCanBus drive_bus {hub};
    can::VirtualCanBus monitor {hub, big_queue()};
    SimulatedDrive sim;
    Cia402Drive drive;
    SimulatedEstop estop;
    SafetySupervisor supervisor;
    CanopenMaster master;
    int64_t t_ns = 1'000'000'000;
    static constexpr int64_t kStepNs = 1'000'000;

    explicit Rig(DriveOptions options = {}, SimDriveOptions sim_options = {}, SupervisorOptions sup = no_watchdog()) :
        sim(drive_bus, std::move(sim_options)),
        drive(master_bus, options),
        supervisor({&drive}, &estop, sup),
        master(master_bus)
    {
        master.add(drive);
        master.set_supervisor(&supervisor, &estop);
    }

    void step()
    {
        t_ns += kStepNs;
        sim.step(t_ns);
        master.step(t_ns);
    }
    // Steps until done() or max_ms; true when done.
    bool run_until(const std::function<bool()>& done, int max_ms)
    {
        for (int i = 0; i < max_ms; ++i) {
            step();
            if (done()) {
                return true;
            }
        }
        return false;
    }
    void run(int ms)
    {
        for (int i = 0; i < ms; ++i) {
            step();
        }
    }
    bool configure()
    {
        drive.configure(t_ns);
        return run_until([&] { return drive.configured() || drive.config_failed(); }, 2000) && drive.configured();
    }
    bool enable()
    {
        return drive.enable() == 0 &&
            run_until([&] { return drive.state() == DriveState::OperationEnabled; }, 500);
    }
    std::vector<can::CanFrame> wire()
    {
        std::vector<can::CanFrame> out;
        can::CanFrame f;
        while (monitor.receive(f) == 0) {
            out.push_back(f);
        }
        return out;
    }
};

} // namespace rig
