#pragma once
// SlowStage: runs a slow computation (a detector) on its own worker thread, off the frame path.
//
// Live mode: submit() hands the worker a job only when it is idle (otherwise the job is skipped and
//   counted); collect() returns the newest finished result, if any, without waiting. Results depend
//   on thread timing, which is what a live robot wants: the newest answer as soon as it exists.
// Deterministic mode (replay): every submitted job runs, and the result of the job submitted at
//   frame j is returned by collect() at frame j + delay_frames exactly, waiting for it if needed.
//   The worker still runs in parallel, but the frame at which a result takes effect no longer
//   depends on timing, so two replays of one recording give identical results.
// No allocation after start().

#include "core/latency.h"
#include "runtime/queue.h"

#include <array>
#include <atomic>
#include <chrono>
#include <cstdint>
#include <functional>
#include <optional>
#include <thread>

namespace ocellus {

enum class StageMode : uint8_t { Live, Deterministic };

template <typename In, typename Out>
class SlowStage {
public:
    using Function = std::function<Out(const In&)>;

    SlowStage(StageMode mode, int delay_frames, Function fn) :
        mode_(mode), delay_frames_(delay_frames < 0 ? 0 : delay_frames), fn_(std::move(fn))
    {
    }
    ~SlowStage() { stop(); }
    SlowStage(const SlowStage&) = delete;
    SlowStage& operator=(const SlowStage&) = delete;

    void start()
    {
        worker_ = std::thread([this] { run(); });
    }

    void stop()
    {
        jobs_.close();
        results_.close();
        if (worker_.joinable()) {
            worker_.join();
        }
    }

    // Offers the input of frame `frame_index`. Returns false when the job was skipped (live, busy).
    bool submit(int64_t frame_index, In input)
    {
        if (mode_ == StageMode::Live) {
            if (busy_.exchange(true)) {
                ++skipped_;
                return false;
            }
            if (!jobs_.try_push(Job {frame_index, std::move(input)})) {
                busy_.store(false);
                ++skipped_;
                return false;
            }
            return true;
        }
        if (submitted_head_ - submitted_tail_ + (next_due_ ? 1 : 0) >= kInFlight) {
            ++skipped_; // more jobs in flight than the delay can need: the caller submits too often
            return false;
        }
        if (!jobs_.push_wait(Job {frame_index, std::move(input)}, std::chrono::steady_clock::time_point::max())) {
            return false;
        }
        submitted_[submitted_head_++ & (kInFlight - 1)] = frame_index;
        refresh_due();
        return true;
    }

    // The result that takes effect at frame `frame_index`, if any.
    std::optional<Out> collect(int64_t frame_index)
    {
        if (mode_ == StageMode::Live) {
            std::optional<Result> newest;
            while (auto r = results_.pop_wait(std::chrono::milliseconds(0))) {
                newest = std::move(r);
            }
            if (!newest) {
                return std::nullopt;
            }
            return std::move(newest->out);
        }
        if (!next_due_) {
            return std::nullopt;
        }
        if (*next_due_ + delay_frames_ > frame_index) {
            return std::nullopt;
        }
        // Due now: wait for it (the worker always finishes a job it has taken).
        std::optional<Result> r;
        while (!(r = results_.pop_wait(std::chrono::milliseconds(100)))) {
            if (results_.size() == 0 && worker_done_.load()) {
                return std::nullopt;
            }
        }
        next_due_.reset();
        refresh_due();
        return std::move(r->out);
    }

    uint64_t skipped() const { return skipped_; }
    const LatencyRecorder& timing() const { return timing_; } // read after stop()
    int delay_frames() const { return delay_frames_; }

private:
    static constexpr std::size_t kInFlight = 16;

    struct Job {
        int64_t frame_index = 0;
        In input {};
    };
    struct Result {
        int64_t frame_index = 0;
        Out out {};
    };

    void refresh_due()
    {
        if (!next_due_ && submitted_tail_ < submitted_head_) {
            next_due_ = submitted_[submitted_tail_++ & (kInFlight - 1)];
        }
    }

    void run()
    {
        for (;;) {
            std::optional<Job> job = jobs_.pop_wait(std::chrono::milliseconds(100));
            if (!job) {
                if (jobs_.closed()) {
                    break;
                }
                continue;
            }
            const auto t0 = std::chrono::steady_clock::now();
            Result r {job->frame_index, fn_(job->input)};
            job->input = In {}; // release the input (a frame goes back to its pool) before publishing
            timing_.record(ms_since(t0));
            results_.push_wait(std::move(r), std::chrono::steady_clock::time_point::max());
            busy_.store(false);
        }
        worker_done_.store(true);
    }

    const StageMode mode_;
    const int delay_frames_;
    Function fn_;
    Fifo<Job, kInFlight> jobs_;
    Fifo<Result, kInFlight> results_;
    std::thread worker_;
    std::atomic<bool> busy_ {false};
    std::atomic<bool> worker_done_ {false};
    uint64_t skipped_ = 0;
    LatencyRecorder timing_;
    // Deterministic bookkeeping (frame thread only).
    std::array<int64_t, kInFlight> submitted_ {};
    std::size_t submitted_head_ = 0;
    std::size_t submitted_tail_ = 0;
    std::optional<int64_t> next_due_;
};

} // namespace ocellus
