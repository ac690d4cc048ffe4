#pragma once
// The ASCII command protocol of the head, after the three levels of Batista et al. section 2.3: the
// exchange manager moves UDP datagrams (app/head/head_server.h), the interpreter (this file, pure)
// turns a datagram into a Request and a result into a reply, and the execute level (app/head) applies
// it to the axes. One request per datagram:
//
//   <seq> HOME [<axis>]                   home every joint, or one
//   <seq> MOVE <axis> <value> [<axis> <value> ...]   one synchronised move (deg, mm, or 0..1 for lens)
//   <seq> MOVEV <axis> <velocity>         velocity move (deg/s, mm/s, 1/s); 0 stops it
//   <seq> STOP                            decelerate every joint and hold
//   <seq> STATUS [<axis>]                 positions and modes
//   <seq> GAZE <u> <v>                    saccade so that pixel (u, v) of the left camera is centred
//   <seq> FIXATE <x> <y> <z>              verge both cameras on a point of the base frame, metres
//   <seq> RESET                           clear axis faults (after an e-stop is released)
//
// seq is a decimal 0..4294967295 chosen by the client and echoed in the reply: "<seq> OK[ <text>]" or
// "<seq> ERR <code> <text>", with "-" for the seq of a request whose seq could not be read. Verbs are
// upper case, joint names lower case (head_model.h), fields separated by spaces or tabs, an optional
// trailing newline. A datagram longer than kMaxRequestBytes, with bytes outside printable ASCII, an
// unknown verb or joint, a wrong field count, a non-finite or unreadable number, or a joint given twice
// is rejected with the code naming the problem. The parser allocates nothing.

#include "head/head_model.h"

#include <array>
#include <cstddef>
#include <cstdint>
#include <string>
#include <string_view>

namespace ocellus::head {

inline constexpr std::size_t kMaxRequestBytes = 512;

enum class Verb : uint8_t { Home, Move, MoveVelocity, Stop, Status, Gaze, Fixate, Reset };
const char* to_string(Verb v);

enum class ProtocolError : uint8_t {
    None,
    Empty,
    TooLong,
    BadCharacter,
    BadSequence,
    UnknownVerb,
    UnknownAxis,
    BadNumber,
    FieldCount,
    DuplicateAxis,
};
const char* to_string(ProtocolError e); // short code, e.g. "unknown-verb"

struct AxisValue {
    Axis axis = Axis::NeckPan;
    double value = 0.0; // in the protocol's units (deg, mm, 0..1)
};

struct Request {
    uint32_t seq = 0;
    Verb verb = Verb::Status;
    bool has_axis = false; // HOME / STATUS with a joint
    Axis axis = Axis::NeckPan;
    std::array<AxisValue, kAxisCount> moves {}; // MOVE pairs, MOVEV's one
    std::size_t move_count = 0;
    double x = 0.0, y = 0.0, z = 0.0; // GAZE (u, v) px, FIXATE (x, y, z) m
};

struct ParseResult {
    ProtocolError error = ProtocolError::None;
    bool has_seq = false; // the seq was read (even when the rest is wrong)
    uint32_t seq = 0;
    const char* detail = ""; // static text naming the field at fault
    bool ok() const { return error == ProtocolError::None; }
};

ParseResult parse_request(std::string_view datagram, Request* out);

// Conversion of protocol units to joint units (rad, m, 0..1) and back.
double to_joint_units(Axis axis, double protocol_value);
double to_protocol_units(Axis axis, double joint_value);

// The request as a datagram in canonical form (single spaces, shortest round-trip numbers, no newline):
// parse_request(format_request(r)) gives r back. For clients and the fuzz target.
std::string format_request(const Request& r);

// Replies. Never longer than kMaxReplyBytes (text is cut).
inline constexpr std::size_t kMaxReplyBytes = 1400;
std::string format_ok(uint32_t seq, std::string_view text = {});
std::string format_error(const ParseResult& r); // "<seq or -> ERR <code> <detail>"
std::string format_error(uint32_t seq, std::string_view code, std::string_view text);

} // namespace ocellus::head
