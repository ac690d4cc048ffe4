#pragma once
// The GPIO interface: named digital lines of the appliance (projector enable, strobe, status LED, drive
// enable as outputs; e-stop, home and limit switches, a user button as inputs), one Linux implementation
// on libgpiod 1.6 (gpiod_lines.h) and a simulated one with scripted input edges (sim_gpio.h).
//
// Error convention of the drivers room: functions return 0 on success or a negative errno; the reason of
// the last failure is kept in last_error(). Every entry point checks the state (Closed -> Configured,
// Faulted after an I/O error). Levels are logical: `true` is "active" (pressed, enabled); active_low
// lines invert between the logical level and the physical pin.
//
// Outputs are driven to their configured safe level when the lines are requested, on close() and on
// destruction. Inputs deliver debounced edge events with the kernel's CLOCK_MONOTONIC timestamp of the
// first edge that made the change (see debounce.h); wait() blocks with a timeout, fd() is poll-able.

#include <cstdint>
#include <memory>
#include <string>
#include <string_view>
#include <vector>

namespace ocellus {

enum class GpioState : uint8_t { Closed, Configured, Faulted };
const char* to_string(GpioState state);

enum class LineDirection : uint8_t { Input, Output };
enum class LineBias : uint8_t { AsIs, PullUp, PullDown, Disabled };
// Which debounced edges of an input are delivered as events (logical, after active_low).
enum class LineEdges : uint8_t { Both, Rising, Falling };
// Stable: a change is accepted once the pin kept its new level for debounce_ns (rejects short glitches,
// delivers debounce_ns late). Leading: the first edge is accepted at once and later edges within
// debounce_ns are ignored (no added latency, for the e-stop; a glitch longer than nothing is accepted).
enum class DebounceMode : uint8_t { Stable, Leading };

struct LineConfig {
    std::string name; // the appliance's name for the line ("estop", "projector_enable")
    std::string line; // kernel line name, or a decimal offset on the chip
    std::string chip; // chip of this line; empty: GpioOptions::chip
    LineDirection direction = LineDirection::Input;
    bool active_low = false;
    bool safe_level = false; // outputs: logical level on request, close() and destruction
    LineBias bias = LineBias::AsIs;
    LineEdges edges = LineEdges::Both;
    DebounceMode debounce = DebounceMode::Stable;
    int64_t debounce_ns = 0; // inputs; 0: every edge is a change
};

struct GpioOptions {
    std::string chip = "gpiochip0"; // name ("gpiochip0"), device node ("/dev/gpiochip0") or label
    std::string consumer = "ocellus"; // shown by gpioinfo
    std::vector<LineConfig> lines;
};

// Checks names (unique, non-empty), line specs and debounce times. Returns false with a message naming
// the line at fault.
bool valid(const GpioOptions& options, std::string* why);

struct GpioEvent {
    int line = -1; // index into GpioOptions::lines
    bool active = false; // logical level after the edge
    int64_t t_ns = 0; // CLOCK_MONOTONIC time of the edge (kernel timestamp; virtual time in the sim)
};

struct GpioCounters {
    uint64_t edges = 0; // raw edges read from the lines
    uint64_t events = 0; // debounced changes delivered by wait()
    uint64_t filtered = 0; // debounced changes not delivered because of LineConfig::edges
    uint64_t bounces = 0; // raw edges debounced away
    uint64_t overruns = 0; // edges lost: the kernel's queue (two edges of one kind in a row) or ours full
    uint64_t writes = 0; // output writes
    uint64_t errors = 0; // failed reads and writes
};

class GpioLines {
public:
    virtual ~GpioLines() = default;

    virtual GpioState state() const = 0;
    virtual int line_count() const = 0;
    virtual const LineConfig& line(int index) const = 0;
    // Index of the line called `name` (LineConfig::name), or -ENOENT.
    virtual int find(std::string_view name) const = 0;

    // Drives an output to a logical level. -EPERM on an input, -EINVAL on a bad index.
    virtual int set(int index, bool active) = 0;
    // Reads a line: the debounced level of an input, the level read back from an output.
    virtual int get(int index, bool& active) = 0;
    // Waits up to timeout_ms (0: do not wait) for the next debounced input event. 0 with `out` filled,
    // -EAGAIN on timeout, another negative errno on failure.
    virtual int wait(GpioEvent& out, int timeout_ms) = 0;
    // A descriptor that polls readable when wait() may have something to deliver (an edge arrived or a
    // debounce interval ended). Call wait(out, 0) until -EAGAIN after it polls readable. -1 when closed.
    virtual int fd() const = 0;
    // Drives the outputs to their safe levels and releases every line. Idempotent.
    virtual void close() = 0;

    virtual GpioCounters counters() const = 0;
    virtual const std::string& last_error() const = 0;
};

// "edges=4 events=2 ..." for reports and status lines.
std::string format_counters(const GpioCounters& c);

// Opens lines with the named backend: "sim" (simulated lines on a board named after the configuration,
// see sim_gpio.h) or "libgpiod". 0, or a negative errno with *why: -EINVAL for an unknown backend,
// -ENOTSUP for libgpiod in a build without it (OCELLUS_WITH_GPIOD=OFF), else the backend's errors.
int open_gpio_lines(
    std::string_view backend, const GpioOptions& options, std::unique_ptr<GpioLines>& out, std::string* why);

// Parses "123" into an offset; -1 when `spec` is not a plain decimal number.
int parse_line_offset(std::string_view spec);

} // namespace ocellus
