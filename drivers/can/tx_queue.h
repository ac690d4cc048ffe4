#pragma once
// A bounded transmit queue ordered by priority, with per-frame deadlines: the part of a CAN driver
// that decides which frame goes to the controller next. Pure (time is passed in), pre-sized at
// construction, no allocation afterwards. Used by both SocketCanBus and VirtualCanBus.

#include "can/can_bus.h"

#include <cstddef>
#include <cstdint>
#include <vector>

namespace ocellus::can {

class TxQueue {
public:
    explicit TxQueue(std::size_t capacity);

    // 0, or -ENOBUFS when full.
    int push(const CanFrame& frame, const TxOptions& options);
    // Drops every frame whose deadline is before now_ns; returns how many.
    std::size_t expire(int64_t now_ns);
    // The most urgent frame (lowest priority, then oldest), or nullptr when empty.
    const CanFrame* front() const;
    void pop_front();

    std::size_t size() const { return size_; }
    std::size_t capacity() const { return entries_.size(); }
    bool empty() const { return size_ == 0; }

private:
    struct Entry {
        CanFrame frame;
        uint32_t priority = 0;
        int64_t deadline_ns = 0;
        uint64_t sequence = 0;
        bool used = false;
    };
    std::size_t find_front() const;

    std::vector<Entry> entries_;
    std::size_t size_ = 0;
    uint64_t next_sequence_ = 0;
    mutable std::size_t front_cache_ = SIZE_MAX;
};

} // namespace ocellus::can
