#include "runtime/notify.h"

#include <cstdlib>

#if OCELLUS_WITH_SYSTEMD
#include <systemd/sd-daemon.h>
#endif

namespace ocellus {

namespace {
constexpr auto kStatusPeriod = std::chrono::seconds(1);
constexpr int kKicksPerInterval = 4;
} // namespace

Notifier::Notifier()
{
#if OCELLUS_WITH_SYSTEMD
    // Read once, before any thread of ours starts.
    enabled_ = std::getenv("NOTIFY_SOCKET") != nullptr; // NOLINT(concurrency-mt-unsafe)
    uint64_t usec = 0;
    if (enabled_ && sd_watchdog_enabled(0, &usec) > 0) {
        watchdog_interval_ = std::chrono::microseconds(usec);
    }
#endif
}

void Notifier::send(const char* text)
{
#if OCELLUS_WITH_SYSTEMD
    if (enabled_) {
        sd_notify(0, text);
    }
#else
    (void)text;
#endif
}

void Notifier::ready()
{
    if (!ready_sent_) {
        ready_sent_ = true;
        send("READY=1");
    }
}

void Notifier::frame_processed(std::chrono::steady_clock::time_point now)
{
    if (watchdog_interval_.count() == 0) {
        return;
    }
    if (now - last_kick_ >= watchdog_interval_ / kKicksPerInterval) {
        last_kick_ = now;
        ++watchdog_kicks_;
        send("WATCHDOG=1");
    }
}

void Notifier::status(const std::string& text, std::chrono::steady_clock::time_point now, bool force)
{
    if (!enabled_ || (!force && now - last_status_ < kStatusPeriod)) {
        return;
    }
    last_status_ = now;
    const std::string line = "STATUS=" + text;
    send(line.c_str());
}

void Notifier::stopping()
{
    send("STOPPING=1");
}

} // namespace ocellus
