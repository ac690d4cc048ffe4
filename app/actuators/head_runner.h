#pragma once
// HeadRunner: who steps HeadDrives, and on which clock.
//
// Stepped (the default): the owner advances the head's own clock with advance_to(), 1 ms at a time, on
// its own thread. A replay on simulated drives runs this way and is deterministic.
//
// Real time (`realtime`): a thread of its own steps the drives every step_ns against CLOCK_MONOTONIC
// (absolute sleeps, so the period does not drift with the work done), polls the switch inputs first,
// and counts late steps. Drives on a real bus need it: the CANopen master must answer SDOs, send SYNC
// and watch heartbeats whether or not a frame arrives. The owner reaches the drives through with(),
// which runs between two steps under the runner's mutex; the calls made there (a move, a read of the
// positions) take microseconds, so a step is never held back by more. stop() quick-stops every drive
// and keeps stepping until the frames are on the wire, then joins.
//
// Threads: configure(), start() and stop() from the owner; with(), advance_to(), now_ns() and
// counters() from any thread while running. drives() is for the owner while nothing runs (stepped, or
// before start()).

#include "actuators/head_drives.h"

#include <atomic>
#include <cstdint>
#include <functional>
#include <mutex>
#include <string>
#include <thread>

namespace ocellus {

struct HeadRunnerOptions {
    HeadDrivesOptions drives;
    bool realtime = false;
    int64_t step_ns = 1'000'000;
    // Read before each step, under the mutex (the home and limit switches from GPIO); may be empty.
    std::function<void(HeadDrives&)> poll_inputs;
    bool valid(std::string* why) const;
};

struct HeadRunnerCounters {
    uint64_t steps = 0;
    uint64_t late_steps = 0; // woke more than one step period after the step's time
    int64_t max_late_ns = 0;
};

class HeadRunner {
public:
    HeadRunner() = default;
    ~HeadRunner();
    HeadRunner(const HeadRunner&) = delete;
    HeadRunner& operator=(const HeadRunner&) = delete;

    // Configures the drives at the runner's clock (0 stepped, CLOCK_MONOTONIC in real time).
    bool configure(const HeadRunnerOptions& options, std::string* why);
    void start();
    void stop();
    bool realtime() const { return options_.realtime; }
    bool running() const { return running_; }

    // The head's clock: stepped, the time of the last step; in real time, CLOCK_MONOTONIC.
    int64_t now_ns() const;
    // Stepped: steps the drives up to t_ns. In real time: sleeps until t_ns (at once for a past time).
    void advance_to(int64_t t_ns);

    // f(HeadDrives&, now_ns) between two steps.
    template <class F>
    decltype(auto) with(F&& f)
    {
        std::lock_guard lock(mutex_);
        return f(drives_, now_locked());
    }
    template <class F>
    decltype(auto) with(F&& f) const
    {
        std::lock_guard lock(mutex_);
        return f(static_cast<const HeadDrives&>(drives_), now_locked());
    }
    std::string status_text() const; // HeadDrives::status_text() between two steps
    HeadDrives& drives() { return drives_; }
    const HeadDrives& drives() const { return drives_; }
    HeadRunnerCounters counters() const;

private:
    void loop();
    void step_locked(int64_t now_ns);
    int64_t now_locked() const;

    HeadRunnerOptions options_;
    HeadDrives drives_;
    mutable std::mutex mutex_;
    int64_t stepped_ns_ = 0; // the stepped clock
    std::thread thread_;
    std::atomic<bool> stop_ {false};
    bool running_ = false;
    HeadRunnerCounters counters_; // under mutex_
};

} // namespace ocellus
