#pragma once
// The CAN bus interface (ArduPilot's AP_HAL CANIface without its global hal): frames, filters,
// counters and a bus that sends and receives without blocking and offers a poll()-able descriptor.
// Implementations: SocketCanBus (a Linux raw CAN socket on a named interface, socketcan_bus.h) and
// VirtualCanBus (an in-process bus with the kernel's loopback semantics, virtual_can.h).
//
// Error convention (drivers room): 0 on success or a negative errno, as SocketCAN itself; the reason
// of the last failure is kept in last_error(). Nothing here exits the process.
//
// Clocks: CanFrame::t_ns is the receive time in CLOCK_REALTIME nanoseconds (what SO_TIMESTAMP and
// candump -l logs carry); transmit deadlines are CLOCK_MONOTONIC nanoseconds (monotonic_ns()).

#include <array>
#include <cstddef>
#include <cstdint>
#include <string>
#include <string_view>

namespace ocellus::can {

inline constexpr uint32_t kSffMask = 0x000007FFu; // 11-bit identifier
inline constexpr uint32_t kEffMask = 0x1FFFFFFFu; // 29-bit identifier
inline constexpr uint32_t kErrClassMask = 0x1FFFFFFFu; // error class bits of an error frame
// Flag bits in the kernel's can_id, used in filters and in candump's error-frame identifiers.
inline constexpr uint32_t kEffFlag = 0x80000000u;
inline constexpr uint32_t kRtrFlag = 0x40000000u;
inline constexpr uint32_t kErrFlag = 0x20000000u;
inline constexpr std::size_t kClassicMaxLen = 8;
inline constexpr std::size_t kFdMaxLen = 64;

struct CanFrame {
    uint32_t id = 0; // 11 or 29 bits; for an error frame the error class bits (CAN_ERR_*)
    bool extended = false; // 29-bit identifier
    bool rtr = false; // remote transmission request (classic only)
    bool error = false; // error frame reported by the controller (never sent)
    bool fd = false; // CAN FD frame
    bool brs = false; // FD: bit-rate switch
    bool esi = false; // FD: error state indicator
    uint8_t len = 0; // payload bytes: 0..8 classic, one of 0..8,12,16,20,24,32,48,64 for FD
    std::array<uint8_t, kFdMaxLen> data {};
    int64_t t_ns = 0; // receive time, CLOCK_REALTIME

    // The kernel's can_id: identifier plus EFF/RTR/ERR flags.
    uint32_t raw_id() const;
    bool operator==(const CanFrame& other) const; // ignores t_ns and bytes past len
};

// A classic frame with a standard identifier, the common case of CANopen.
CanFrame make_frame(uint32_t id, std::initializer_list<uint8_t> bytes);

// Checks a frame to be sent: identifier range, length (FD lengths), RTR only in classic frames.
// Returns 0 or -EINVAL with the reason in *why.
int check_frame(const CanFrame& frame, std::string* why);

// The FD length at or above `len` (9 -> 12, 33 -> 48); 64 for anything above 48.
uint8_t fd_round_len(std::size_t len);

// A receive filter with the kernel's semantics (struct can_filter): a frame passes when
// (raw_id & mask) == (id & mask), or when it does not and `invert` is set. id and mask carry the
// EFF/RTR flag bits where they matter (a mask without kEffFlag matches both identifier kinds).
struct CanFilter {
    uint32_t id = 0;
    uint32_t mask = 0;
    bool invert = false;

    bool matches(const CanFrame& frame) const;
};

// candump's filter syntax: "<id>:<mask>" (match), "<id>~<mask>" (inverted), hexadecimal; an
// identifier of more than 3 digits or above 0x7FF is extended. The identifier kind always takes part
// (kEffFlag in the mask): a standard filter never matches extended frames. Returns false with the
// reason in *why on bad text.
bool parse_filter(std::string_view text, CanFilter* out, std::string* why);

// What the controller reports through error frames (see error_frame.h).
enum class BusState : uint8_t { Active, Warning, Passive, BusOff };
const char* to_string(BusState state);

struct CanCounters {
    uint64_t tx_frames = 0; // frames handed to the controller
    uint64_t rx_frames = 0; // data frames received (error frames not included)
    uint64_t tx_expired = 0; // queued frames dropped because their deadline passed
    uint64_t tx_overflow = 0; // frames refused because the transmit queue was full
    uint64_t tx_errors = 0; // write failures other than "try again"
    uint64_t rx_drops = 0; // frames the kernel dropped for a full socket buffer (SO_RXQ_OVFL)
    uint64_t rx_errors = 0; // read failures and malformed frames
    uint64_t error_frames = 0; // error frames received
    uint64_t bus_off = 0; // entries into bus-off
    uint64_t error_passive = 0; // entries into error-passive
    uint64_t error_warning = 0; // entries into error-warning
    uint64_t restarts = 0; // controller restarts after bus-off
    uint64_t ack_errors = 0; // transmissions nobody acknowledged
    uint64_t controller_problems = 0; // controller status reports (overflow, warning, passive, ...)
    uint64_t protocol_errors = 0; // bit, stuff, form and CRC errors
    uint64_t lost_arbitration = 0;
    uint64_t bus_errors = 0; // bus-error reports
    uint64_t transceiver_errors = 0;
    uint64_t tx_timeouts = 0; // the controller reported a transmit timeout
};

// How a queued frame competes for the wire. Lower priority values go first; frames of equal
// priority go in the order they were queued. A frame whose deadline (CLOCK_MONOTONIC ns, 0 = none)
// passes while it waits is dropped and counted in tx_expired.
struct TxOptions {
    static constexpr uint32_t kPriorityFromId = 0xFFFFFFFFu;
    uint32_t priority = kPriorityFromId; // kPriorityFromId: the identifier, as arbitration would
    int64_t deadline_ns = 0;
};

class CanBus {
public:
    virtual ~CanBus() = default;

    // Queues the frame and transmits as much of the queue as the controller takes, in priority
    // order. 0 when queued or sent; -EINVAL for a bad frame (or an FD frame on a classic bus),
    // -ENOBUFS when the queue is full, -ENETDOWN when the bus is off (the frame stays queued and goes
    // out when the controller restarts, unless its deadline passes first), another -errno on failure.
    virtual int send(const CanFrame& frame, const TxOptions& options = {}) = 0;
    // Transmits what is queued; call it when poll() reports the descriptor writable, or periodically.
    virtual int flush() = 0;
    // Takes one received data frame without blocking: 0 with `out` filled, -EAGAIN when none.
    // Error frames are decoded into the counters here (and handed out only if asked for by options).
    virtual int receive(CanFrame& out) = 0;
    // Waits up to timeout_ms (-1: forever, 0: poll) until a frame can be received.
    // 0 when readable, -ETIMEDOUT, or another -errno.
    virtual int wait(int timeout_ms) = 0;
    // A descriptor that poll() reports readable when receive() has something (for event loops).
    virtual int fd() const = 0;
    virtual std::size_t tx_pending() const = 0;

    virtual BusState bus_state() const = 0;
    virtual CanCounters counters() const = 0;
    virtual bool fd_enabled() const = 0;
    virtual const std::string& name() const = 0;
    virtual const std::string& last_error() const = 0;
};

int64_t monotonic_ns();
int64_t realtime_ns();

// "tx=12 rx=30 tx_expired=0 ... bus_off=1" for reports and the systemd status line.
std::string format_counters(const CanCounters& c);

} // namespace ocellus::can
