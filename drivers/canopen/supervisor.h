#pragma once
// Safety around CANopen drives: an e-stop input, a command watchdog and the drives' heartbeats.
// Any of an e-stop edge, no command for command_timeout_ns, or a lost heartbeat puts every drive
// into quick stop at once (RPDO1 with the quick-stop controlword, top transmit priority), and the
// drives are held there (Cia402Drive::hold(): enable() is refused) until reset() and a new enable().
//
// The e-stop is an EstopInput: a poll()-able descriptor plus edge events with a CLOCK_MONOTONIC
// timestamp, which is what a libgpiod 1.6 line request with edge events offers
// (gpiod::line::event_get_fd(), event_read() -> line_event{timestamp, event_type}); an adapter over
// drivers/gpio is a dozen lines. SimulatedEstop is the host double.
//
// CanopenMaster is the single-threaded loop that owns the drives: it polls the bus and the e-stop
// together, so an e-stop edge wakes it immediately, then supervises, dispatches received frames,
// produces SYNC and ticks the drives.

#include "can/can_bus.h"
#include "canopen/cia301.h"
#include "canopen/cia402.h"

#include <atomic>
#include <cstdint>
#include <deque>
#include <mutex>
#include <string>
#include <vector>

namespace ocellus::canopen {

struct EstopEvent {
    bool pressed = false; // true: the e-stop went active
    int64_t t_ns = 0; // CLOCK_MONOTONIC time of the edge (the kernel's, for a GPIO line)
};

class EstopInput {
public:
    virtual ~EstopInput() = default;
    virtual int fd() const = 0; // readable while an edge waits
    virtual int read(EstopEvent& out) = 0; // 0, or -EAGAIN when no edge waits
    virtual bool pressed() const = 0; // the current level
};

// Thread-safe host double: press()/release() from any thread.
class SimulatedEstop final : public EstopInput {
public:
    SimulatedEstop();
    SimulatedEstop(const SimulatedEstop&) = delete;
    SimulatedEstop& operator=(const SimulatedEstop&) = delete;
    ~SimulatedEstop() override;
    void press(int64_t t_ns);
    void release(int64_t t_ns);
    int fd() const override { return fd_; }
    int read(EstopEvent& out) override;
    bool pressed() const override;

private:
    void push(bool pressed, int64_t t_ns);
    int fd_ = -1;
    mutable std::mutex mutex_;
    std::deque<EstopEvent> events_;
    bool level_ = false;
};

enum class StopReason : uint8_t { None, Estop, CommandTimeout, HeartbeatLost };
const char* to_string(StopReason reason);

struct SupervisorOptions {
    int64_t command_timeout_ns = 200'000'000; // 0: no command watchdog
    bool stop_on_heartbeat_loss = true;
};

struct SupervisorCounters {
    uint64_t estop_edges = 0;
    uint64_t estop_trips = 0; // stops by the e-stop; a press while already stopped by it is only an edge
    uint64_t command_timeouts = 0;
    uint64_t heartbeat_trips = 0;
    uint64_t quick_stop_frames = 0;
    uint64_t send_failures = 0;
};

// "estop_edges=2 estop_trips=1 ..." for reports and the systemd status line.
std::string format_counters(const SupervisorCounters& c);

class SafetySupervisor {
public:
    SafetySupervisor(std::vector<Cia402Drive*> drives, EstopInput* estop, SupervisorOptions options = {});

    // A command arrived (from any thread): restarts the command watchdog.
    void feed(int64_t now_ns) { last_command_ns_.store(now_ns, std::memory_order_relaxed); }
    // Reads pending e-stop edges and checks the watchdog and heartbeats; trips (quick stop on every
    // drive) on the first cause. Returns the cause when it tripped in this call.
    StopReason check(int64_t now_ns);
    // Clears a trip when its cause is gone (e-stop released, heartbeats back). 0 or -EBUSY.
    int reset(int64_t now_ns);

    bool tripped() const { return reason_ != StopReason::None; }
    StopReason reason() const { return reason_; }
    int64_t last_edge_ns() const { return last_edge_ns_; } // the e-stop edge that tripped
    const SupervisorCounters& counters() const { return counters_; }

private:
    void trip(StopReason reason);

    std::vector<Cia402Drive*> drives_;
    EstopInput* estop_;
    const SupervisorOptions options_;
    std::atomic<int64_t> last_command_ns_ {-1};
    StopReason reason_ = StopReason::None;
    int64_t last_edge_ns_ = 0;
    SupervisorCounters counters_;
};

struct MasterOptions {
    int64_t sync_period_ns = 10'000'000; // 0: no SYNC (the drives then send no TPDOs)
    uint8_t sync_counter_overflow = 0;
};

class CanopenMaster {
public:
    CanopenMaster(can::CanBus& bus, MasterOptions options = {});
    void add(Cia402Drive& drive);
    void set_supervisor(SafetySupervisor* supervisor, EstopInput* estop);

    // Waits up to timeout_ms for a frame or an e-stop edge (or the next SYNC), then step(). 0/-errno.
    int spin_once(int timeout_ms);
    // Without waiting: supervise, receive and dispatch every frame, SYNC, tick the drives, flush.
    void step(int64_t now_ns);

    uint64_t frames() const { return frames_; }
    const SyncProducer& sync() const { return sync_; }

private:
    can::CanBus& bus_;
    std::vector<Cia402Drive*> drives_;
    SafetySupervisor* supervisor_ = nullptr;
    EstopInput* estop_ = nullptr;
    SyncProducer sync_;
    uint64_t frames_ = 0;
};

} // namespace ocellus::canopen
