#include "can/virtual_can.h"

#include <sys/eventfd.h>

#include <algorithm>
#include <cerrno>
#include <poll.h>
#include <unistd.h>

namespace ocellus::can {

VirtualCanHub::VirtualCanHub(std::string name) : name_(std::move(name))
{
}

VirtualCanHub::~VirtualCanHub() = default;

void VirtualCanHub::attach(VirtualCanBus* bus)
{
    const std::lock_guard<std::mutex> lock(mutex_);
    endpoints_.push_back(bus);
}

void VirtualCanHub::detach(VirtualCanBus* bus)
{
    const std::lock_guard<std::mutex> lock(mutex_);
    endpoints_.erase(std::remove(endpoints_.begin(), endpoints_.end(), bus), endpoints_.end());
}

int VirtualCanHub::transmit(const CanFrame& frame, const VirtualCanBus* sender)
{
    const std::lock_guard<std::mutex> lock(mutex_);
    if (state_ == BusState::BusOff) {
        return -ENETDOWN;
    }
    if (hold_) {
        return -EAGAIN;
    }
    CanFrame stamped = frame;
    stamped.t_ns = realtime_ns();
    ++wire_frames_;
    for (VirtualCanBus* e : endpoints_) {
        const bool own = e == sender;
        if (!own && !sender->options_.loopback) {
            continue;
        }
        if (e->accepts(stamped, own)) {
            e->deliver(stamped);
        }
    }
    return 0;
}

void VirtualCanHub::inject_error(const CanFrame& error_frame)
{
    const std::lock_guard<std::mutex> lock(mutex_);
    CanFrame stamped = error_frame;
    stamped.error = true;
    stamped.t_ns = realtime_ns();
    ErrorState probe;
    probe.bus = state_;
    decode_error_frame(stamped, probe);
    state_ = probe.bus;
    for (VirtualCanBus* e : endpoints_) {
        if (e->options_.error_mask & stamped.id) {
            e->deliver(stamped);
        }
    }
}

void VirtualCanHub::go_bus_off()
{
    inject_error(make_bus_off_frame());
}

void VirtualCanHub::restart()
{
    inject_error(make_restarted_frame());
}

void VirtualCanHub::hold_transmissions(bool hold)
{
    const std::lock_guard<std::mutex> lock(mutex_);
    hold_ = hold;
}

BusState VirtualCanHub::state() const
{
    const std::lock_guard<std::mutex> lock(mutex_);
    return state_;
}

uint64_t VirtualCanHub::frames_on_wire() const
{
    const std::lock_guard<std::mutex> lock(mutex_);
    return wire_frames_;
}

VirtualCanBus::VirtualCanBus(VirtualCanHub& hub, VirtualCanOptions options) :
    hub_(hub),
    options_(std::move(options)),
    tx_(options_.tx_queue_frames),
    rx_ring_(std::max<std::size_t>(1, options_.rx_queue_frames))
{
    event_fd_ = eventfd(0, EFD_CLOEXEC | EFD_NONBLOCK);
    if (event_fd_ < 0) {
        last_error_ = "eventfd failed";
    }
    hub_.attach(this);
}

VirtualCanBus::~VirtualCanBus()
{
    hub_.detach(this);
    if (event_fd_ >= 0) {
        close(event_fd_);
    }
}

bool VirtualCanBus::accepts(const CanFrame& frame, bool own) const
{
    if (own && !options_.receive_own) {
        return false;
    }
    if (frame.fd && !options_.fd) {
        return false;
    }
    if (options_.filters.empty()) {
        return true;
    }
    for (const CanFilter& f : options_.filters) {
        if (f.matches(frame)) {
            return true;
        }
    }
    return false;
}

void VirtualCanBus::deliver(const CanFrame& frame)
{
    const std::lock_guard<std::mutex> lock(rx_mutex_);
    if (rx_count_ == rx_ring_.size()) {
        ++rx_drops_;
        return;
    }
    rx_ring_[(rx_head_ + rx_count_) % rx_ring_.size()] = frame;
    ++rx_count_;
    const uint64_t one = 1;
    [[maybe_unused]] const ssize_t n = write(event_fd_, &one, sizeof one);
}

int VirtualCanBus::send(const CanFrame& frame, const TxOptions& options)
{
    std::string why;
    if (check_frame(frame, &why) != 0) {
        last_error_ = hub_.name() + ": " + why;
        return -EINVAL;
    }
    if (frame.fd && !options_.fd) {
        last_error_ = hub_.name() + ": CAN FD frame on an endpoint without FD";
        return -EINVAL;
    }
    const std::lock_guard<std::mutex> lock(tx_mutex_);
    tx_expired_ += tx_.expire(monotonic_ns());
    if (tx_.push(frame, options) != 0) {
        ++tx_overflow_;
        last_error_ = hub_.name() + ": transmit queue full";
        return -ENOBUFS;
    }
    const int rc = flush_locked();
    return rc == -EAGAIN ? 0 : rc;
}

int VirtualCanBus::flush()
{
    const std::lock_guard<std::mutex> lock(tx_mutex_);
    const int rc = flush_locked();
    return rc == -EAGAIN ? 0 : rc;
}

int VirtualCanBus::flush_locked()
{
    tx_expired_ += tx_.expire(monotonic_ns());
    if (bus_state() == BusState::BusOff) {
        return tx_.empty() ? 0 : -ENETDOWN;
    }
    while (const CanFrame* f = tx_.front()) {
        const int rc = hub_.transmit(*f, this);
        if (rc != 0) {
            return rc;
        }
        tx_.pop_front();
        ++tx_frames_;
    }
    return 0;
}

int VirtualCanBus::receive(CanFrame& out)
{
    bool restarted = false;
    int rc = -EAGAIN;
    {
        const std::lock_guard<std::mutex> lock(rx_mutex_);
        while (rx_count_ != 0) {
            out = rx_ring_[rx_head_];
            rx_head_ = (rx_head_ + 1) % rx_ring_.size();
            --rx_count_;
            if (out.error) {
                restarted = decode_error_frame(out, errors_).restarted || restarted;
                if (!options_.deliver_error_frames) {
                    continue;
                }
            } else {
                ++rx_frames_;
            }
            rc = 0;
            break;
        }
        if (rx_count_ == 0) {
            uint64_t drain = 0;
            [[maybe_unused]] const ssize_t n = read(event_fd_, &drain, sizeof drain);
        }
    }
    if (restarted) {
        flush();
    }
    return rc;
}

int VirtualCanBus::wait(int timeout_ms)
{
    pollfd p {event_fd_, POLLIN, 0};
    const int n = poll(&p, 1, timeout_ms);
    if (n < 0) {
        return -errno;
    }
    return n == 0 ? -ETIMEDOUT : 0;
}

std::size_t VirtualCanBus::tx_pending() const
{
    const std::lock_guard<std::mutex> lock(tx_mutex_);
    return tx_.size();
}

BusState VirtualCanBus::bus_state() const
{
    const std::lock_guard<std::mutex> lock(rx_mutex_);
    return errors_.bus;
}

CanCounters VirtualCanBus::counters() const
{
    CanCounters c;
    {
        const std::lock_guard<std::mutex> lock(rx_mutex_);
        c = errors_.counters;
        c.rx_frames = rx_frames_;
        c.rx_drops = rx_drops_;
    }
    const std::lock_guard<std::mutex> lock(tx_mutex_);
    c.tx_frames = tx_frames_;
    c.tx_expired = tx_expired_;
    c.tx_overflow = tx_overflow_;
    return c;
}

} // namespace ocellus::can
