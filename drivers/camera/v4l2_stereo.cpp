#include "camera/v4l2_stereo.h"

#include <algorithm>
#include <cerrno>
#include <chrono>
#include <poll.h>

namespace ocellus {

namespace {
// While a side is away, poll in short steps so that its reconnect attempts keep their schedule.
constexpr int kReconnectStepMs = 20;
const char* const kSideName[2] = {"left", "right"};
} // namespace

std::unique_ptr<V4l2StereoCamera> V4l2StereoCamera::open(
    const V4l2Options& left, const V4l2Options& right, int64_t max_skew_ns, std::string* why)
{
    if (left.side_by_side || right.side_by_side) {
        *why = "a pair of devices cannot also be split side by side";
        return nullptr;
    }
    std::string reason;
    auto l = V4l2Camera::open(left, &reason);
    if (!l) {
        *why = "left camera: " + reason;
        return nullptr;
    }
    auto r = V4l2Camera::open(right, &reason);
    if (!r) {
        *why = "right camera: " + reason;
        return nullptr;
    }
    const CameraInfo& a = l->info();
    const CameraInfo& b = r->info();
    if (a.width != b.width || a.height != b.height || a.format != b.format) {
        *why = "left delivers " + std::to_string(a.width) + "x" + std::to_string(a.height) + " " +
            std::string(to_string(a.format)) + ", right " + std::to_string(b.width) + "x" + std::to_string(b.height) +
            " " + std::string(to_string(b.format)) + ": a pair needs the same";
        return nullptr;
    }
    return std::unique_ptr<V4l2StereoCamera>(new V4l2StereoCamera(std::move(l), std::move(r), max_skew_ns));
}

V4l2StereoCamera::V4l2StereoCamera(
    std::unique_ptr<V4l2Camera> left, std::unique_ptr<V4l2Camera> right, int64_t max_skew_ns) :
    sides_ {std::move(left), std::move(right)}, pairer_(kPending, max_skew_ns)
{
    info_ = sides_[0]->info();
    info_.name = sides_[0]->info().name + "+" + sides_[1]->info().name;
    info_.cameras = 2;
    info_.rate_hz = std::min(sides_[0]->info().rate_hz, sides_[1]->info().rate_hz);
}

V4l2StereoCamera::~V4l2StereoCamera()
{
    for (auto& side : pending_) {
        for (Capture& c : side) {
            c.reset();
        }
    }
}

DeviceState V4l2StereoCamera::state() const
{
    const DeviceState a = sides_[0]->state();
    const DeviceState b = sides_[1]->state();
    if (a == DeviceState::Faulted || b == DeviceState::Faulted) {
        return DeviceState::Faulted;
    }
    return a == b ? a : DeviceState::Configured;
}

int V4l2StereoCamera::start()
{
    for (int s = 0; s < 2; ++s) {
        if (int rc = sides_[static_cast<size_t>(s)]->start(); rc < 0) {
            error_ = std::string(kSideName[s]) + " camera: " + sides_[static_cast<size_t>(s)]->last_error();
            sides_[0]->stop();
            return rc;
        }
    }
    return 0;
}

void V4l2StereoCamera::stop()
{
    for (auto& side : pending_) {
        for (Capture& c : side) {
            c.reset();
        }
    }
    for (auto& s : sides_) {
        s->stop();
    }
}

void V4l2StereoCamera::release_unpaired()
{
    int side = 0;
    int slot = 0;
    while ((slot = pairer_.pop_unpaired(&side)) >= 0) {
        pending_[static_cast<size_t>(side)][static_cast<size_t>(slot)].reset();
    }
}

// Takes one frame from a side into a free pending slot. 0, -EAGAIN, or the side's error.
int V4l2StereoCamera::take(int side)
{
    auto& slots = pending_[static_cast<size_t>(side)];
    auto free = std::find_if(slots.begin(), slots.end(), [](const Capture& c) { return c.cameras == 0; });
    if (free == slots.end()) {
        return -EAGAIN; // cannot happen: the pairer keeps kPending and drops are released first
    }
    V4l2Camera& camera = *sides_[static_cast<size_t>(side)];
    const int rc = camera.next(*free, 0);
    if (rc == 0) {
        pairer_.push(side, static_cast<int>(free - slots.begin()), free->t_ns);
    } else if (rc != -EAGAIN) {
        error_ = std::string(kSideName[side]) + " camera: " + camera.last_error();
    }
    return rc;
}

int V4l2StereoCamera::next(Capture& out, int timeout_ms)
{
    const int rc = next_pair(out, timeout_ms);
    unpaired_.store(pairer_.unpaired(), std::memory_order_relaxed);
    return rc;
}

int V4l2StereoCamera::next_pair(Capture& out, int timeout_ms)
{
    out.reset();
    const auto deadline = std::chrono::steady_clock::now() + std::chrono::milliseconds(timeout_ms);
    while (true) {
        release_unpaired();
        StereoPairer::Pair pair;
        if (pairer_.pop_pair(&pair)) {
            Capture& l = pending_[0][static_cast<size_t>(pair.left)];
            Capture& r = pending_[1][static_cast<size_t>(pair.right)];
            out.frames[0] = std::move(l.frames[0]);
            out.frames[1] = std::move(r.frames[0]);
            out.cameras = 2;
            out.t_ns = out.frames[0].t_ns();
            out.sequence = captures_++;
            l.reset();
            r.reset();
            return 0;
        }
        const int left_ms = static_cast<int>(
            std::chrono::duration_cast<std::chrono::milliseconds>(deadline - std::chrono::steady_clock::now()).count());
        if (left_ms <= 0) {
            ++timeouts_;
            return -EAGAIN;
        }
        pollfd fds[2];
        int n = 0;
        int side_of[2] = {-1, -1};
        bool away = false;
        for (int s = 0; s < 2; ++s) {
            const int fd = sides_[static_cast<size_t>(s)]->fd();
            if (fd >= 0) {
                fds[n] = {fd, POLLIN, 0};
                side_of[n++] = s;
            } else {
                away = true;
            }
        }
        const int wait_ms = away ? std::min(left_ms, kReconnectStepMs) : left_ms;
        const int ready = ::poll(fds, static_cast<nfds_t>(n), wait_ms);
        if (ready < 0 && errno != EINTR) {
            error_ = "poll failed";
            return -errno;
        }
        for (int i = 0; i < n; ++i) {
            if (fds[i].revents != 0) {
                if (int rc = take(side_of[i]); rc < 0 && rc != -EAGAIN) {
                    return rc;
                }
            }
        }
        for (int s = 0; s < 2 && away; ++s) {
            if (sides_[static_cast<size_t>(s)]->fd() < 0) {
                if (int rc = take(s); rc < 0 && rc != -EAGAIN) {
                    return rc;
                }
            }
        }
    }
}

CameraCounters V4l2StereoCamera::counters() const
{
    const CameraCounters a = sides_[0]->counters();
    const CameraCounters b = sides_[1]->counters();
    CameraCounters c;
    c.captures = captures_.load(std::memory_order_relaxed);
    c.drops = a.drops + b.drops;
    c.timeouts = timeouts_.load(std::memory_order_relaxed);
    c.errors = a.errors + b.errors;
    c.reconnects = a.reconnects + b.reconnects;
    c.reconnect_attempts = a.reconnect_attempts + b.reconnect_attempts;
    c.disconnects = a.disconnects + b.disconnects;
    c.buffer_errors = a.buffer_errors + b.buffer_errors;
    c.clock_fallbacks = a.clock_fallbacks + b.clock_fallbacks;
    c.decode_errors = a.decode_errors + b.decode_errors;
    c.unpaired = unpaired_.load(std::memory_order_relaxed);
    c.dmabuf_exports = a.dmabuf_exports + b.dmabuf_exports;
    return c;
}

} // namespace ocellus
