#include "gpio/gpiod_lines.h"

#include "gpio/lines_base.h"

#include <gpiod.hpp>
#include <linux/gpio.h>
#include <sys/epoll.h>
#include <sys/timerfd.h>
#include <system_error>

#include <cerrno>
#include <cstring>
#include <ctime>
#include <fcntl.h>
#include <stdexcept>
#include <unistd.h>

namespace ocellus {

namespace {

constexpr int64_t kNsPerSecond = 1'000'000'000;
constexpr int64_t kNsPerMs = 1'000'000;
constexpr int kEventsPerRead = 16;
constexpr int kEpollBatch = 16;
constexpr uint64_t kTimerTag = ~uint64_t {0};

std::string errno_text(int err)
{
    return std::generic_category().message(err); // thread-safe, unlike strerror()
}

int64_t monotonic_ns()
{
    timespec ts {};
    clock_gettime(CLOCK_MONOTONIC, &ts);
    return static_cast<int64_t>(ts.tv_sec) * kNsPerSecond + ts.tv_nsec;
}

int errno_of(const std::exception& e, int fallback)
{
    if (const auto* sys = dynamic_cast<const std::system_error*>(&e); sys != nullptr && sys->code().value() > 0) {
        return -sys->code().value();
    }
    return fallback;
}

std::bitset<32> bias_flags(LineBias bias)
{
    switch (bias) {
    case LineBias::AsIs: return {};
    case LineBias::PullUp: return gpiod::line_request::FLAG_BIAS_PULL_UP;
    case LineBias::PullDown: return gpiod::line_request::FLAG_BIAS_PULL_DOWN;
    case LineBias::Disabled: return gpiod::line_request::FLAG_BIAS_DISABLE;
    }
    return {};
}

class GpiodLines final : public DebouncedLines {
public:
    GpiodLines() = default;
    ~GpiodLines() override { close(); }
    GpiodLines(const GpiodLines&) = delete;
    GpiodLines& operator=(const GpiodLines&) = delete;

    int open(const GpioOptions& options);
    int wait(GpioEvent& out, int timeout_ms) override;
    int fd() const override { return state_ == GpioState::Closed ? -1 : epoll_fd_; }
    void close() override;

private:
    int write_pin(int index, bool physical_level) override;
    int read_pin(int index, bool& physical_level) override;
    int chip_for(const std::string& name, gpiod::chip& out);
    int arm_timer();
    int read_events(int index);
    void release_all();

    std::vector<std::pair<std::string, gpiod::chip>> chips_;
    std::vector<gpiod::line> handles_;
    std::vector<int> event_fds_;
    int epoll_fd_ = -1;
    int timer_fd_ = -1;
    int64_t armed_ns_ = 0;
};

int GpiodLines::chip_for(const std::string& name, gpiod::chip& out)
{
    for (auto& [chip_name, chip] : chips_) {
        if (chip_name == name) {
            out = chip;
            return 0;
        }
    }
    try {
        gpiod::chip chip(name, gpiod::chip::OPEN_LOOKUP);
        if (!chip) {
            return fail(-ENODEV, "gpio: no GPIO chip '" + name + "'");
        }
        chips_.emplace_back(name, chip);
        out = chip;
        return 0;
    } catch (const std::exception& e) {
        const int err = errno_of(e, -ENODEV);
        if (err == -ENOENT || err == -ENODEV) {
            return fail(-ENODEV, "gpio: no GPIO chip '" + name + "'");
        }
        return fail(err, "gpio: cannot open GPIO chip '" + name + "': " + errno_text(-err));
    }
}

int GpiodLines::open(const GpioOptions& options)
{
    if (int err = adopt(options); err < 0) {
        return err;
    }
    epoll_fd_ = epoll_create1(EPOLL_CLOEXEC);
    timer_fd_ = timerfd_create(CLOCK_MONOTONIC, TFD_NONBLOCK | TFD_CLOEXEC);
    if (epoll_fd_ < 0 || timer_fd_ < 0) {
        const int err = -errno;
        release_all();
        return fail(err, std::string("gpio: epoll/timerfd: ") + errno_text(-err));
    }
    epoll_event timer_event {};
    timer_event.events = EPOLLIN;
    timer_event.data.u64 = kTimerTag;
    epoll_ctl(epoll_fd_, EPOLL_CTL_ADD, timer_fd_, &timer_event);

    handles_.assign(lines_.size(), gpiod::line());
    event_fds_.assign(lines_.size(), -1);
    for (size_t i = 0; i < lines_.size(); ++i) {
        const LineConfig& config = lines_[i].config;
        const std::string& chip_name = config.chip.empty() ? options.chip : config.chip;
        gpiod::chip chip;
        if (int err = chip_for(chip_name, chip); err < 0) {
            last_error_ = "gpio line '" + config.name + "': " + last_error_.substr(6);
            release_all();
            return err;
        }
        gpiod::line line;
        const int offset = parse_line_offset(config.line);
        try {
            if (offset >= 0) {
                if (static_cast<unsigned>(offset) >= chip.num_lines()) {
                    const int lines = static_cast<int>(chip.num_lines());
                    release_all();
                    return fail(-EINVAL,
                        "gpio line '" + config.name + "': offset " + config.line + " out of range on " + chip_name +
                            " (" + std::to_string(lines) + " lines)");
                }
                line = chip.get_line(static_cast<unsigned>(offset));
            } else {
                line = chip.find_line(config.line);
                if (!line) {
                    release_all();
                    return fail(-ENOENT,
                        "gpio line '" + config.name + "': no line named '" + config.line + "' on " + chip_name);
                }
            }
            gpiod::line_request request;
            request.consumer = options.consumer;
            request.flags = bias_flags(config.bias);
            if (config.direction == LineDirection::Output) {
                request.request_type = gpiod::line_request::DIRECTION_OUTPUT;
                lines_[i].output_physical = physical(config, config.safe_level);
                line.request(request, lines_[i].output_physical ? 1 : 0);
            } else {
                request.request_type = gpiod::line_request::EVENT_BOTH_EDGES;
                line.request(request);
            }
        } catch (const std::exception& e) {
            const int err = errno_of(e, -EIO);
            release_all();
            return fail(err,
                "gpio line '" + config.name + "' (" + chip_name + " " + config.line +
                    "): request failed: " + errno_text(-err));
        }
        handles_[i] = line;
        if (config.direction == LineDirection::Input) {
            int efd = -1;
            bool level = false;
            try {
                efd = line.event_get_fd();
                level = line.get_value() != 0;
            } catch (const std::exception& e) {
                const int err = errno_of(e, -EIO);
                release_all();
                return fail(err, "gpio line '" + config.name + "': " + errno_text(-err));
            }
            fcntl(efd, F_SETFL, fcntl(efd, F_GETFL) | O_NONBLOCK);
            epoll_event ev {};
            ev.events = EPOLLIN;
            ev.data.u64 = i;
            if (epoll_ctl(epoll_fd_, EPOLL_CTL_ADD, efd, &ev) < 0) {
                const int err = -errno;
                release_all();
                return fail(err, "gpio line '" + config.name + "': epoll: " + errno_text(-err));
            }
            event_fds_[i] = efd;
            start_input(static_cast<int>(i), level);
        }
    }
    state_ = GpioState::Configured;
    return 0;
}

void GpiodLines::release_all()
{
    for (gpiod::line& line : handles_) {
        try {
            if (line && line.is_requested()) {
                line.release();
            }
        } catch (const std::exception&) {
            // Releasing closes the fd; nothing more to do on failure.
        }
    }
    handles_.clear();
    event_fds_.clear();
    chips_.clear();
    if (timer_fd_ >= 0) {
        ::close(timer_fd_);
        timer_fd_ = -1;
    }
    if (epoll_fd_ >= 0) {
        ::close(epoll_fd_);
        epoll_fd_ = -1;
    }
}

void GpiodLines::close()
{
    if (state_ == GpioState::Closed) {
        return;
    }
    for (size_t i = 0; i < lines_.size() && i < handles_.size(); ++i) {
        const LineConfig& config = lines_[i].config;
        if (config.direction == LineDirection::Output && handles_[i]) {
            try {
                handles_[i].set_value(physical(config, config.safe_level) ? 1 : 0);
            } catch (const std::exception&) {
                ++counters_.errors;
            }
        }
    }
    release_all();
    state_ = GpioState::Closed;
}

int GpiodLines::write_pin(int index, bool physical_level)
{
    try {
        handles_[static_cast<size_t>(index)].set_value(physical_level ? 1 : 0);
        return 0;
    } catch (const std::exception& e) {
        const int err = errno_of(e, -EIO);
        if (err == -ENODEV || err == -EIO) {
            state_ = GpioState::Faulted;
        }
        return fail(err,
            "gpio: write to line '" + lines_[static_cast<size_t>(index)].config.name + "' failed: " + errno_text(-err));
    }
}

int GpiodLines::read_pin(int index, bool& physical_level)
{
    try {
        physical_level = handles_[static_cast<size_t>(index)].get_value() != 0;
        return 0;
    } catch (const std::exception& e) {
        const int err = errno_of(e, -EIO);
        return fail(err,
            "gpio: read of line '" + lines_[static_cast<size_t>(index)].config.name + "' failed: " + errno_text(-err));
    }
}

int GpiodLines::read_events(int index)
{
    gpioevent_data events[kEventsPerRead];
    for (;;) {
        const ssize_t n = read(event_fds_[static_cast<size_t>(index)], events, sizeof events);
        if (n < 0) {
            if (errno == EAGAIN || errno == EINTR) {
                return 0;
            }
            const int err = -errno;
            ++counters_.errors;
            state_ = GpioState::Faulted;
            return fail(err,
                "gpio: reading events of line '" + lines_[static_cast<size_t>(index)].config.name +
                    "': " + errno_text(-err));
        }
        const size_t count = static_cast<size_t>(n) / sizeof(gpioevent_data);
        for (size_t k = 0; k < count; ++k) {
            const bool level = events[k].id == GPIOEVENT_EVENT_RISING_EDGE;
            feed(index, static_cast<int64_t>(events[k].timestamp), level);
        }
        if (count < static_cast<size_t>(kEventsPerRead)) {
            return 0;
        }
    }
}

int GpiodLines::arm_timer()
{
    const int64_t deadline = next_deadline_ns();
    if (deadline == armed_ns_) {
        return 0;
    }
    itimerspec spec {};
    if (deadline != Debouncer::kNever) {
        // An absolute time in the past fires at once, which is what a passed deadline needs.
        const int64_t at = std::max<int64_t>(deadline, 1);
        spec.it_value.tv_sec = at / kNsPerSecond;
        spec.it_value.tv_nsec = at % kNsPerSecond;
    }
    if (timerfd_settime(timer_fd_, TFD_TIMER_ABSTIME, &spec, nullptr) < 0) {
        return -errno;
    }
    armed_ns_ = deadline;
    return 0;
}

int GpiodLines::wait(GpioEvent& out, int timeout_ms)
{
    if (int err = check_configured("wait"); err < 0) {
        return err;
    }
    if (timeout_ms < 0) {
        return fail(-EINVAL, "gpio: wait: negative timeout");
    }
    const int64_t limit = monotonic_ns() + static_cast<int64_t>(timeout_ms) * kNsPerMs;
    for (;;) {
        settle_all(monotonic_ns());
        if (pop(out)) {
            arm_timer();
            return 0;
        }
        if (int err = arm_timer(); err < 0) {
            return fail(err, std::string("gpio: timerfd: ") + errno_text(-err));
        }
        const int64_t now = monotonic_ns();
        int wait_ms = 0;
        if (now < limit) {
            wait_ms = static_cast<int>((limit - now + kNsPerMs - 1) / kNsPerMs);
        }
        epoll_event ready[kEpollBatch];
        const int n = epoll_wait(epoll_fd_, ready, kEpollBatch, wait_ms);
        if (n < 0) {
            if (errno == EINTR) {
                continue;
            }
            const int err = -errno;
            ++counters_.errors;
            return fail(err, std::string("gpio: epoll_wait: ") + errno_text(-err));
        }
        for (int k = 0; k < n; ++k) {
            if (ready[k].data.u64 == kTimerTag) {
                uint64_t expirations = 0;
                [[maybe_unused]] const ssize_t r = read(timer_fd_, &expirations, sizeof expirations);
                armed_ns_ = 0; // fired: re-arm for whatever comes next
                continue;
            }
            if (int err = read_events(static_cast<int>(ready[k].data.u64)); err < 0) {
                return err;
            }
        }
        if (n == 0 && monotonic_ns() >= limit) {
            settle_all(monotonic_ns());
            if (pop(out)) {
                arm_timer();
                return 0;
            }
            return -EAGAIN;
        }
    }
}

} // namespace

int open_gpiod_lines(const GpioOptions& options, std::unique_ptr<GpioLines>& out, std::string* why)
{
    auto lines = std::make_unique<GpiodLines>();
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
