#include "gpio/sim_gpio.h"

#include <sys/eventfd.h>
#include <system_error>

#include <algorithm>
#include <cerrno>
#include <cstring>
#include <ctime>
#include <poll.h>
#include <string>
#include <unistd.h>

namespace ocellus {

namespace {

constexpr int kDefaultLinesPerChip = 32;
constexpr int64_t kNsPerMs = 1'000'000;

std::string errno_text(int err)
{
    return std::generic_category().message(err); // thread-safe, unlike strerror()
}

int64_t monotonic_ns()
{
    timespec ts {};
    clock_gettime(CLOCK_MONOTONIC, &ts);
    return static_cast<int64_t>(ts.tv_sec) * 1'000'000'000 + ts.tv_nsec;
}

} // namespace

SimGpioLines::SimGpioLines(const SimGpioOptions& sim, std::vector<SimChip> chips) : sim_(sim), chips_(std::move(chips))
{
    event_fd_ = eventfd(0, EFD_NONBLOCK | EFD_CLOEXEC);
}

SimGpioLines::~SimGpioLines()
{
    close();
    if (event_fd_ >= 0) {
        ::close(event_fd_);
    }
}

int SimGpioLines::open(const GpioOptions& options)
{
    if (state_ != GpioState::Closed) {
        return fail(-EBUSY, std::string("gpio: open while ") + to_string(state_));
    }
    if (event_fd_ < 0) {
        return fail(-EMFILE, "gpio: sim: cannot make an eventfd");
    }
    if (int err = adopt(options); err < 0) {
        return err;
    }
    // Resolve every line on the board, as the kernel would.
    std::vector<std::pair<const SimChip*, int>> taken;
    for (Slot& slot : lines_) {
        const LineConfig& config = slot.config;
        const std::string& chip_name = config.chip.empty() ? options.chip : config.chip;
        const SimChip* chip = nullptr;
        for (const SimChip& c : chips_) {
            if (c.name == chip_name || "/dev/" + c.name == chip_name || (!c.label.empty() && c.label == chip_name)) {
                chip = &c;
            }
        }
        if (chip == nullptr) {
            std::string have;
            for (const SimChip& c : chips_) {
                have += (have.empty() ? "" : ", ") + c.name;
            }
            return fail(-ENODEV,
                std::string("gpio line '")
                    .append(config.name)
                    .append("': no GPIO chip '")
                    .append(chip_name)
                    .append("' (have: ")
                    .append(have)
                    .append(")"));
        }
        int offset = parse_line_offset(config.line);
        const int count = static_cast<int>(chip->line_names.size());
        if (offset >= 0 && offset >= count) {
            return fail(-EINVAL,
                "gpio line '" + config.name + "': offset " + config.line + " out of range on " + chip->name + " (" +
                    std::to_string(count) + " lines)");
        }
        if (offset < 0) {
            const auto it = std::find(chip->line_names.begin(), chip->line_names.end(), config.line);
            if (it == chip->line_names.end()) {
                return fail(
                    -ENOENT, "gpio line '" + config.name + "': no line named '" + config.line + "' on " + chip->name);
            }
            offset = static_cast<int>(it - chip->line_names.begin());
        }
        const std::pair<const SimChip*, int> pin {chip, offset};
        if (std::find(taken.begin(), taken.end(), pin) != taken.end()) {
            return fail(-EBUSY,
                "gpio line '" + config.name + "': " + chip->name + " line " + std::to_string(offset) +
                    " requested twice");
        }
        taken.push_back(pin);
    }
    pins_.assign(lines_.size(), false);
    for (size_t i = 0; i < lines_.size(); ++i) {
        const LineConfig& config = lines_[i].config;
        if (config.direction == LineDirection::Output) {
            lines_[i].output_physical = physical(config, config.safe_level);
            set_pin(static_cast<int>(i), lines_[i].output_physical);
        } else {
            pins_[i] = physical(config, false);
            start_input(static_cast<int>(i), pins_[i]);
        }
    }
    script_edges_.clear();
    script_next_ = 0;
    virtual_now_ns_.store(0);
    start_ns_ = monotonic_ns();
    state_ = GpioState::Configured;
    return 0;
}

void SimGpioLines::set_pin(int index, bool level)
{
    pins_[static_cast<size_t>(index)] = level;
    const LineConfig& config = lines_[static_cast<size_t>(index)].config;
    if (config.direction == LineDirection::Output && sim_.on_output) {
        sim_.on_output(config.name, level, now_ns());
    }
}

void SimGpioLines::close()
{
    if (state_ == GpioState::Closed) {
        return;
    }
    for (size_t i = 0; i < lines_.size(); ++i) {
        const LineConfig& config = lines_[i].config;
        if (config.direction == LineDirection::Output) {
            set_pin(static_cast<int>(i), physical(config, config.safe_level));
        }
    }
    state_ = GpioState::Closed;
}

int SimGpioLines::fd() const
{
    return state_ == GpioState::Closed ? -1 : event_fd_;
}

int64_t SimGpioLines::now_ns() const
{
    return sim_.real_time ? monotonic_ns() - start_ns_ : virtual_now_ns_.load();
}

bool SimGpioLines::physical_level(int index) const
{
    return pins_.at(static_cast<size_t>(index));
}

int SimGpioLines::write_pin(int index, bool physical_level)
{
    if (fail_writes_) {
        return fail(-EIO, "gpio: sim: write to line '" + lines_[static_cast<size_t>(index)].config.name + "' failed");
    }
    set_pin(index, physical_level);
    return 0;
}

int SimGpioLines::read_pin(int index, bool& physical_level)
{
    physical_level = pins_[static_cast<size_t>(index)];
    return 0;
}

int SimGpioLines::script(const std::vector<SimInput>& edges)
{
    if (int err = check_configured("script"); err < 0) {
        return err;
    }
    std::vector<Pending> resolved;
    resolved.reserve(edges.size());
    for (const SimInput& edge : edges) {
        const int index = find(edge.line);
        if (index < 0 || lines_[static_cast<size_t>(index)].config.direction != LineDirection::Input) {
            return fail(-ENOENT, "gpio: sim script: '" + edge.line + "' is not a configured input line");
        }
        resolved.push_back({edge.t_ns, index, edge.physical_level});
    }
    std::stable_sort(
        resolved.begin(), resolved.end(), [](const Pending& a, const Pending& b) { return a.t_ns < b.t_ns; });
    script_edges_ = std::move(resolved);
    script_next_ = 0;
    return 0;
}

int SimGpioLines::inject(std::string_view line, bool physical_level)
{
    // find() reads only the configuration, which does not change while Configured.
    const int index = find(line);
    if (index < 0 || lines_[static_cast<size_t>(index)].config.direction != LineDirection::Input) {
        return -ENOENT;
    }
    {
        std::lock_guard<std::mutex> lock(inject_mutex_);
        injected_.push_back({now_ns(), index, physical_level});
        have_injected_.store(true, std::memory_order_release);
    }
    const uint64_t one = 1;
    if (write(event_fd_, &one, sizeof one) < 0 && errno != EAGAIN) {
        return -errno;
    }
    return 0;
}

int SimGpioLines::drain_due(int64_t now)
{
    int fed = 0;
    if (have_injected_.load(std::memory_order_acquire)) {
        std::lock_guard<std::mutex> lock(inject_mutex_);
        for (const Pending& edge : injected_) {
            pins_[static_cast<size_t>(edge.index)] = edge.level;
            feed(edge.index, edge.t_ns, edge.level);
            ++fed;
        }
        injected_.clear();
        have_injected_.store(false, std::memory_order_release);
        uint64_t count = 0;
        [[maybe_unused]] const ssize_t n = read(event_fd_, &count, sizeof count);
    }
    while (script_next_ < script_edges_.size() && script_edges_[script_next_].t_ns <= now) {
        const Pending& edge = script_edges_[script_next_++];
        pins_[static_cast<size_t>(edge.index)] = edge.level;
        feed(edge.index, edge.t_ns, edge.level);
        ++fed;
    }
    return fed;
}

int SimGpioLines::wait(GpioEvent& out, int timeout_ms)
{
    if (int err = check_configured("wait"); err < 0) {
        return err;
    }
    if (timeout_ms < 0) {
        return fail(-EINVAL, "gpio: wait: negative timeout");
    }
    const int64_t limit = now_ns() + static_cast<int64_t>(timeout_ms) * kNsPerMs;
    for (;;) {
        const int64_t now = now_ns();
        drain_due(now);
        settle_all(now);
        if (pop(out)) {
            return 0;
        }
        int64_t next = next_deadline_ns();
        if (script_next_ < script_edges_.size()) {
            next = std::min(next, script_edges_[script_next_].t_ns);
        }
        if (!sim_.real_time) {
            if (next > limit) {
                virtual_now_ns_.store(std::max(virtual_now_ns_.load(), limit));
                return -EAGAIN;
            }
            virtual_now_ns_.store(std::max(virtual_now_ns_.load(), next));
            continue;
        }
        if (now >= limit) {
            return -EAGAIN;
        }
        const int64_t wake = std::min(next, limit);
        const int64_t wait_ns = wake - now;
        pollfd pfd {event_fd_, POLLIN, 0};
        const int ms = static_cast<int>((wait_ns + kNsPerMs - 1) / kNsPerMs);
        if (poll(&pfd, 1, ms) < 0 && errno != EINTR) {
            ++counters_.errors;
            return fail(-errno, std::string("gpio: sim: poll: ") + errno_text(errno));
        }
    }
}

namespace {

// One chip per chip name in the configuration, 32 lines each; lines configured by name get unclaimed
// offsets in order.
std::vector<SimChip> default_board(const GpioOptions& options)
{
    std::vector<SimChip> chips;
    auto chip_of = [&](const LineConfig& line) -> const std::string& {
        return line.chip.empty() ? options.chip : line.chip;
    };
    auto find_or_add = [&](const std::string& name) -> SimChip& {
        for (SimChip& chip : chips) {
            if (chip.name == name) {
                return chip;
            }
        }
        return chips.emplace_back(SimChip {name, "", std::vector<std::string>(kDefaultLinesPerChip)});
    };
    find_or_add(options.chip);
    for (const LineConfig& line : options.lines) {
        SimChip& chip = find_or_add(chip_of(line));
        if (parse_line_offset(line.line) >= 0) {
            continue;
        }
        auto claimed = [&](size_t offset) {
            if (!chip.line_names[offset].empty()) {
                return true;
            }
            for (const LineConfig& other : options.lines) {
                if (chip_of(other) == chip.name && parse_line_offset(other.line) == static_cast<int>(offset)) {
                    return true;
                }
            }
            return false;
        };
        size_t offset = 0;
        while (offset < chip.line_names.size() && claimed(offset)) {
            ++offset;
        }
        if (offset == chip.line_names.size()) {
            chip.line_names.emplace_back();
        }
        chip.line_names[offset] = line.line;
    }
    return chips;
}

} // namespace

int open_sim_gpio(
    const GpioOptions& options, const SimGpioOptions& sim, std::unique_ptr<SimGpioLines>& out, std::string* why)
{
    std::vector<SimChip> chips = sim.chips;
    if (chips.empty()) {
        chips = default_board(options);
    }
    auto lines = std::make_unique<SimGpioLines>(sim, std::move(chips));
    if (int err = lines->open(options); err < 0) {
        if (why != nullptr) {
            *why = lines->last_error();
        }
        return err;
    }
    out = std::move(lines);
    return 0;
}

} // namespace ocellus
