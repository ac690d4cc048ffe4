// Fuzz target of the candump -l log parser (drivers/can/candump_log.h). For any bytes the parser
// returns records and problems without crashing; a parsed record formats to a line that parses back
// to the same frame (the property the can-utils round trip relies on).
#include "can/candump_log.h"

#include <cstddef>
#include <cstdint>
#include <cstdlib>
#include <string>
#include <string_view>

using namespace ocellus::can;

namespace {

void check(bool ok)
{
    if (!ok) {
        std::abort();
    }
}

} // namespace

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, std::size_t size)
{
    const std::string_view text(reinterpret_cast<const char*>(data), size);
    const CanLog log = parse_log(text);
    int last_line = 0;
    for (const LogRecord& r : log.records) {
        check(r.line > last_line);
        last_line = r.line;
        check(r.t_ns >= 0);
        check(r.frame.len <= (r.frame.fd ? kFdMaxLen : kClassicMaxLen));
        check(!r.frame.fd || fd_round_len(r.frame.len) == r.frame.len);
        check(r.frame.extended ? r.frame.id <= kEffMask : r.frame.id <= kSffMask || r.frame.error);
        check(!r.interface.empty());
        if (r.interface.find_first_of(" \t\n") != std::string::npos) {
            continue;
        }
        const std::string line = format_log_line(r.t_ns, r.interface, r.frame);
        LogRecord again;
        std::string why;
        check(parse_log_line(std::string_view(line).substr(0, line.size() - 1), &again, &why) == LogLineKind::Record);
        check(again.frame == r.frame);
        check(again.t_ns / 1000 == r.t_ns / 1000);
    }
    for (const LogProblem& p : log.problems) {
        check(p.line >= 1 && !p.message.empty());
    }
    return 0;
}
