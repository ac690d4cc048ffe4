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

template <typename T>
class LatestValue {
public:
    explicit LatestValue(Backpressure policy = Backpressure::DropOldest) : policy_(policy) { }

    // Returns false only when the queue is closed (the value is then dropped).
    bool publish(T&& value)
    {
        std::unique_lock lock(mutex_);
        if (policy_ == Backpressure::Block) {
            writable_.wait(lock, [&] { return !slot_ || closed_; });
        }
        if (closed_) {
            return false;
        }
        if (slot_) {
            ++dropped_;
        }
        slot_ = std::move(value);
        ++published_;
        readable_.notify_one();
        return true;
    }

    // Waits up to `timeout` for a value. Empty when the timeout passes or the queue is closed and empty.
    std::optional<T> take(std::chrono::milliseconds timeout)
    {
        std::unique_lock lock(mutex_);
        if (!readable_.wait_for(lock, timeout, [&] { return slot_.has_value() || closed_; })) {
            return std::nullopt;
        }
        if (!slot_) {
            return std::nullopt;
        }
        std::optional<T> out = std::move(slot_);
        slot_.reset();
        writable_.notify_one();
        return out;
    }

    // Wakes every waiter; publish() fails from now on, take() drains what is left.
    void close()
    {
        std::lock_guard lock(mutex_);
        closed_ = true;
        readable_.notify_all();
        writable_.notify_all();
    }

    bool closed() const
    {
        std::lock_guard lock(mutex_);
        return closed_ && !slot_;
    }
    uint64_t dropped() const
    {
        std::lock_guard lock(mutex_);
        return dropped_;
    }
    uint64_t published() const
    {
        std::lock_guard lock(mutex_);
        return published_;
    }
    int depth() const
    {
        std::lock_guard lock(mutex_);
        return slot_ ? 1 : 0;
    }

private:
    const Backpressure policy_;
    mutable std::mutex mutex_;
    std::condition_variable readable_;
    std::condition_variable writable_;
    std::optional<T> slot_;
    bool closed_ = false;
    uint64_t dropped_ = 0;
    uint64_t published_ = 0;
};

template <typename T, std::size_t N>
class Fifo {
    static_assert(N >= 2 && (N & (N - 1)) == 0, "Fifo capacity must be a power of two");

public:
    bool try_push(T value)
    {
        std::lock_guard lock(mutex_);
        if (count_ == N || closed_) {
            ++refused_;
            return false;
        }
        push_locked(std::move(value));
        return true;
    }

    bool push_wait(T value, std::chrono::steady_clock::time_point deadline)
    {
        std::unique_lock lock(mutex_);
        if (!writable_.wait_until(lock, deadline, [&] { return count_ < N || closed_; }) || closed_) {
            ++refused_;
            return false;
        }
        push_locked(std::move(value));
        return true;
    }

    std::optional<T> pop_wait(std::chrono::milliseconds timeout)
    {
        std::unique_lock lock(mutex_);
        if (!readable_.wait_for(lock, timeout, [&] { return count_ > 0 || closed_; }) || count_ == 0) {
            return std::nullopt;
        }
        std::optional<T> out = std::move(ring_[head_ & (N - 1)]);
        ++head_;
        --count_;
        writable_.notify_one();
        return out;
    }

    void close()
    {
        std::lock_guard lock(mutex_);
        closed_ = true;
        readable_.notify_all();
        writable_.notify_all();
    }

    std::size_t size() const
    {
        std::lock_guard lock(mutex_);
        return count_;
    }
    bool closed() const
    {
        std::lock_guard lock(mutex_);
        return closed_;
    }
    uint64_t refused() const
    {
        std::lock_guard lock(mutex_);
        return refused_;
    }
    static constexpr std::size_t capacity() { return N; }

private:
    void push_locked(T&& value)
    {
        ring_[(head_ + count_) & (N - 1)] = std::move(value);
        ++count_;
        readable_.notify_one();
    }

    mutable std::mutex mutex_;
    std::condition_variable readable_;
    std::condition_variable writable_;
    std::array<T, N> ring_ {};
    std::size_t head_ = 0;
    std::size_t count_ = 0;
    bool closed_ = false;
    uint64_t refused_ = 0;
};

} // namespace ocellus
