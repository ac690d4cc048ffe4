#pragma once
// An in-process CAN bus for host tests, with the kernel's loopback semantics for raw sockets:
// a frame one endpoint sends reaches every other endpoint on the same hub whose filters pass it
// (unless the sender turned loopback off), and the sender itself only with receive_own
// (CAN_RAW_RECV_OWN_MSGS); an endpoint without FD gets no FD frames and may not send them; error
// frames reach endpoints whose error mask asks for their class. Receive queues are bounded: a full
// one drops the frame and counts it, as SO_RXQ_OVFL does. Each endpoint has an eventfd, so event
// loops poll() it exactly like a socket. Thread-safe: endpoints may live on different threads.
//
// The hub also plays the controller: inject error frames, go bus-off and restart, or hold every
// transmission (a controller that cannot get on the wire), so tests reach the error paths.

#include "can/can_bus.h"
#include "can/error_frame.h"
#include "can/tx_queue.h"

#include <mutex>
#include <string>
#include <vector>

namespace ocellus::can {

struct VirtualCanOptions {
    bool fd = false; // CAN_RAW_FD_FRAMES
    bool loopback = true; // CAN_RAW_LOOPBACK: other endpoints see what this one sends
    bool receive_own = false; // CAN_RAW_RECV_OWN_MSGS
    std::vector<CanFilter> filters; // CAN_RAW_FILTER; empty: every data frame
    uint32_t error_mask = 0xFFFFFFFFu; // CAN_RAW_ERR_FILTER classes; 0: no error frames
    bool deliver_error_frames = false; // receive() hands error frames out too (after counting them)
    std::size_t rx_queue_frames = 256;
    std::size_t tx_queue_frames = 64;
};

class VirtualCanBus;

class VirtualCanHub {
public:
    explicit VirtualCanHub(std::string name = "vcan0");
    VirtualCanHub(const VirtualCanHub&) = delete;
    VirtualCanHub& operator=(const VirtualCanHub&) = delete;
    ~VirtualCanHub();

    const std::string& name() const { return name_; }

    // Controller simulation. inject_error() delivers an error frame to every endpoint that asks for
    // its class; a bus-off frame also stops all transmission until restart().
    void inject_error(const CanFrame& error_frame);
    void go_bus_off(); // inject_error(make_bus_off_frame())
    void restart(); // back on the bus; endpoints get CAN_ERR_RESTARTED and send what they hold
    void hold_transmissions(bool hold); // true: the controller takes no frames (they stay queued)
    BusState state() const;
    uint64_t frames_on_wire() const;

private:
    friend class VirtualCanBus;
    void attach(VirtualCanBus* bus);
    void detach(VirtualCanBus* bus);
    int transmit(const CanFrame& frame, const VirtualCanBus* sender); // 0, -EAGAIN, -ENETDOWN

    std::string name_;
    mutable std::mutex mutex_;
    std::vector<VirtualCanBus*> endpoints_;
    BusState state_ = BusState::Active;
    bool hold_ = false;
    uint64_t wire_frames_ = 0;
};

class VirtualCanBus final : public CanBus {
public:
    VirtualCanBus(VirtualCanHub& hub, VirtualCanOptions options = {});
    VirtualCanBus(const VirtualCanBus&) = delete;
    VirtualCanBus& operator=(const VirtualCanBus&) = delete;
    ~VirtualCanBus() override;

    int send(const CanFrame& frame, const TxOptions& options = {}) override;
    int flush() override;
    int receive(CanFrame& out) override;
    int wait(int timeout_ms) override;
    int fd() const override { return event_fd_; }
    std::size_t tx_pending() const override;
    BusState bus_state() const override;
    CanCounters counters() const override;
    bool fd_enabled() const override { return options_.fd; }
    const std::string& name() const override { return hub_.name(); }
    const std::string& last_error() const override { return last_error_; }

private:
    friend class VirtualCanHub;
    bool accepts(const CanFrame& frame, bool own) const;
    void deliver(const CanFrame& frame); // called by the hub with its lock held
    int flush_locked();

    VirtualCanHub& hub_;
    const VirtualCanOptions options_;
    int event_fd_ = -1;

    mutable std::mutex tx_mutex_;
    TxQueue tx_;
    uint64_t tx_frames_ = 0, tx_expired_ = 0, tx_overflow_ = 0;

    mutable std::mutex rx_mutex_;
    std::vector<CanFrame> rx_ring_;
    std::size_t rx_head_ = 0, rx_count_ = 0;
    uint64_t rx_frames_ = 0, rx_drops_ = 0;
    ErrorState errors_;

    std::string last_error_;
};

} // namespace ocellus::can
