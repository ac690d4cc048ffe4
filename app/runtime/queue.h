#pragma once
// Bounded queues between pipeline threads, each with an explicit policy.
//
// LatestValue<T>: a single slot. publish() replaces an unread value and counts it as dropped: the
//   right policy for frames, where the newest frame matters and old ones are worth nothing.
//   With Backpressure::Block the publisher instead waits until the slot is free: replay as fast as
//   possible uses this so that no frame is lost and results do not depend on thread timing.
// Fifo<T, N>: lossless first-in first-out with a power-of-two capacity N, for actuator commands.
//   try_push() refuses when full (the caller decides), push_wait() waits up to a deadline.
// Both allocate nothing after construction and are safe for one or more producers and consumers.

#include <array>
#include <chrono>
#include <condition_variable>
#include <cstdint>
#include <mutex>
#include <optional>

namespace ocellus {

enum class Backpressure : uint8_t { DropOldest, Block };

namespace detail {

// What both queues share: one lock, a condition for each direction and the closed flag.
struct QueueGate {
    mutable std::mutex mutex;
    std::condition_variable readable;
    std::condition_variable writable;
    bool closed = false;

    // Wakes every waiter; pushes fail from now on, pops drain what is left.
    void close()
    {
        std::lock_guard lock(mutex);
        closed = true;
        readable.notify_all();
        writable.notify_all();
    }
};

} // namespace detail

template <typename T>
class LatestValue {
public:
    explicit LatestValue(Backpressure policy = Backpressure::DropOldest) : policy_(policy) { }

    // Returns false only when the queue is closed (the value is then dropped).
    bool publish(T&& value)
    {
        std::unique_lock lock(gate_.mutex);
        if (policy_ == Backpressure::Block) {
            gate_.writable.wait(lock, [&] { return !slot_ || gate_.closed; });
        }
        if (gate_.closed) {
            return false;
        }
        if (slot_) {
            ++dropped_;
        }
        slot_ = std::move(value);
        ++published_;
        gate_.readable.notify_one();
        return true;
    }

    // Waits up to `timeout` for a value. Empty when the timeout passes or the queue is closed and empty.
    std::optional<T> take(std::chrono::milliseconds timeout)
    {
        std::unique_lock lock(gate_.mutex);
        if (!gate_.readable.wait_for(lock, timeout, [&] { return slot_.has_value() || gate_.closed; })) {
            return std::nullopt;
        }
        if (!slot_) {
            return std::nullopt;
        }
        std::optional<T> out = std::move(slot_);
        slot_.reset();
        gate_.writable.notify_one();
        return out;
    }

    // Wakes every waiter; publish() fails from now on, take() drains what is left.
    void close() { gate_.close(); }

    bool closed() const
    {
        std::lock_guard lock(gate_.mutex);
        return gate_.closed && !slot_;
    }
    uint64_t dropped() const
    {
        std::lock_guard lock(gate_.mutex);
        return dropped_;
    }
    uint64_t published() const
    {
        std::lock_guard lock(gate_.mutex);
        return published_;
    }
    int depth() const
    {
        std::lock_guard lock(gate_.mutex);
        return slot_ ? 1 : 0;
    }

private:
    const Backpressure policy_;
    detail::QueueGate gate_;
    std::optional<T> slot_;
    uint64_t dropped_ = 0;
    uint64_t published_ = 0;
};

template <typename T, std::size_t N>
class Fifo {
    static_assert(N >= 2 && (N & (N - 1)) == 0, "Fifo capacity must be a power of two");

public:
    bool try_push(T value)
    {
        std::lock_guard lock(gate_.mutex);
        if (count_ == N || gate_.closed) {
            ++refused_;
            return false;
        }
        push_locked(std::move(value));
        return true;
    }

    bool push_wait(T value, std::chrono::steady_clock::time_point deadline)
    {
        std::unique_lock lock(gate_.mutex);
        if (!gate_.writable.wait_until(lock, deadline, [&] { return count_ < N || gate_.closed; }) || gate_.closed) {
            ++refused_;
            return false;
        }
        push_locked(std::move(value));
        return true;
    }

    std::optional<T> pop_wait(std::chrono::milliseconds timeout)
    {
        std::unique_lock lock(gate_.mutex);
        if (!gate_.readable.wait_for(lock, timeout, [&] { return count_ > 0 || gate_.closed; }) || count_ == 0) {
            return std::nullopt;
        }
        std::optional<T> out = std::move(ring_[head_ & (N - 1)]);
        ++head_;
        --count_;
        gate_.writable.notify_one();
        return out;
    }

    void close() { gate_.close(); }

    std::size_t size() const
    {
        std::lock_guard lock(gate_.mutex);
        return count_;
    }
    bool closed() const
    {
        std::lock_guard lock(gate_.mutex);
        return gate_.closed;
    }
    uint64_t refused() const
    {
        std::lock_guard lock(gate_.mutex);
        return refused_;
    }
    static constexpr std::size_t capacity() { return N; }

private:
    void push_locked(T&& value)
    {
        ring_[(head_ + count_) & (N - 1)] = std::move(value);
        ++count_;
        gate_.readable.notify_one();
    }

    detail::QueueGate gate_;
    std::array<T, N> ring_ {};
    std::size_t head_ = 0;
    std::size_t count_ = 0;
    uint64_t refused_ = 0;
};

} // namespace ocellus
