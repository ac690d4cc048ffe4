#pragma once
// SocketCAN: a raw CAN socket (PF_CAN, CAN_RAW) bound to a named interface (can0, vcan0, ...).
// Classic CAN and CAN FD (CAN_RAW_FD_FRAMES, refused with -EOPNOTSUPP when the interface's MTU is
// classic), kernel filters (CAN_RAW_FILTER), error frames (CAN_RAW_ERR_FILTER) decoded into the
// counters and the bus state, kernel receive times (SO_TIMESTAMP), kernel drop counts (SO_RXQ_OVFL).
// Non-blocking throughout: the socket is O_NONBLOCK and fd() goes into poll().
//
// Transmission goes through a priority/deadline queue (tx_queue.h). After a bus-off error frame the
// bus hands nothing more to the kernel (frames wait in the queue, expired ones are dropped and
// counted) and resumes when the controller reports its restart (CAN_ERR_RESTARTED / CRTL_ACTIVE).
// A full kernel queue (-ENOBUFS/-EAGAIN from write) also keeps the frame queued for flush().

#include "can/can_bus.h"
#include "can/error_frame.h"
#include "can/tx_queue.h"

#include <mutex>
#include <string>
#include <vector>

namespace ocellus::can {

struct SocketCanOptions {
    std::string interface = "can0";
    bool fd = false; // enable CAN FD frames
    bool loopback = true; // CAN_RAW_LOOPBACK
    bool receive_own = false; // CAN_RAW_RECV_OWN_MSGS
    std::vector<CanFilter> filters; // empty: every frame
    uint32_t error_mask = 0x1FFFFFFFu; // CAN_RAW_ERR_FILTER; 0: no error frames
    bool deliver_error_frames = false; // receive() hands error frames out too
    std::size_t tx_queue_frames = 64;
    int receive_buffer_bytes = 0; // SO_RCVBUF; 0: the kernel default
};

class SocketCanBus final : public CanBus {
public:
    explicit SocketCanBus(SocketCanOptions options);
    SocketCanBus(const SocketCanBus&) = delete;
    SocketCanBus& operator=(const SocketCanBus&) = delete;
    ~SocketCanBus() override;

    // Opens and binds the socket. -ENODEV for an unknown interface, -EOPNOTSUPP for FD on a classic
    // interface, -EAFNOSUPPORT without the can-raw module, another -errno otherwise.
    int open();
    void close();
    bool is_open() const { return sock_ >= 0; }

    int send(const CanFrame& frame, const TxOptions& options = {}) override;
    int flush() override;
    int receive(CanFrame& out) override;
    int wait(int timeout_ms) override;
    int fd() const override { return sock_; }
    std::size_t tx_pending() const override;
    BusState bus_state() const override;
    CanCounters counters() const override;
    bool fd_enabled() const override { return options_.fd; }
    const std::string& name() const override { return options_.interface; }
    const std::string& last_error() const override { return last_error_; }

private:
    int fail(int rc, const std::string& what);
    int flush_locked();
    int write_frame(const CanFrame& frame);

    const SocketCanOptions options_;
    int sock_ = -1;

    mutable std::mutex tx_mutex_;
    TxQueue tx_;
    uint64_t tx_frames_ = 0, tx_expired_ = 0, tx_overflow_ = 0, tx_errors_ = 0;

    mutable std::mutex rx_mutex_;
    ErrorState errors_;
    uint64_t rx_frames_ = 0, rx_errors_ = 0;
    uint32_t rx_drops_ = 0; // the kernel's cumulative count

    std::string last_error_;
};

} // namespace ocellus::can
