#include "can/can_bus.h"

#include "common/counter_text.h"

#include <cerrno>
#include <charconv>
#include <cstring>
#include <ctime>

namespace ocellus::can {

uint32_t CanFrame::raw_id() const
{
    if (error) {
        return kErrFlag | (id & kErrClassMask);
    }
    uint32_t raw = extended ? (id & kEffMask) | kEffFlag : (id & kSffMask);
    if (rtr) {
        raw |= kRtrFlag;
    }
    return raw;
}

bool CanFrame::operator==(const CanFrame& o) const
{
    return id == o.id && extended == o.extended && rtr == o.rtr && error == o.error && fd == o.fd && brs == o.brs &&
        esi == o.esi && len == o.len && std::memcmp(data.data(), o.data.data(), len) == 0;
}

CanFrame make_frame(uint32_t id, std::initializer_list<uint8_t> bytes)
{
    CanFrame f;
    f.id = id;
    for (const uint8_t b : bytes) {
        if (f.len < kClassicMaxLen) {
            f.data[f.len++] = b;
        }
    }
    return f;
}

uint8_t fd_round_len(std::size_t len)
{
    static constexpr uint8_t kFdLens[] = {12, 16, 20, 24, 32, 48, 64};
    if (len <= kClassicMaxLen) {
        return static_cast<uint8_t>(len);
    }
    for (const uint8_t l : kFdLens) {
        if (len <= l) {
            return l;
        }
    }
    return 64;
}

int check_frame(const CanFrame& f, std::string* why)
{
    auto fail = [&](const char* reason) {
        if (why) {
            *why = reason;
        }
        return -EINVAL;
    };
    if (f.error) {
        return fail("error frames are reported by the controller and cannot be sent");
    }
    if (f.extended ? f.id > kEffMask : f.id > kSffMask) {
        return fail(f.extended ? "extended identifier above 0x1FFFFFFF" : "standard identifier above 0x7FF");
    }
    if (f.fd) {
        if (f.rtr) {
            return fail("CAN FD has no remote frames");
        }
        if (f.len > kFdMaxLen || fd_round_len(f.len) != f.len) {
            return fail("CAN FD length must be 0..8, 12, 16, 20, 24, 32, 48 or 64");
        }
    } else {
        if (f.len > kClassicMaxLen) {
            return fail("classic CAN length above 8");
        }
        if (f.brs || f.esi) {
            return fail("BRS/ESI flags on a classic frame");
        }
    }
    return 0;
}

bool CanFilter::matches(const CanFrame& frame) const
{
    const bool hit = (frame.raw_id() & mask) == (id & mask);
    return invert ? !hit : hit;
}

bool parse_filter(std::string_view text, CanFilter* out, std::string* why)
{
    auto fail = [&](const std::string& reason) {
        if (why) {
            *why = "CAN filter '" + std::string(text) + "': " + reason;
        }
        return false;
    };
    const std::size_t sep = text.find_first_of(":~");
    if (sep == std::string_view::npos) {
        return fail("expected <id>:<mask> or <id>~<mask> in hexadecimal");
    }
    const std::string_view id_text = text.substr(0, sep);
    const std::string_view mask_text = text.substr(sep + 1);
    uint32_t id = 0;
    uint32_t mask = 0;
    auto hex = [](std::string_view s, uint32_t* v) {
        if (s.empty() || s.size() > 8) {
            return false;
        }
        const auto r = std::from_chars(s.data(), s.data() + s.size(), *v, 16);
        return r.ec == std::errc() && r.ptr == s.data() + s.size();
    };
    if (!hex(id_text, &id)) {
        return fail("identifier is not 1 to 8 hexadecimal digits");
    }
    if (!hex(mask_text, &mask)) {
        return fail("mask is not 1 to 8 hexadecimal digits");
    }
    const bool extended = id_text.size() > 3 || id > kSffMask;
    if (extended && id > kEffMask) {
        return fail("identifier above 0x1FFFFFFF");
    }
    CanFilter f;
    f.id = extended ? (id | kEffFlag) : id;
    // The identifier kind always takes part: a standard filter matches standard frames only, an
    // extended one extended frames only (data and remote frames alike).
    f.mask = (mask & (extended ? kEffMask : kSffMask)) | kEffFlag;
    f.invert = text[sep] == '~';
    *out = f;
    return true;
}

const char* to_string(BusState state)
{
    switch (state) {
    case BusState::Active: return "error-active";
    case BusState::Warning: return "error-warning";
    case BusState::Passive: return "error-passive";
    case BusState::BusOff: return "bus-off";
    }
    return "?";
}

static int64_t clock_ns(clockid_t clock)
{
    timespec ts {};
    clock_gettime(clock, &ts);
    return static_cast<int64_t>(ts.tv_sec) * 1000000000LL + ts.tv_nsec;
}

int64_t monotonic_ns()
{
    return clock_ns(CLOCK_MONOTONIC);
}
int64_t realtime_ns()
{
    return clock_ns(CLOCK_REALTIME);
}

std::string format_counters(const CanCounters& c)
{
    return format_counter_fields({{"tx", c.tx_frames}, {"rx", c.rx_frames}, {"tx_expired", c.tx_expired},
        {"tx_overflow", c.tx_overflow}, {"tx_errors", c.tx_errors}, {"rx_drops", c.rx_drops},
        {"rx_errors", c.rx_errors}, {"error_frames", c.error_frames}, {"bus_off", c.bus_off},
        {"error_passive", c.error_passive}, {"error_warning", c.error_warning}, {"restarts", c.restarts},
        {"ack_errors", c.ack_errors}, {"controller_problems", c.controller_problems},
        {"protocol_errors", c.protocol_errors}, {"lost_arbitration", c.lost_arbitration},
        {"bus_errors", c.bus_errors}, {"tx_timeouts", c.tx_timeouts}});
}

} // namespace ocellus::can
