#include "can/socketcan_bus.h"

#include <linux/can.h>
#include <linux/can/raw.h>
#include <sys/ioctl.h>
#include <sys/socket.h>
#include <sys/time.h>
#include <system_error>

#include <cerrno>
#include <cstring>
#include <net/if.h>
#include <poll.h>
#include <unistd.h>

namespace ocellus::can {

SocketCanBus::SocketCanBus(SocketCanOptions options) : options_(std::move(options)), tx_(options_.tx_queue_frames)
{
}

SocketCanBus::~SocketCanBus()
{
    close();
}

int SocketCanBus::fail(int rc, const std::string& what)
{
    last_error_ = options_.interface + ": " + what + ": " + std::error_code(-rc, std::generic_category()).message();
    return rc;
}

int SocketCanBus::open()
{
    if (sock_ >= 0) {
        return 0;
    }
    if (options_.interface.empty() || options_.interface.size() >= IFNAMSIZ) {
        last_error_ = "CAN interface name '" + options_.interface + "' is empty or too long";
        return -EINVAL;
    }
    const int s = socket(PF_CAN, SOCK_RAW | SOCK_NONBLOCK | SOCK_CLOEXEC, CAN_RAW);
    if (s < 0) {
        return fail(-errno, "socket(PF_CAN, SOCK_RAW, CAN_RAW)");
    }
    auto give_up = [&](const std::string& what) {
        const int rc = -errno;
        ::close(s);
        return fail(rc, what);
    };
    ifreq ifr {};
    std::strncpy(ifr.ifr_name, options_.interface.c_str(), IFNAMSIZ - 1);
    if (ioctl(s, SIOCGIFINDEX, &ifr) < 0) {
        return give_up("no such CAN interface");
    }
    const int ifindex = ifr.ifr_ifindex;

    const int on = 1;
    const int loopback = options_.loopback ? 1 : 0;
    const int own = options_.receive_own ? 1 : 0;
    if (setsockopt(s, SOL_CAN_RAW, CAN_RAW_LOOPBACK, &loopback, sizeof loopback) < 0 ||
        setsockopt(s, SOL_CAN_RAW, CAN_RAW_RECV_OWN_MSGS, &own, sizeof own) < 0) {
        return give_up("CAN_RAW_LOOPBACK/RECV_OWN_MSGS");
    }
    if (options_.fd) {
        if (ioctl(s, SIOCGIFMTU, &ifr) < 0) {
            return give_up("SIOCGIFMTU");
        }
        if (ifr.ifr_mtu != CANFD_MTU) {
            ::close(s);
            last_error_ = options_.interface + ": CAN FD asked for but the interface MTU is classic";
            return -EOPNOTSUPP;
        }
        if (setsockopt(s, SOL_CAN_RAW, CAN_RAW_FD_FRAMES, &on, sizeof on) < 0) {
            return give_up("CAN_RAW_FD_FRAMES");
        }
    }
    if (!options_.filters.empty()) {
        std::vector<can_filter> kf(options_.filters.size());
        for (std::size_t i = 0; i < kf.size(); ++i) {
            kf[i].can_id = options_.filters[i].id | (options_.filters[i].invert ? CAN_INV_FILTER : 0);
            kf[i].can_mask = options_.filters[i].mask;
        }
        if (setsockopt(s, SOL_CAN_RAW, CAN_RAW_FILTER, kf.data(),
                static_cast<socklen_t>(kf.size() * sizeof(can_filter))) < 0) {
            return give_up("CAN_RAW_FILTER");
        }
    }
    const can_err_mask_t err_mask = options_.error_mask & CAN_ERR_MASK;
    if (setsockopt(s, SOL_CAN_RAW, CAN_RAW_ERR_FILTER, &err_mask, sizeof err_mask) < 0) {
        return give_up("CAN_RAW_ERR_FILTER");
    }
    if (setsockopt(s, SOL_SOCKET, SO_TIMESTAMP, &on, sizeof on) < 0) {
        return give_up("SO_TIMESTAMP");
    }
    if (setsockopt(s, SOL_SOCKET, SO_RXQ_OVFL, &on, sizeof on) < 0) {
        return give_up("SO_RXQ_OVFL");
    }
    if (options_.receive_buffer_bytes > 0 &&
        setsockopt(s, SOL_SOCKET, SO_RCVBUF, &options_.receive_buffer_bytes, sizeof(int)) < 0) {
        return give_up("SO_RCVBUF");
    }
    sockaddr_can addr {};
    addr.can_family = AF_CAN;
    addr.can_ifindex = ifindex;
    if (bind(s, reinterpret_cast<sockaddr*>(&addr), sizeof addr) < 0) {
        return give_up("bind");
    }
    sock_ = s;
    return 0;
}

void SocketCanBus::close()
{
    if (sock_ >= 0) {
        ::close(sock_);
        sock_ = -1;
    }
}

int SocketCanBus::write_frame(const CanFrame& f)
{
    canfd_frame k {};
    k.can_id = f.raw_id();
    k.len = f.len;
    std::memcpy(k.data, f.data.data(), f.len);
    std::size_t size = CAN_MTU;
    if (f.fd) {
        k.flags = static_cast<uint8_t>((f.brs ? CANFD_BRS : 0) | (f.esi ? CANFD_ESI : 0));
        size = CANFD_MTU;
    }
    const ssize_t n = ::write(sock_, &k, size);
    if (n == static_cast<ssize_t>(size)) {
        return 0;
    }
    return n < 0 ? -errno : -EIO;
}

int SocketCanBus::send(const CanFrame& frame, const TxOptions& options)
{
    if (sock_ < 0) {
        last_error_ = options_.interface + ": not open";
        return -EBADF;
    }
    std::string why;
    if (check_frame(frame, &why) != 0) {
        last_error_ = options_.interface + ": " + why;
        return -EINVAL;
    }
    if (frame.fd && !options_.fd) {
        last_error_ = options_.interface + ": CAN FD frame on a socket without FD";
        return -EINVAL;
    }
    const std::lock_guard<std::mutex> lock(tx_mutex_);
    tx_expired_ += tx_.expire(monotonic_ns());
    if (tx_.push(frame, options) != 0) {
        ++tx_overflow_;
        last_error_ = options_.interface + ": transmit queue full";
        return -ENOBUFS;
    }
    return flush_locked();
}

int SocketCanBus::flush()
{
    if (sock_ < 0) {
        return -EBADF;
    }
    const std::lock_guard<std::mutex> lock(tx_mutex_);
    return flush_locked();
}

int SocketCanBus::flush_locked()
{
    tx_expired_ += tx_.expire(monotonic_ns());
    if (bus_state() == BusState::BusOff) {
        return tx_.empty() ? 0 : -ENETDOWN;
    }
    while (const CanFrame* f = tx_.front()) {
        const int rc = write_frame(*f);
        if (rc == -EAGAIN || rc == -ENOBUFS) {
            return 0; // the kernel queue is full: try again on the next flush
        }
        if (rc == -ENETDOWN) {
            return fail(rc, "interface down; frames stay queued");
        }
        tx_.pop_front();
        if (rc != 0) {
            ++tx_errors_;
            return fail(rc, "write");
        }
        ++tx_frames_;
    }
    return 0;
}

int SocketCanBus::receive(CanFrame& out)
{
    if (sock_ < 0) {
        return -EBADF;
    }
    bool restarted = false;
    int result = -EAGAIN;
    {
        const std::lock_guard<std::mutex> lock(rx_mutex_);
        for (;;) {
            canfd_frame k {};
            iovec iov {&k, sizeof k};
            alignas(cmsghdr) char control[CMSG_SPACE(sizeof(timeval)) + CMSG_SPACE(sizeof(uint32_t))];
            msghdr msg {};
            msg.msg_iov = &iov;
            msg.msg_iovlen = 1;
            msg.msg_control = control;
            msg.msg_controllen = sizeof control;
            const ssize_t n = recvmsg(sock_, &msg, MSG_DONTWAIT);
            if (n < 0) {
                result = errno == EAGAIN || errno == EWOULDBLOCK ? -EAGAIN : -errno;
                if (result != -EAGAIN) {
                    ++rx_errors_;
                }
                break;
            }
            if (n != CAN_MTU && n != CANFD_MTU) {
                ++rx_errors_;
                continue;
            }
            out = CanFrame {};
            for (cmsghdr* c = CMSG_FIRSTHDR(&msg); c != nullptr; c = CMSG_NXTHDR(&msg, c)) {
                if (c->cmsg_level == SOL_SOCKET && c->cmsg_type == SCM_TIMESTAMP) {
                    timeval tv {};
                    std::memcpy(&tv, CMSG_DATA(c), sizeof tv);
                    out.t_ns = static_cast<int64_t>(tv.tv_sec) * 1000000000LL + static_cast<int64_t>(tv.tv_usec) * 1000;
                } else if (c->cmsg_level == SOL_SOCKET && c->cmsg_type == SO_RXQ_OVFL) {
                    std::memcpy(&rx_drops_, CMSG_DATA(c), sizeof rx_drops_);
                }
            }
            if (out.t_ns == 0) {
                out.t_ns = realtime_ns();
            }
            out.fd = n == CANFD_MTU;
            out.error = (k.can_id & CAN_ERR_FLAG) != 0;
            out.extended = !out.error && (k.can_id & CAN_EFF_FLAG) != 0;
            out.rtr = !out.error && (k.can_id & CAN_RTR_FLAG) != 0;
            out.id = out.error ? (k.can_id & CAN_ERR_MASK)
                : out.extended ? (k.can_id & CAN_EFF_MASK)
                               : (k.can_id & CAN_SFF_MASK);
            out.len = std::min<uint8_t>(k.len, out.fd ? CANFD_MAX_DLEN : CAN_MAX_DLEN);
            if (out.fd) {
                out.brs = (k.flags & CANFD_BRS) != 0;
                out.esi = (k.flags & CANFD_ESI) != 0;
            }
            std::memcpy(out.data.data(), k.data, out.len);
            if (out.error) {
                restarted = decode_error_frame(out, errors_).restarted || restarted;
                if (!options_.deliver_error_frames) {
                    continue;
                }
            } else {
                ++rx_frames_;
            }
            result = 0;
            break;
        }
    }
    if (restarted) {
        flush();
    }
    return result;
}

int SocketCanBus::wait(int timeout_ms)
{
    if (sock_ < 0) {
        return -EBADF;
    }
    pollfd p {sock_, POLLIN, 0};
    const int n = poll(&p, 1, timeout_ms);
    if (n < 0) {
        return -errno;
    }
    if (n == 0) {
        return -ETIMEDOUT;
    }
    return (p.revents & (POLLERR | POLLNVAL)) ? -EIO : 0;
}

std::size_t SocketCanBus::tx_pending() const
{
    const std::lock_guard<std::mutex> lock(tx_mutex_);
    return tx_.size();
}

BusState SocketCanBus::bus_state() const
{
    const std::lock_guard<std::mutex> lock(rx_mutex_);
    return errors_.bus;
}

CanCounters SocketCanBus::counters() const
{
    CanCounters c;
    {
        const std::lock_guard<std::mutex> lock(rx_mutex_);
        c = errors_.counters;
        c.rx_frames = rx_frames_;
        c.rx_drops = rx_drops_;
        c.rx_errors = rx_errors_;
    }
    const std::lock_guard<std::mutex> lock(tx_mutex_);
    c.tx_frames = tx_frames_;
    c.tx_expired = tx_expired_;
    c.tx_overflow = tx_overflow_;
    c.tx_errors = tx_errors_;
    return c;
}

} // namespace ocellus::can
