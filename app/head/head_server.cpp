#include "head/head_server.h"

#include "head/kinematics.h"

#include <sys/socket.h>
#include <system_error>

#include <arpa/inet.h>
#include <array>
#include <cerrno>
#include <cmath>
#include <cstdio>
#include <netinet/in.h>
#include <poll.h>
#include <span>
#include <unistd.h>

namespace ocellus {

namespace {
using head::Axis;

constexpr std::size_t kReceiveBytes = head::kMaxRequestBytes + 1; // one more to see a too-long datagram
constexpr int kMaxDatagramsPerPoll = 64;

const char* result_code(head::CommandResult r)
{
    switch (r) {
    case head::CommandResult::Ok: return "ok";
    case head::CommandResult::NotPresent: return "no-joint";
    case head::CommandResult::NotHomed: return "not-homed";
    case head::CommandResult::OutOfRange: return "out-of-range";
    case head::CommandResult::Faulted: return "faulted";
    case head::CommandResult::Invalid: return "invalid";
    }
    return "?";
}

std::string refused(uint32_t seq, head::CommandResult r, const char* what)
{
    return head::format_error(seq, result_code(r), std::string(what) + ": " + head::to_string(r));
}

std::string status(const head::Request& r, HeadDrives& drives)
{
    std::string s = "homed=" + std::string(drives.homed() ? "1" : "0") + " tripped=" + (drives.tripped() ? "1" : "0");
    char item[96];
    for (std::size_t i = 0; i < head::kAxisCount; ++i) {
        const Axis a = static_cast<Axis>(i);
        if (!drives.motion().present(a) || (r.has_axis && r.axis != a)) {
            continue;
        }
        const head::AxisController& ax = drives.motion().axis(a);
        std::snprintf(item, sizeof item, " %s=%.4f:%s%s", head::to_string(a), head::to_protocol_units(a, ax.position()),
            head::to_string(ax.mode()), ax.limit_hit() ? ":limit" : "");
        s += item;
    }
    return s;
}
} // namespace

HeadServer::~HeadServer()
{
    close();
}

void HeadServer::close()
{
    if (fd_ >= 0) {
        ::close(fd_);
        fd_ = -1;
    }
}

int HeadServer::open(const std::string& bind_address, int port)
{
    close();
    if (port < 0 || port > 65535) {
        last_error_ = "head.udp_port " + std::to_string(port) + " is not a port number";
        return -EINVAL;
    }
    sockaddr_in addr {};
    addr.sin_family = AF_INET;
    addr.sin_port = htons(static_cast<uint16_t>(port));
    if (inet_pton(AF_INET, bind_address.c_str(), &addr.sin_addr) != 1) {
        last_error_ = "head.bind_address \"" + bind_address + "\" is not an IPv4 address";
        return -EINVAL;
    }
    const int fd = ::socket(AF_INET, SOCK_DGRAM | SOCK_NONBLOCK | SOCK_CLOEXEC, 0);
    if (fd < 0) {
        const int err = errno;
        last_error_ = "socket: " + std::generic_category().message(err);
        return -err;
    }
    if (::bind(fd, reinterpret_cast<const sockaddr*>(&addr), sizeof addr) != 0) {
        const int err = errno;
        last_error_ = "bind " + bind_address + ":" + std::to_string(port) + ": " +
            std::generic_category().message(err); // thread-safe, unlike strerror()
        ::close(fd);
        return -err;
    }
    socklen_t len = sizeof addr;
    ::getsockname(fd, reinterpret_cast<sockaddr*>(&addr), &len);
    port_ = ntohs(addr.sin_port);
    fd_ = fd;
    return 0;
}

int HeadServer::poll(int timeout_ms, const Execute& execute)
{
    if (fd_ < 0) {
        return -EBADF;
    }
    pollfd p {fd_, POLLIN, 0};
    const int ready = ::poll(&p, 1, timeout_ms);
    if (ready < 0) {
        return errno == EINTR ? 0 : -errno;
    }
    int handled = 0;
    std::array<char, kReceiveBytes> buf {};
    while (handled < kMaxDatagramsPerPoll) {
        sockaddr_storage from {};
        socklen_t from_len = sizeof from;
        const ssize_t n =
            ::recvfrom(fd_, buf.data(), buf.size(), MSG_TRUNC, reinterpret_cast<sockaddr*>(&from), &from_len);
        if (n < 0) {
            if (errno == EAGAIN || errno == EWOULDBLOCK || errno == EINTR) {
                break;
            }
            return -errno;
        }
        ++handled;
        ++counters_.datagrams;
        std::size_t size = static_cast<std::size_t>(n);
        if (size > buf.size()) {
            ++counters_.truncated;
            size = buf.size(); // the parser sees more than kMaxRequestBytes and rejects it as too long
        }
        head::Request req;
        const head::ParseResult pr = head::parse_request(std::string_view(buf.data(), size), &req);
        std::string reply;
        if (!pr.ok()) {
            ++counters_.malformed;
            reply = head::format_error(pr);
        } else {
            reply = execute(req);
            if (reply.find(" ERR ") != std::string::npos) {
                ++counters_.refused;
            }
        }
        reply += '\n';
        if (::sendto(fd_, reply.data(), reply.size(), MSG_DONTWAIT, reinterpret_cast<const sockaddr*>(&from),
                from_len) < 0) {
            ++counters_.send_errors;
        } else {
            ++counters_.replies;
        }
    }
    return handled;
}

std::string execute_request(const head::Request& r, HeadDrives& drives, const head::GazeParams& camera, int64_t now_ns)
{
    using head::CommandResult;
    head::HeadMotion& m = drives.motion();
    switch (r.verb) {
    case head::Verb::Home: {
        const CommandResult res = r.has_axis
            ? (m.present(r.axis) ? m.axis(r.axis).home(now_ns) : CommandResult::NotPresent)
            : m.home_all(now_ns);
        return res == CommandResult::Ok ? head::format_ok(r.seq, "homing") : refused(r.seq, res, "HOME");
    }
    case head::Verb::Move: {
        std::array<head::JointTarget, head::kAxisCount> t {};
        for (std::size_t i = 0; i < r.move_count; ++i) {
            t[i] = {r.moves[i].axis, head::to_joint_units(r.moves[i].axis, r.moves[i].value)};
        }
        std::size_t bad = 0;
        const CommandResult res = m.move(std::span(t.data(), r.move_count), now_ns, &bad);
        if (res != CommandResult::Ok) {
            return refused(r.seq, res, head::to_string(r.moves[bad].axis));
        }
        char text[48];
        std::snprintf(text, sizeof text, "duration=%.3f", m.axis(r.moves[0].axis).profile().duration_s());
        return head::format_ok(r.seq, text);
    }
    case head::Verb::MoveVelocity: {
        const Axis a = r.moves[0].axis;
        const CommandResult res = m.move_velocity(a, head::to_joint_units(a, r.moves[0].value), now_ns);
        return res == CommandResult::Ok ? head::format_ok(r.seq) : refused(r.seq, res, head::to_string(a));
    }
    case head::Verb::Stop: m.stop_all(now_ns); return head::format_ok(r.seq);
    case head::Verb::Status:
        if (r.has_axis && !m.present(r.axis)) {
            return refused(r.seq, CommandResult::NotPresent, head::to_string(r.axis));
        }
        return head::format_ok(r.seq, status(r, drives));
    case head::Verb::Gaze: {
        const double pan = m.axis(Axis::NeckPan).position() - std::atan((r.x - camera.cx_px) / camera.fx_px);
        const double tilt = m.axis(Axis::NeckTilt).position() + std::atan((camera.cy_px - r.y) / camera.fy_px);
        const head::JointTarget t[] = {{Axis::NeckPan, pan}, {Axis::NeckTilt, tilt}};
        std::size_t bad = 0;
        const CommandResult res = m.move(t, now_ns, &bad);
        return res == CommandResult::Ok ? head::format_ok(r.seq) : refused(r.seq, res, head::to_string(t[bad].axis));
    }
    case head::Verb::Fixate: {
        head::JointVector q;
        std::string why;
        if (!head::fixate(m.model().geometry, drives.positions(), {r.x, r.y, r.z}, &q, &why)) {
            return head::format_error(r.seq, "unreachable", why);
        }
        std::array<head::JointTarget, 4> t {};
        std::size_t n = 0;
        for (Axis a : {Axis::NeckPan, Axis::NeckTilt, Axis::LeftPan, Axis::RightPan}) {
            if (m.present(a)) {
                t[n++] = {a, q[head::index(a)]};
            }
        }
        std::size_t bad = 0;
        const CommandResult res = m.move(std::span(t.data(), n), now_ns, &bad);
        return res == CommandResult::Ok ? head::format_ok(r.seq) : refused(r.seq, res, head::to_string(t[bad].axis));
    }
    case head::Verb::Reset:
        if (drives.reset(now_ns) != 0) {
            return head::format_error(r.seq, "busy", "the stop cause is still present (e-stop pressed?)");
        }
        return head::format_ok(r.seq);
    }
    return head::format_error(r.seq, "internal", "unhandled verb");
}

} // namespace ocellus
