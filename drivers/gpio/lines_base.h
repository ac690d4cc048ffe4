#pragma once
// What the GPIO backends share: option checks, state checks, per-line debouncing and the event queue.
// A backend supplies the raw pin access (request, read, write, release) and the waiting.
// Not thread-safe: one thread at a time uses a GpioLines.

#include "gpio/debounce.h"
#include "gpio/gpio.h"

#include <string>
#include <vector>

namespace ocellus {

class DebouncedLines : public GpioLines {
public:
    GpioState state() const override { return state_; }
    int line_count() const override { return static_cast<int>(lines_.size()); }
    const LineConfig& line(int index) const override { return lines_.at(static_cast<size_t>(index)).config; }
    int find(std::string_view name) const override;
    int set(int index, bool active) override;
    int get(int index, bool& active) override;
    GpioCounters counters() const override;
    const std::string& last_error() const override { return last_error_; }

protected:
    static constexpr uint32_t kQueueCapacity = 256;

    struct Slot {
        LineConfig config;
        Debouncer debouncer;
        bool output_physical = false; // last level written to an output
    };

    // Stores the options and makes one slot per line (state stays Closed).
    int adopt(const GpioOptions& options);
    // Starts debouncing input `index` at its current physical level.
    void start_input(int index, bool physical_level);

    static bool physical(const LineConfig& config, bool active) { return active != config.active_low; }
    static bool logical(const LineConfig& config, bool physical_level) { return physical_level != config.active_low; }

    // Feeds one raw edge of input `index` and queues the changes it accepts.
    void feed(int index, int64_t t_ns, bool physical_level);
    // Lets time pass on every input and queues accepted changes.
    void settle_all(int64_t now_ns);
    int64_t next_deadline_ns() const;
    bool pop(GpioEvent& out);
    bool queued() const { return !queue_.empty(); }

    int fail(int err, std::string message);
    int check_configured(const char* what);
    int check_index(int index, const char* what);

    // Raw pin access of the backend (physical levels).
    virtual int write_pin(int index, bool physical_level) = 0;
    virtual int read_pin(int index, bool& physical_level) = 0;

    GpioOptions options_;
    std::vector<Slot> lines_;
    GpioState state_ = GpioState::Closed;
    GpioCounters counters_;
    std::string last_error_;

private:
    void accept(int index, const AcceptedChange& change);

    EventRing<GpioEvent, kQueueCapacity> queue_;
};

} // namespace ocellus
