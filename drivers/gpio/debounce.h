#pragma once
// Software debounce of one input line, and the bounded event queue of the GPIO backends.
//
// libgpiod 1.6 (GPIO uAPI v1) has no debounce, so raw kernel edges go through a Debouncer, a pure state
// machine fed with (t_ns, physical level) edges and with the passing of time:
//   Stable  - an edge opens a window; every further edge restarts it; when the window of debounce_ns
//             ends with the pin at a new level the change is accepted, timestamped with the edge that
//             started the final stable period. A burst that ends at the old level is all bounces.
//   Leading - an edge at a new level outside a lockout is accepted at once and starts a lockout of
//             debounce_ns; edges inside it are counted; when it ends with the pin at another level than
//             the accepted one, that level is accepted (timestamp: its last edge) and a new lockout starts.
// Every raw edge that does not become an accepted change counts as a bounce. An edge to the level the pin
// already has means the kernel lost an edge in between: it is reported as an overrun and ignored.
// Known limit: the debouncer sees only edges, so a level change the kernel lost (queue overflow) is
// corrected only by the next edge.

#include "gpio/gpio.h"

#include <array>
#include <cstdint>
#include <limits>

namespace ocellus {

struct AcceptedChange {
    bool level = false; // physical level
    int64_t t_ns = 0;
};

class Debouncer {
public:
    static constexpr int64_t kNever = std::numeric_limits<int64_t>::max();

    void reset(bool physical_level, int64_t debounce_ns, DebounceMode mode);

    // Settles up to t_ns, then applies the edge. Writes up to two accepted changes to `out` (one from
    // settling, one from a leading edge) and returns their number. Sets *lost when the edge repeats the
    // current raw level (the kernel lost an edge in between); such an edge changes nothing.
    int edge(int64_t t_ns, bool physical_level, std::array<AcceptedChange, 2>& out, bool* lost);
    // Lets time pass up to now_ns. Returns true with `out` set when a change is accepted.
    bool settle(int64_t now_ns, AcceptedChange& out);
    // The time at which settle() may next accept a change or close a window; kNever when idle.
    int64_t deadline_ns() const;

    bool level() const { return accepted_; } // debounced physical level
    bool raw() const { return raw_; }
    uint64_t bounces() const { return bounces_; }

private:
    int64_t debounce_ns_ = 0;
    DebounceMode mode_ {};
    bool accepted_ = false;
    bool raw_ = false;
    int64_t raw_since_ns_ = 0; // time of the last raw edge
    int64_t lockout_until_ns_ = std::numeric_limits<int64_t>::min(); // Leading
    uint32_t window_edges_ = 0; // raw edges not yet decided
    uint64_t bounces_ = 0;
};

// Fixed-capacity FIFO that drops its oldest entry when full (the caller counts the overrun).
template <typename T, uint32_t Capacity>
class EventRing {
    static_assert((Capacity & (Capacity - 1)) == 0, "capacity must be a power of two");

public:
    // Returns false when the oldest entry had to be dropped.
    bool push(const T& value)
    {
        bool kept = true;
        if (size_ == Capacity) {
            head_ = (head_ + 1) & (Capacity - 1);
            --size_;
            kept = false;
        }
        items_[(head_ + size_) & (Capacity - 1)] = value;
        ++size_;
        return kept;
    }
    bool pop(T& out)
    {
        if (size_ == 0) {
            return false;
        }
        out = items_[head_];
        head_ = (head_ + 1) & (Capacity - 1);
        --size_;
        return true;
    }
    bool empty() const { return size_ == 0; }
    uint32_t size() const { return size_; }
    void clear() { head_ = size_ = 0; }

private:
    std::array<T, Capacity> items_ {};
    uint32_t head_ = 0;
    uint32_t size_ = 0;
};

} // namespace ocellus
