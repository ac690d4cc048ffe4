#pragma once
// A CAN bus whose received frames the test scripts, receive times included (a VirtualCanBus stamps
// them with the time of sending), and that refuses to send: for listen-only code, which must not.

#include "can/can_bus.h"

#include <cerrno>
#include <cstdint>
#include <deque>
#include <string>

namespace ocellus::test {

class ScriptedCanBus final : public can::CanBus {
public:
    // A frame that receive() hands out next-in-line, received at CLOCK_MONOTONIC t_mono_ns (stamped,
    // as SocketCAN stamps frames, in CLOCK_REALTIME).
    void push(can::CanFrame frame, int64_t t_mono_ns)
    {
        frame.t_ns = t_mono_ns + (can::realtime_ns() - can::monotonic_ns());
        frames_.push_back(frame);
    }
    int send(const can::CanFrame&, const can::TxOptions& = {}) override
    {
        ++sends_;
        return -EPERM;
    }
    int flush() override { return 0; }
    int receive(can::CanFrame& out) override
    {
        if (frames_.empty()) {
            return -EAGAIN;
        }
        out = frames_.front();
        frames_.pop_front();
        ++counters_.rx_frames;
        return 0;
    }
    int wait(int) override { return frames_.empty() ? 0 : 1; }
    int fd() const override { return -1; }
    std::size_t tx_pending() const override { return 0; }
    can::BusState bus_state() const override { return can::BusState::Active; }
    can::CanCounters counters() const override { return counters_; }
    bool fd_enabled() const override { return false; }
    const std::string& name() const override { return name_; }
    const std::string& last_error() const override { return error_; }

    uint64_t sends() const { return sends_; }
    std::size_t pending() const { return frames_.size(); }

private:
    std::deque<can::CanFrame> frames_;
    can::CanCounters counters_;
    uint64_t sends_ = 0;
    std::string name_ = "scripted";
    std::string error_;
};

// The velocity TPDO (TPDO2 of canopen::default_tpdo2) of `node` reporting `counts_per_s`.
inline can::CanFrame velocity_tpdo(uint8_t node, int32_t counts_per_s)
{
    can::CanFrame f;
    f.id = 0x280u + node;
    f.len = 6;
    const auto raw = static_cast<uint32_t>(counts_per_s);
    for (int b = 0; b < 4; ++b) {
        f.data[static_cast<std::size_t>(b)] = static_cast<uint8_t>(raw >> (8 * b));
    }
    return f;
}

} // namespace ocellus::test
