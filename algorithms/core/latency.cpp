#include "core/latency.h"

#include <algorithm>
#include <cmath>

namespace ocellus {

LatencyRecorder::LatencyRecorder(std::size_t capacity) :
    ring_(std::max<std::size_t>(capacity, 1)), scratch_(ring_.size())
{
}

LatencyRecorder::LatencyRecorder(const LatencyRecorder& other) :
    ring_(other.ring_), scratch_(other.scratch_), next_(other.next_), count_(other.count()), max_ms_(other.max_ms_),
    last_ms_(other.last_ms())
{
}

LatencyRecorder& LatencyRecorder::operator=(const LatencyRecorder& other)
{
    if (this != &other) {
        ring_ = other.ring_;
        scratch_ = other.scratch_;
        next_ = other.next_;
        count_.store(other.count(), std::memory_order_release);
        max_ms_ = other.max_ms_;
        last_ms_.store(other.last_ms(), std::memory_order_release);
    }
    return *this;
}

void LatencyRecorder::record(double ms)
{
    ring_[next_] = ms;
    next_ = (next_ + 1) % ring_.size();
    max_ms_ = std::max(max_ms_, ms);
    last_ms_.store(ms, std::memory_order_release);
    count_.store(count_.load(std::memory_order_relaxed) + 1, std::memory_order_release);
}

double LatencyRecorder::percentile(double p) const
{
    const std::size_t n = std::min<uint64_t>(count_.load(std::memory_order_relaxed), ring_.size());
    if (n == 0) {
        return 0.0;
    }
    std::copy_n(ring_.begin(), n, scratch_.begin());
    const double clamped = std::clamp(p, 0.0, 100.0);
    std::size_t rank = static_cast<std::size_t>(std::ceil(clamped / 100.0 * static_cast<double>(n)));
    rank = std::clamp<std::size_t>(rank, 1, n);
    auto nth = scratch_.begin() + static_cast<std::ptrdiff_t>(rank - 1);
    std::nth_element(scratch_.begin(), nth, scratch_.begin() + static_cast<std::ptrdiff_t>(n));
    return *nth;
}

} // namespace ocellus
