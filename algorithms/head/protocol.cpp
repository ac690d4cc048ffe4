#include "head/protocol.h"

#include <charconv>
#include <cmath>
#include <numbers>

namespace ocellus::head {

namespace {

constexpr double kDeg = std::numbers::pi / 180.0;
constexpr double kMm = 1e-3;
constexpr std::size_t kMaxFields = 2 * kAxisCount + 2;

struct Fields {
    std::array<std::string_view, kMaxFields> f {};
    std::size_t n = 0;
    bool overflow = false;
};

bool is_space(char c)
{
    return c == ' ' || c == '\t';
}

Fields split(std::string_view s)
{
    Fields out;
    std::size_t i = 0;
    while (i < s.size()) {
        while (i < s.size() && is_space(s[i])) {
            ++i;
        }
        if (i == s.size()) {
            break;
        }
        std::size_t j = i;
        while (j < s.size() && !is_space(s[j])) {
            ++j;
        }
        if (out.n == kMaxFields) {
            out.overflow = true;
            break;
        }
        out.f[out.n++] = s.substr(i, j - i);
        i = j;
    }
    return out;
}

bool number(std::string_view s, double* out)
{
    if (s.empty() || s.front() == '+') {
        return false;
    }
    const auto [end, ec] = std::from_chars(s.data(), s.data() + s.size(), *out);
    return ec == std::errc() && end == s.data() + s.size() && std::isfinite(*out);
}

ParseResult fail(ParseResult r, ProtocolError e, const char* detail)
{
    r.error = e;
    r.detail = detail;
    return r;
}

struct VerbName {
    std::string_view name;
    Verb verb;
};
constexpr std::array<VerbName, 8> kVerbs = {
    {{"HOME", Verb::Home}, {"MOVE", Verb::Move}, {"MOVEV", Verb::MoveVelocity}, {"STOP", Verb::Stop},
        {"STATUS", Verb::Status}, {"GAZE", Verb::Gaze}, {"FIXATE", Verb::Fixate}, {"RESET", Verb::Reset}}};

double unit(Axis axis)
{
    switch (kind(axis)) {
    case AxisKind::Rotary: return kDeg;
    case AxisKind::Linear: return kMm;
    case AxisKind::Lens: break;
    }
    return 1.0;
}

} // namespace

const char* to_string(Verb v)
{
    for (const VerbName& n : kVerbs) {
        if (n.verb == v) {
            return n.name.data();
        }
    }
    return "?";
}

const char* to_string(ProtocolError e)
{
    switch (e) {
    case ProtocolError::None: return "none";
    case ProtocolError::Empty: return "empty";
    case ProtocolError::TooLong: return "too-long";
    case ProtocolError::BadCharacter: return "bad-character";
    case ProtocolError::BadSequence: return "bad-seq";
    case ProtocolError::UnknownVerb: return "unknown-verb";
    case ProtocolError::UnknownAxis: return "unknown-axis";
    case ProtocolError::BadNumber: return "bad-number";
    case ProtocolError::FieldCount: return "field-count";
    case ProtocolError::DuplicateAxis: return "duplicate-axis";
    }
    return "?";
}

double to_joint_units(Axis axis, double v)
{
    return v * unit(axis);
}

double to_protocol_units(Axis axis, double v)
{
    return v / unit(axis);
}

ParseResult parse_request(std::string_view d, Request* out)
{
    ParseResult r;
    if (d.size() > kMaxRequestBytes) {
        return fail(r, ProtocolError::TooLong, "the datagram is longer than 512 bytes");
    }
    if (!d.empty() && d.back() == '\n') {
        d.remove_suffix(1);
        if (!d.empty() && d.back() == '\r') {
            d.remove_suffix(1);
        }
    }
    for (char c : d) {
        if (!(c == '\t' || (c >= 0x20 && c < 0x7f))) {
            return fail(r, ProtocolError::BadCharacter, "only printable ASCII, spaces and tabs are allowed");
        }
    }
    const Fields f = split(d);
    if (f.n == 0) {
        return fail(r, ProtocolError::Empty, "the datagram is empty");
    }
    if (f.overflow) {
        return fail(r, ProtocolError::FieldCount, "too many fields");
    }
    Request q;
    {
        const std::string_view s = f.f[0];
        uint32_t seq = 0;
        const auto [end, ec] = std::from_chars(s.data(), s.data() + s.size(), seq);
        if (ec != std::errc() || end != s.data() + s.size() || s.size() > 10) {
            return fail(r, ProtocolError::BadSequence, "the first field must be a sequence number 0..4294967295");
        }
        q.seq = seq;
        r.seq = seq;
        r.has_seq = true;
    }
    if (f.n < 2) {
        return fail(r, ProtocolError::UnknownVerb, "a verb must follow the sequence number");
    }
    bool known = false;
    for (const VerbName& v : kVerbs) {
        if (f.f[1] == v.name) {
            q.verb = v.verb;
            known = true;
        }
    }
    if (!known) {
        return fail(r, ProtocolError::UnknownVerb, "verbs: HOME MOVE MOVEV STOP STATUS GAZE FIXATE RESET");
    }
    const std::size_t args = f.n - 2;
    const auto arg = [&](std::size_t i) { return f.f[2 + i]; };
    switch (q.verb) {
    case Verb::Home:
    case Verb::Status:
        if (args > 1) {
            return fail(r, ProtocolError::FieldCount, "HOME and STATUS take at most one joint");
        }
        if (args == 1) {
            if (!parse_axis(arg(0), &q.axis)) {
                return fail(r, ProtocolError::UnknownAxis, "unknown joint name");
            }
            q.has_axis = true;
        }
        break;
    case Verb::Stop:
    case Verb::Reset:
        if (args != 0) {
            return fail(r, ProtocolError::FieldCount, "STOP and RESET take no arguments");
        }
        break;
    case Verb::Move:
    case Verb::MoveVelocity: {
        const bool single = q.verb == Verb::MoveVelocity;
        if (args == 0 || args % 2 != 0 || (single && args != 2)) {
            return fail(r, ProtocolError::FieldCount,
                single ? "MOVEV takes <joint> <velocity>" : "MOVE takes <joint> <value> pairs");
        }
        for (std::size_t i = 0; i < args; i += 2) {
            AxisValue av;
            if (!parse_axis(arg(i), &av.axis)) {
                return fail(r, ProtocolError::UnknownAxis, "unknown joint name");
            }
            if (!number(arg(i + 1), &av.value)) {
                return fail(r, ProtocolError::BadNumber, "a joint value is not a finite number");
            }
            for (std::size_t k = 0; k < q.move_count; ++k) {
                if (q.moves[k].axis == av.axis) {
                    return fail(r, ProtocolError::DuplicateAxis, "a joint is given twice");
                }
            }
            q.moves[q.move_count++] = av;
        }
        break;
    }
    case Verb::Gaze:
    case Verb::Fixate: {
        const std::size_t want = q.verb == Verb::Gaze ? 2 : 3;
        if (args != want) {
            return fail(
                r, ProtocolError::FieldCount, q.verb == Verb::Gaze ? "GAZE takes <u> <v>" : "FIXATE takes <x> <y> <z>");
        }
        double* dst[3] = {&q.x, &q.y, &q.z};
        for (std::size_t i = 0; i < want; ++i) {
            if (!number(arg(i), dst[i])) {
                return fail(r, ProtocolError::BadNumber, "a coordinate is not a finite number");
            }
        }
        break;
    }
    }
    *out = q;
    return r;
}

std::string format_request(const Request& r)
{
    std::string s = std::to_string(r.seq) + " " + to_string(r.verb);
    const auto num = [&s](double v) {
        char buf[32];
        const auto res = std::to_chars(buf, buf + sizeof buf, v);
        s += ' ';
        s.append(buf, res.ptr);
    };
    switch (r.verb) {
    case Verb::Home:
    case Verb::Status:
        if (r.has_axis) {
            s += ' ';
            s += to_string(r.axis);
        }
        break;
    case Verb::Move:
    case Verb::MoveVelocity:
        for (std::size_t i = 0; i < r.move_count && i < kAxisCount; ++i) {
            s += ' ';
            s += to_string(r.moves[i].axis);
            num(r.moves[i].value);
        }
        break;
    case Verb::Gaze:
        num(r.x);
        num(r.y);
        break;
    case Verb::Fixate:
        num(r.x);
        num(r.y);
        num(r.z);
        break;
    case Verb::Stop:
    case Verb::Reset: break;
    }
    return s;
}

std::string format_ok(uint32_t seq, std::string_view text)
{
    std::string s = std::to_string(seq) + " OK";
    if (!text.empty()) {
        s += ' ';
        s += text;
    }
    if (s.size() > kMaxReplyBytes) {
        s.resize(kMaxReplyBytes);
    }
    return s;
}

std::string format_error(uint32_t seq, std::string_view code, std::string_view text)
{
    std::string s = std::to_string(seq) + " ERR " + std::string(code) + " " + std::string(text);
    if (s.size() > kMaxReplyBytes) {
        s.resize(kMaxReplyBytes);
    }
    return s;
}

std::string format_error(const ParseResult& r)
{
    std::string s = r.has_seq ? std::to_string(r.seq) : std::string("-");
    s += " ERR ";
    s += to_string(r.error);
    s += ' ';
    s += r.detail;
    return s;
}

} // namespace ocellus::head
