#pragma once
// systemd service notifications (sd_notify). Does nothing when the process is not started by systemd
// with Type=notify (no NOTIFY_SOCKET). The watchdog is kicked from the frame loop only, and only while
// frames flow, so that a stuck pipeline is caught by WatchdogSec=.

#include <chrono>
#include <cstdint>
#include <string>

namespace ocellus {

class Notifier {
public:
    Notifier();

    void ready();
    // Call once per processed frame; sends WATCHDOG=1 at a quarter of the watchdog interval.
    void frame_processed(std::chrono::steady_clock::time_point now);
    // Sends STATUS=<text> at most once per second unless `force`.
    void status(const std::string& text, std::chrono::steady_clock::time_point now, bool force = false);
    void stopping();

    bool enabled() const { return enabled_; }
    bool watchdog_enabled() const { return watchdog_interval_.count() > 0; }
    uint64_t watchdog_kicks() const { return watchdog_kicks_; }

private:
    void send(const char* text);

    bool enabled_ = false;
    bool ready_sent_ = false;
    std::chrono::microseconds watchdog_interval_ {0};
    std::chrono::steady_clock::time_point last_kick_ {};
    std::chrono::steady_clock::time_point last_status_ {};
    uint64_t watchdog_kicks_ = 0;
};

} // namespace ocellus
