#include "actuators/head_runner.h"

#include "can/can_bus.h"

#include <algorithm>
#include <cerrno>
#include <ctime>

namespace ocellus {

namespace {
constexpr int64_t kNsPerS = 1'000'000'000;
constexpr int64_t kShutdownSpinNs = 30'000'000; // after the final quick stop, to get it on the wire

void sleep_until(int64_t t_ns)
{
    timespec ts {};
    ts.tv_sec = static_cast<time_t>(t_ns / kNsPerS);
    ts.tv_nsec = static_cast<long>(t_ns % kNsPerS);
    while (clock_nanosleep(CLOCK_MONOTONIC, TIMER_ABSTIME, &ts, nullptr) == EINTR) { }
}
} // namespace

bool HeadRunnerOptions::valid(std::string* why) const
{
    if (step_ns <= 0 || step_ns > drives.sync_period_ns) {
        *why = "the head's step period must be positive and at most the SYNC period";
        return false;
    }
    return drives.valid(why);
}

HeadRunner::~HeadRunner()
{
    stop();
}

bool HeadRunner::configure(const HeadRunnerOptions& options, std::string* why)
{
    if (running_) {
        *why = "the head runner is running";
        return false;
    }
    if (!options.valid(why)) {
        return false;
    }
    options_ = options;
    stepped_ns_ = 0;
    counters_ = {};
    std::lock_guard lock(mutex_);
    return drives_.configure(options.drives, now_locked(), why);
}

int64_t HeadRunner::now_locked() const
{
    return options_.realtime ? can::monotonic_ns() : stepped_ns_;
}

int64_t HeadRunner::now_ns() const
{
    if (options_.realtime) {
        return can::monotonic_ns();
    }
    std::lock_guard lock(mutex_);
    return stepped_ns_;
}

void HeadRunner::step_locked(int64_t now_ns)
{
    if (options_.poll_inputs) {
        options_.poll_inputs(drives_);
    }
    drives_.step(now_ns);
    ++counters_.steps;
}

void HeadRunner::advance_to(int64_t t_ns)
{
    if (options_.realtime) {
        sleep_until(t_ns);
        return;
    }
    std::lock_guard lock(mutex_);
    while (stepped_ns_ < t_ns) {
        stepped_ns_ += options_.step_ns;
        step_locked(stepped_ns_);
    }
}

std::string HeadRunner::status_text() const
{
    std::lock_guard lock(mutex_);
    return drives_.status_text();
}

HeadRunnerCounters HeadRunner::counters() const
{
    std::lock_guard lock(mutex_);
    return counters_;
}

void HeadRunner::start()
{
    if (running_ || !options_.realtime) {
        return;
    }
    stop_.store(false);
    running_ = true;
    thread_ = std::thread([this] { loop(); });
}

void HeadRunner::stop()
{
    if (!running_) {
        return;
    }
    stop_.store(true, std::memory_order_release);
    thread_.join();
    running_ = false;
}

void HeadRunner::loop()
{
    int64_t next = can::monotonic_ns();
    std::unique_lock lock(mutex_, std::defer_lock);
    while (!stop_.load(std::memory_order_acquire)) {
        next += options_.step_ns;
        sleep_until(next);
        const int64_t now = can::monotonic_ns();
        lock.lock();
        const int64_t late = now - next;
        counters_.max_late_ns = std::max(counters_.max_late_ns, late);
        if (late > options_.step_ns) {
            ++counters_.late_steps;
            next = now; // no burst of catch-up steps: the drives see the true time anyway
        }
        step_locked(now);
        lock.unlock();
    }
    // Leave the head stopped: quick stop on every drive, then step the bus until it is on the wire.
    lock.lock();
    drives_.shutdown();
    const int64_t until = can::monotonic_ns() + kShutdownSpinNs;
    for (int64_t t = can::monotonic_ns(); t < until; t = can::monotonic_ns()) {
        drives_.step(t);
        lock.unlock();
        sleep_until(t + options_.step_ns);
        lock.lock();
    }
}

} // namespace ocellus
