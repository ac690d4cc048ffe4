#pragma once
// Simulated GPIO lines for host tests and the `sim` backend: chips with named lines, requested by name
// or by chip and offset exactly as the libgpiod backend does (so unknown names and chips fail the same
// way), outputs that remember their physical level, and inputs driven by a script of physical edges,
// bounce sequences included, or by inject() from another thread.
//
// Time: by default virtual. wait() never sleeps; it advances the virtual clock to the next scripted edge
// or debounce deadline (or by the timeout), so a test runs in microseconds and gives the same events
// every run. With real_time, script times count from open and wait() sleeps on the clock.

#include "gpio/lines_base.h"

#include <atomic>
#include <functional>
#include <memory>
#include <mutex>
#include <string>
#include <vector>

namespace ocellus {

struct SimChip {
    std::string name; // "gpiochip0"
    std::string label; // what the libgpiod backend would also accept, e.g. "9061000.pl061"
    std::vector<std::string> line_names; // one per offset; "" for unnamed lines
};

struct SimInput {
    int64_t t_ns = 0; // virtual time (or since open with real_time)
    std::string line; // LineConfig::name of an input
    bool physical_level = false; // pin level after the edge
};

struct SimGpioOptions {
    // Chips of the simulated board. Empty: one chip per chip named in the GpioOptions, 32 lines each,
    // named after the lines configured by name (in order) and unnamed otherwise.
    std::vector<SimChip> chips;
    bool real_time = false;
    // Called with every physical output level the lines drive, including the safe levels on close and
    // destruction. Lets a test watch the pins after the lines object is gone.
    std::function<void(const std::string& name, bool physical_level, int64_t t_ns)> on_output;
};

class SimGpioLines final : public DebouncedLines {
public:
    SimGpioLines(const SimGpioOptions& sim, std::vector<SimChip> chips);
    ~SimGpioLines() override;
    SimGpioLines(const SimGpioLines&) = delete;
    SimGpioLines& operator=(const SimGpioLines&) = delete;

    // Requests the lines: Closed -> Configured. Outputs start at their safe level; inputs at their idle
    // physical level (inactive).
    int open(const GpioOptions& options);

    int wait(GpioEvent& out, int timeout_ms) override;
    int fd() const override;
    void close() override;

    // Replaces the script of input edges; sorted by time here. -ENOENT naming the line when a name is
    // not a configured input.
    int script(const std::vector<SimInput>& edges);
    // An edge now (the current virtual time, or the clock with real_time). Thread-safe.
    int inject(std::string_view line, bool physical_level);

    int64_t now_ns() const;
    // The physical level of a line's pin (outputs: as driven; inputs: as scripted so far).
    bool physical_level(int index) const;
    // Makes the next pin writes fail with -EIO (tests of the error counters).
    void fail_writes(bool fail) { fail_writes_ = fail; }

private:
    struct Pending {
        int64_t t_ns;
        int index;
        bool level;
    };

    int write_pin(int index, bool physical_level) override;
    int read_pin(int index, bool& physical_level) override;
    int drain_due(int64_t now_ns);
    void set_pin(int index, bool level);

    SimGpioOptions sim_;
    std::vector<SimChip> chips_;
    std::vector<bool> pins_; // physical level per configured line
    std::vector<Pending> script_edges_;
    size_t script_next_ = 0;
    std::atomic<int64_t> virtual_now_ns_ {0}; // read by inject() from other threads
    int64_t start_ns_ = 0;
    int event_fd_ = -1;
    bool fail_writes_ = false;

    mutable std::mutex inject_mutex_;
    std::vector<Pending> injected_; // guarded by inject_mutex_
    std::atomic<bool> have_injected_ {false};
};

// Makes and opens simulated lines. 0, or a negative errno with *why naming the line, chip or option.
int open_sim_gpio(
    const GpioOptions& options, const SimGpioOptions& sim, std::unique_ptr<SimGpioLines>& out, std::string* why);

} // namespace ocellus
