// Fuzz target of the head's command parser (algorithms/head/protocol.h). For any bytes the parser
// returns without crashing; an accepted request has at most one value per joint, finite numbers, and
// formats to a canonical datagram that parses back to the same request; a rejected one gives an error
// reply that starts with its seq (or "-") and names the error.
#include "head/protocol.h"

#include <cmath>
#include <cstddef>
#include <cstdint>
#include <cstdlib>
#include <string>
#include <string_view>

using namespace ocellus::head;

namespace {

void check(bool ok)
{
    if (!ok) {
        std::abort();
    }
}

bool same(const Request& a, const Request& b)
{
    if (a.seq != b.seq || a.verb != b.verb || a.has_axis != b.has_axis || a.move_count != b.move_count) {
        return false;
    }
    if (a.has_axis && a.axis != b.axis) {
        return false;
    }
    for (std::size_t i = 0; i < a.move_count; ++i) {
        if (a.moves[i].axis != b.moves[i].axis || a.moves[i].value != b.moves[i].value) {
            return false;
        }
    }
    return a.x == b.x && a.y == b.y && a.z == b.z;
}

} // namespace

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, std::size_t size)
{
    const std::string_view text(reinterpret_cast<const char*>(data), size);
    Request r;
    const ParseResult p = parse_request(text, &r);
    if (!p.ok()) {
        const std::string reply = format_error(p);
        const std::string head = p.has_seq ? std::to_string(p.seq) + " ERR " : std::string("- ERR ");
        check(reply.rfind(head, 0) == 0);
        check(reply.find(to_string(p.error)) != std::string::npos);
        check(p.detail != nullptr && p.detail[0] != '\0');
        return 0;
    }
    check(p.has_seq && p.seq == r.seq);
    check(r.move_count <= kAxisCount);
    for (std::size_t i = 0; i < r.move_count; ++i) {
        check(std::isfinite(r.moves[i].value));
        for (std::size_t k = 0; k < i; ++k) {
            check(r.moves[k].axis != r.moves[i].axis);
        }
    }
    check(std::isfinite(r.x) && std::isfinite(r.y) && std::isfinite(r.z));
    const std::string canonical = format_request(r);
    check(canonical.size() <= kMaxRequestBytes + 64);
    Request again;
    const ParseResult q = parse_request(canonical, &again);
    check(q.ok() || (q.error == ProtocolError::TooLong && canonical.size() > kMaxRequestBytes));
    if (q.ok()) {
        check(same(r, again));
    }
    return 0;
}
