#include "gpio/gpio.h"

#include "common/counter_text.h"
#include "gpio/lines_base.h"
#include "gpio/sim_gpio.h"
#ifdef OCELLUS_HAVE_GPIOD
#include "gpio/gpiod_lines.h"
#endif

#include <cerrno>
#include <charconv>
#include <cstring>
#include <set>

namespace ocellus {

const char* to_string(GpioState state)
{
    switch (state) {
    case GpioState::Closed: return "closed";
    case GpioState::Configured: return "configured";
    case GpioState::Faulted: return "faulted";
    }
    return "?";
}

int parse_line_offset(std::string_view spec)
{
    if (spec.empty() || spec.size() > 6) {
        return -1;
    }
    int offset = -1;
    const auto [end, ec] = std::from_chars(spec.data(), spec.data() + spec.size(), offset);
    if (ec != std::errc() || end != spec.data() + spec.size() || offset < 0) {
        return -1;
    }
    return offset;
}

namespace {

constexpr int64_t kMaxDebounceNs = 1'000'000'000; // a second: longer is a configuration mistake

bool set_why(std::string* why, std::string message)
{
    if (why != nullptr) {
        *why = std::move(message);
    }
    return false;
}

} // namespace

bool valid(const GpioOptions& options, std::string* why)
{
    if (options.chip.empty()) {
        return set_why(why, "gpio: chip is empty");
    }
    std::set<std::string> names;
    for (size_t i = 0; i < options.lines.size(); ++i) {
        const LineConfig& line = options.lines[i];
        const std::string which = "gpio line " + std::to_string(i) + " '" + line.name + "'";
        if (line.name.empty()) {
            return set_why(why, "gpio line " + std::to_string(i) + ": name is empty");
        }
        if (!names.insert(line.name).second) {
            return set_why(why, which + ": name used twice");
        }
        if (line.line.empty()) {
            return set_why(why, which + ": no kernel line name or offset");
        }
        if (line.debounce_ns < 0 || line.debounce_ns > kMaxDebounceNs) {
            return set_why(why,
                which + ": debounce " + std::to_string(line.debounce_ns) + " ns outside 0.." +
                    std::to_string(kMaxDebounceNs));
        }
        if (line.direction == LineDirection::Output && line.debounce_ns != 0) {
            return set_why(why, which + ": an output has no debounce");
        }
    }
    return true;
}

int open_gpio_lines(
    std::string_view backend, const GpioOptions& options, std::unique_ptr<GpioLines>& out, std::string* why)
{
    if (backend == "sim") {
        std::unique_ptr<SimGpioLines> sim;
        const int err = open_sim_gpio(options, {}, sim, why);
        if (err == 0) {
            out = std::move(sim);
        }
        return err;
    }
    if (backend == "libgpiod") {
#ifdef OCELLUS_HAVE_GPIOD
        return open_gpiod_lines(options, out, why);
#else
        set_why(why, "gpio: backend 'libgpiod' is not in this build (built with OCELLUS_WITH_GPIOD=OFF)");
        return -ENOTSUP;
#endif
    }
    set_why(why, "gpio: unknown backend '" + std::string(backend) + "' (want sim or libgpiod)");
    return -EINVAL;
}

// ---- DebouncedLines -----------------------------------------------------------------------------

int DebouncedLines::adopt(const GpioOptions& options)
{
    std::string why;
    if (!valid(options, &why)) {
        return fail(-EINVAL, why);
    }
    options_ = options;
    lines_.clear();
    lines_.resize(options.lines.size());
    for (size_t i = 0; i < options.lines.size(); ++i) {
        lines_[i].config = options.lines[i];
    }
    queue_.clear();
    counters_ = {};
    return 0;
}

void DebouncedLines::start_input(int index, bool physical_level)
{
    Slot& slot = lines_[static_cast<size_t>(index)];
    slot.debouncer.reset(physical_level, slot.config.debounce_ns, slot.config.debounce);
}

int DebouncedLines::find(std::string_view name) const
{
    for (size_t i = 0; i < lines_.size(); ++i) {
        if (lines_[i].config.name == name) {
            return static_cast<int>(i);
        }
    }
    return -ENOENT;
}

int DebouncedLines::fail(int err, std::string message)
{
    last_error_ = std::move(message);
    return err;
}

int DebouncedLines::check_configured(const char* what)
{
    if (state_ != GpioState::Configured) {
        return fail(-EBADFD, std::string("gpio: ") + what + " while " + to_string(state_));
    }
    return 0;
}

int DebouncedLines::check_index(int index, const char* what)
{
    if (index < 0 || index >= line_count()) {
        return fail(-EINVAL,
            std::string("gpio: ") + what + ": no line index " + std::to_string(index) + " (have " +
                std::to_string(line_count()) + ")");
    }
    return 0;
}

int DebouncedLines::set(int index, bool active)
{
    if (int err = check_configured("set"); err < 0) {
        return err;
    }
    if (int err = check_index(index, "set"); err < 0) {
        return err;
    }
    Slot& slot = lines_[static_cast<size_t>(index)];
    if (slot.config.direction != LineDirection::Output) {
        return fail(-EPERM, "gpio: set: line '" + slot.config.name + "' is an input");
    }
    const bool level = physical(slot.config, active);
    if (int err = write_pin(index, level); err < 0) {
        ++counters_.errors;
        return err;
    }
    slot.output_physical = level;
    ++counters_.writes;
    return 0;
}

int DebouncedLines::get(int index, bool& active)
{
    if (int err = check_configured("get"); err < 0) {
        return err;
    }
    if (int err = check_index(index, "get"); err < 0) {
        return err;
    }
    Slot& slot = lines_[static_cast<size_t>(index)];
    if (slot.config.direction == LineDirection::Input) {
        active = logical(slot.config, slot.debouncer.level());
        return 0;
    }
    bool level = false;
    if (int err = read_pin(index, level); err < 0) {
        ++counters_.errors;
        return err;
    }
    active = logical(slot.config, level);
    return 0;
}

GpioCounters DebouncedLines::counters() const
{
    GpioCounters out = counters_;
    out.bounces = 0;
    for (const Slot& slot : lines_) {
        out.bounces += slot.debouncer.bounces();
    }
    return out;
}

void DebouncedLines::accept(int index, const AcceptedChange& change)
{
    const LineConfig& config = lines_[static_cast<size_t>(index)].config;
    const bool active = logical(config, change.level);
    if ((config.edges == LineEdges::Rising && !active) || (config.edges == LineEdges::Falling && active)) {
        ++counters_.filtered;
        return;
    }
    if (!queue_.push(GpioEvent {index, active, change.t_ns})) {
        ++counters_.overruns;
    }
}

void DebouncedLines::feed(int index, int64_t t_ns, bool physical_level)
{
    ++counters_.edges;
    std::array<AcceptedChange, 2> changes;
    bool lost = false;
    const int n = lines_[static_cast<size_t>(index)].debouncer.edge(t_ns, physical_level, changes, &lost);
    for (int i = 0; i < n; ++i) {
        accept(index, changes[static_cast<size_t>(i)]);
    }
    if (lost) {
        ++counters_.overruns;
    }
}

void DebouncedLines::settle_all(int64_t now_ns)
{
    for (size_t i = 0; i < lines_.size(); ++i) {
        if (lines_[i].config.direction != LineDirection::Input) {
            continue;
        }
        AcceptedChange change;
        if (lines_[i].debouncer.settle(now_ns, change)) {
            accept(static_cast<int>(i), change);
        }
    }
}

int64_t DebouncedLines::next_deadline_ns() const
{
    int64_t next = Debouncer::kNever;
    for (const Slot& slot : lines_) {
        if (slot.config.direction == LineDirection::Input) {
            next = std::min(next, slot.debouncer.deadline_ns());
        }
    }
    return next;
}

bool DebouncedLines::pop(GpioEvent& out)
{
    if (!queue_.pop(out)) {
        return false;
    }
    ++counters_.events;
    return true;
}

std::string format_counters(const GpioCounters& c)
{
    return format_counter_fields({{"edges", c.edges}, {"events", c.events}, {"filtered", c.filtered},
        {"bounces", c.bounces}, {"overruns", c.overruns}, {"writes", c.writes}, {"errors", c.errors}});
}

} // namespace ocellus
