#include "canopen/supervisor.h"

#include "common/counter_text.h"

#include <sys/eventfd.h>

#include <algorithm>
#include <cerrno>
#include <poll.h>
#include <unistd.h>

namespace ocellus::canopen {

SimulatedEstop::SimulatedEstop()
{
    fd_ = eventfd(0, EFD_CLOEXEC | EFD_NONBLOCK);
}

SimulatedEstop::~SimulatedEstop()
{
    if (fd_ >= 0) {
        close(fd_);
    }
}

void SimulatedEstop::push(bool pressed, int64_t t_ns)
{
    const std::lock_guard<std::mutex> lock(mutex_);
    level_ = pressed;
    events_.push_back({pressed, t_ns});
    const uint64_t one = 1;
    [[maybe_unused]] const ssize_t n = write(fd_, &one, sizeof one);
}

void SimulatedEstop::press(int64_t t_ns)
{
    push(true, t_ns);
}
void SimulatedEstop::release(int64_t t_ns)
{
    push(false, t_ns);
}

int SimulatedEstop::read(EstopEvent& out)
{
    const std::lock_guard<std::mutex> lock(mutex_);
    if (events_.empty()) {
        return -EAGAIN;
    }
    out = events_.front();
    events_.pop_front();
    if (events_.empty()) {
        uint64_t drain = 0;
        [[maybe_unused]] const ssize_t n = ::read(fd_, &drain, sizeof drain);
    }
    return 0;
}

bool SimulatedEstop::pressed() const
{
    const std::lock_guard<std::mutex> lock(mutex_);
    return level_;
}

const char* to_string(StopReason r)
{
    switch (r) {
    case StopReason::None: return "none";
    case StopReason::Estop: return "e-stop";
    case StopReason::CommandTimeout: return "command timeout";
    case StopReason::HeartbeatLost: return "heartbeat lost";
    }
    return "?";
}

std::string format_counters(const SupervisorCounters& c)
{
    return format_counter_fields({{"estop_edges", c.estop_edges}, {"estop_trips", c.estop_trips},
        {"command_timeouts", c.command_timeouts}, {"heartbeat_trips", c.heartbeat_trips},
        {"quick_stop_frames", c.quick_stop_frames}, {"send_failures", c.send_failures}});
}

SafetySupervisor::SafetySupervisor(std::vector<Cia402Drive*> drives, EstopInput* estop, SupervisorOptions options) :
    drives_(std::move(drives)), estop_(estop), options_(options)
{
}

void SafetySupervisor::trip(StopReason reason)
{
    // Every drive first, bookkeeping after: the frames are what matters.
    for (Cia402Drive* d : drives_) {
        d->hold(true);
        const int rc = d->quick_stop();
        ++counters_.quick_stop_frames;
        if (rc != 0 && rc != -ENETDOWN) {
            ++counters_.send_failures;
        }
    }
    const StopReason before = reason_;
    if (reason_ == StopReason::None) {
        reason_ = reason;
    }
    if (before == reason) {
        // The same stop seen again: one press read first as the level and then as its queued edge.
        // The frames went out again; it is not another trip.
        return;
    }
    switch (reason) {
    case StopReason::Estop: ++counters_.estop_trips; break;
    case StopReason::CommandTimeout: ++counters_.command_timeouts; break;
    case StopReason::HeartbeatLost: ++counters_.heartbeat_trips; break;
    case StopReason::None: break;
    }
}

StopReason SafetySupervisor::check(int64_t now_ns)
{
    if (estop_ != nullptr) {
        EstopEvent e;
        bool pressed_edge = false;
        while (estop_->read(e) == 0) {
            ++counters_.estop_edges;
            if (e.pressed && !pressed_edge) {
                pressed_edge = true;
                last_edge_ns_ = e.t_ns;
            }
        }
        if (pressed_edge || (estop_->pressed() && reason_ == StopReason::None)) {
            trip(StopReason::Estop);
            return StopReason::Estop;
        }
    }
    if (reason_ != StopReason::None) {
        return StopReason::None; // already stopped; the drives keep the quick-stop controlword
    }
    const int64_t last = last_command_ns_.load(std::memory_order_relaxed);
    if (options_.command_timeout_ns > 0 && last >= 0 && now_ns - last > options_.command_timeout_ns) {
        trip(StopReason::CommandTimeout);
        return StopReason::CommandTimeout;
    }
    if (options_.stop_on_heartbeat_loss) {
        for (const Cia402Drive* d : drives_) {
            if (d->heartbeat_lost()) {
                trip(StopReason::HeartbeatLost);
                return StopReason::HeartbeatLost;
            }
        }
    }
    return StopReason::None;
}

int SafetySupervisor::reset(int64_t now_ns)
{
    if (estop_ != nullptr && estop_->pressed()) {
        return -EBUSY;
    }
    for (const Cia402Drive* d : drives_) {
        if (d->heartbeat_lost()) {
            return -EBUSY;
        }
    }
    reason_ = StopReason::None;
    for (Cia402Drive* d : drives_) {
        d->hold(false);
    }
    feed(now_ns);
    return 0;
}

CanopenMaster::CanopenMaster(can::CanBus& bus, MasterOptions options) : bus_(bus)
{
    sync_.period_ns = options.sync_period_ns;
    sync_.counter_overflow = options.sync_counter_overflow;
}

void CanopenMaster::add(Cia402Drive& drive)
{
    drives_.push_back(&drive);
}

void CanopenMaster::set_supervisor(SafetySupervisor* supervisor, EstopInput* estop)
{
    supervisor_ = supervisor;
    estop_ = estop;
}

int CanopenMaster::spin_once(int timeout_ms)
{
    pollfd fds[2] = {{bus_.fd(), POLLIN, 0}, {estop_ ? estop_->fd() : -1, POLLIN, 0}};
    int wait_ms = timeout_ms;
    if (sync_.period_ns > 0 && sync_.next_ns >= 0) {
        const int64_t to_sync_ms = (sync_.next_ns - can::monotonic_ns() + 999999) / 1000000;
        wait_ms =
            static_cast<int>(std::max<int64_t>(0, std::min<int64_t>(wait_ms < 0 ? INT32_MAX : wait_ms, to_sync_ms)));
    }
    const int n = poll(fds, estop_ ? 2 : 1, wait_ms);
    if (n < 0 && errno != EINTR) {
        return -errno;
    }
    step(can::monotonic_ns());
    return 0;
}

void CanopenMaster::step(int64_t now_ns)
{
    if (supervisor_ != nullptr) {
        supervisor_->check(now_ns); // the e-stop before anything else
    }
    can::CanFrame f;
    while (bus_.receive(f) == 0) {
        ++frames_;
        for (Cia402Drive* d : drives_) {
            d->on_frame(f, now_ns);
        }
    }
    for (Cia402Drive* d : drives_) {
        d->tick(now_ns);
    }
    if (supervisor_ != nullptr) {
        supervisor_->check(now_ns); // heartbeats and the watchdog, after this round's frames
    }
    can::CanFrame sync;
    if (sync_.due(now_ns, &sync)) {
        bus_.send(sync);
        for (Cia402Drive* d : drives_) {
            d->on_sync_sent();
        }
    }
    bus_.flush();
}

} // namespace ocellus::canopen
