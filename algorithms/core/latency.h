#pragma once
// LatencyRecorder: per-stage timing with no allocation after construction. It keeps the total count
// and the most recent `capacity` samples; percentiles are taken over those (nearest-rank method).
// One thread records; count() and last_ms() may be read from any thread meanwhile (a live view of a
// stage that runs on a worker), everything else from the recording thread or after it stopped.

#include <atomic>
#include <chrono>
#include <cstdint>
#include <vector>

namespace ocellus {

// Milliseconds from t0 to now on the steady clock.
inline double ms_since(std::chrono::steady_clock::time_point t0)
{
    return std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - t0).count();
}

class LatencyRecorder {
public:
    explicit LatencyRecorder(std::size_t capacity = 8192);
    LatencyRecorder(const LatencyRecorder& other);
    LatencyRecorder& operator=(const LatencyRecorder& other);

    void record(double ms);
    uint64_t count() const { return count_.load(std::memory_order_acquire); }

    // Nearest-rank percentile (0 < p <= 100) over the retained samples; 0 when there are none.
    // Not thread-safe: take it from the thread that records, or after that thread has stopped.
    double percentile(double p) const;
    double max_ms() const { return max_ms_; }
    double last_ms() const { return last_ms_.load(std::memory_order_acquire); } // newest sample; 0 before

private:
    std::vector<double> ring_;
    mutable std::vector<double> scratch_;
    std::size_t next_ = 0;
    std::atomic<uint64_t> count_ {0};
    double max_ms_ = 0.0;
    std::atomic<double> last_ms_ {0.0};
};

} // namespace ocellus
