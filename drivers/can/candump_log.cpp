#include "can/candump_log.h"

#include <cerrno>
#include <cstring>
#include <ctime>
#include <limits>

namespace ocellus::can {

namespace {

int hex_value(char c)
{
    if (c >= '0' && c <= '9') {
        return c - '0';
    }
    if (c >= 'a' && c <= 'f') {
        return c - 'a' + 10;
    }
    if (c >= 'A' && c <= 'F') {
        return c - 'A' + 10;
    }
    return -1;
}

bool is_space(char c)
{
    return c == ' ' || c == '\t';
}

LogLineKind bad(std::string* why, const std::string& reason)
{
    if (why) {
        *why = reason;
    }
    return LogLineKind::Bad;
}

// "<seconds>.<fraction>" inside the parentheses; fraction up to 9 digits.
bool parse_time(std::string_view s, int64_t* t_ns)
{
    const std::size_t dot = s.find('.');
    if (dot == std::string_view::npos || dot == 0 || dot + 1 >= s.size()) {
        return false;
    }
    int64_t sec = 0;
    constexpr int64_t kMaxSeconds = 9'000'000'000; // keeps sec * 1e9 + ns inside int64 (year 2255)
    if (dot > 10) {
        return false;
    }
    for (std::size_t i = 0; i < dot; ++i) {
        if (s[i] < '0' || s[i] > '9') {
            return false;
        }
        sec = sec * 10 + (s[i] - '0');
    }
    const std::string_view frac = s.substr(dot + 1);
    if (frac.size() > 9) {
        return false;
    }
    int64_t ns = 0;
    for (char c : frac) {
        if (c < '0' || c > '9') {
            return false;
        }
        ns = ns * 10 + (c - '0');
    }
    if (sec > kMaxSeconds) {
        return false;
    }
    for (std::size_t i = frac.size(); i < 9; ++i) {
        ns *= 10;
    }
    *t_ns = sec * 1000000000LL + ns;
    return true;
}

// Data bytes: pairs of hex digits, '.' allowed between bytes.
bool parse_bytes(std::string_view s, CanFrame* f, std::size_t max_len, std::string* why)
{
    std::size_t n = 0;
    std::size_t i = 0;
    while (i < s.size()) {
        if (s[i] == '.') {
            ++i;
            continue;
        }
        if (i + 1 >= s.size()) {
            *why = "odd number of hex digits in the data";
            return false;
        }
        const int hi = hex_value(s[i]);
        const int lo = hex_value(s[i + 1]);
        if (hi < 0 || lo < 0) {
            *why = "non-hexadecimal data '" + std::string(s.substr(i, 2)) + "'";
            return false;
        }
        if (n == max_len) {
            *why = "more than " + std::to_string(max_len) + " data bytes";
            return false;
        }
        f->data[n++] = static_cast<uint8_t>(hi << 4 | lo);
        i += 2;
    }
    f->len = static_cast<uint8_t>(n);
    return true;
}

void put_hex(std::string& out, uint32_t v, int digits)
{
    static constexpr char kHex[] = "0123456789ABCDEF";
    for (int i = digits - 1; i >= 0; --i) {
        out += kHex[(v >> (4 * i)) & 0xF];
    }
}

} // namespace

LogLineKind parse_log_line(std::string_view line, LogRecord* out, std::string* why)
{
    std::string reason;
    while (!line.empty() && (line.back() == '\r' || is_space(line.back()))) {
        line.remove_suffix(1);
    }
    std::size_t p = 0;
    while (p < line.size() && is_space(line[p])) {
        ++p;
    }
    if (p == line.size() || line[p] == '#') {
        return LogLineKind::Blank;
    }
    if (line[p] != '(') {
        return bad(why, "expected '(' and a timestamp");
    }
    const std::size_t close = line.find(')', p);
    if (close == std::string_view::npos) {
        return bad(why, "timestamp without ')'");
    }
    LogRecord r;
    if (!parse_time(line.substr(p + 1, close - p - 1), &r.t_ns)) {
        return bad(why, "bad timestamp '" + std::string(line.substr(p + 1, close - p - 1)) + "'");
    }
    p = close + 1;
    if (p >= line.size() || !is_space(line[p])) {
        return bad(why, "expected a space after the timestamp");
    }
    while (p < line.size() && is_space(line[p])) {
        ++p;
    }
    const std::size_t if_end = line.find_first_of(" \t", p);
    if (if_end == std::string_view::npos) {
        return bad(why, "expected '<interface> <frame>' after the timestamp");
    }
    r.interface = std::string(line.substr(p, if_end - p));
    p = if_end;
    while (p < line.size() && is_space(line[p])) {
        ++p;
    }
    std::string_view frame = line.substr(p);
    const std::size_t end = frame.find_first_of(" \t");
    if (end != std::string_view::npos) {
        frame = frame.substr(0, end); // newer candump appends " T"/" R" (tx/rx): ignored
    }
    const std::size_t hash = frame.find('#');
    if (hash == std::string_view::npos) {
        return bad(why, "frame '" + std::string(frame) + "' has no '#'");
    }
    const std::string_view id_text = frame.substr(0, hash);
    if (id_text.size() != 3 && id_text.size() != 8) {
        return bad(why, "identifier '" + std::string(id_text) + "' is not 3 or 8 hex digits");
    }
    uint32_t raw = 0;
    for (char c : id_text) {
        const int v = hex_value(c);
        if (v < 0) {
            return bad(why, "non-hexadecimal identifier '" + std::string(id_text) + "'");
        }
        raw = raw << 4 | static_cast<uint32_t>(v);
    }
    CanFrame& f = r.frame;
    if (id_text.size() == 8) {
        if (raw & kErrFlag) {
            f.error = true;
            f.id = raw & kErrClassMask;
        } else {
            f.extended = true;
            f.id = raw & kEffMask;
        }
    } else {
        if (raw > kSffMask) {
            return bad(why, "standard identifier above 0x7FF");
        }
        f.id = raw;
    }
    std::string_view rest = frame.substr(hash + 1);
    if (!rest.empty() && rest[0] == '#') {
        if (f.error) {
            return bad(why, "error frame written as CAN FD");
        }
        if (rest.size() < 2 || hex_value(rest[1]) < 0) {
            return bad(why, "CAN FD frame without its flags digit after '##'");
        }
        const int flags = hex_value(rest[1]);
        f.fd = true;
        f.brs = (flags & 1) != 0;
        f.esi = (flags & 2) != 0;
        if (!parse_bytes(rest.substr(2), &f, kFdMaxLen, &reason)) {
            return bad(why, reason);
        }
        if (fd_round_len(f.len) != f.len) {
            return bad(why, "CAN FD length " + std::to_string(f.len) + " is not a valid FD length");
        }
    } else if (!rest.empty() && (rest[0] == 'R' || rest[0] == 'r')) {
        if (f.error) {
            return bad(why, "error frame written as a remote frame");
        }
        f.rtr = true;
        if (rest.size() == 2 && rest[1] >= '0' && rest[1] <= '8') {
            f.len = static_cast<uint8_t>(rest[1] - '0');
        } else if (rest.size() != 1) {
            return bad(why, "remote frame '" + std::string(rest) + "' expects R or R<0..8>");
        }
    } else {
        const std::size_t underscore = rest.find('_'); // len8_dlc suffix "_<9..F>": DLC ignored
        if (underscore != std::string_view::npos) {
            if (underscore + 2 != rest.size() || hex_value(rest[underscore + 1]) < 9) {
                return bad(why, "bad DLC suffix in '" + std::string(rest) + "'");
            }
            rest = rest.substr(0, underscore);
        }
        if (!parse_bytes(rest, &f, kClassicMaxLen, &reason)) {
            return bad(why, reason);
        }
    }
    f.t_ns = r.t_ns;
    if (out) {
        *out = std::move(r);
    }
    return LogLineKind::Record;
}

CanLog parse_log(std::string_view text)
{
    CanLog log;
    int line_no = 0;
    std::size_t pos = 0;
    while (pos < text.size()) {
        std::size_t nl = text.find('\n', pos);
        if (nl == std::string_view::npos) {
            nl = text.size();
        }
        ++line_no;
        LogRecord r;
        std::string why;
        switch (parse_log_line(text.substr(pos, nl - pos), &r, &why)) {
        case LogLineKind::Record:
            r.line = line_no;
            log.records.push_back(std::move(r));
            break;
        case LogLineKind::Blank: break;
        case LogLineKind::Bad: log.problems.push_back({line_no, why}); break;
        }
        pos = nl + 1;
    }
    return log;
}

void append_log_line(std::string& out, int64_t t_ns, std::string_view interface, const CanFrame& f)
{
    const int64_t t_us = (t_ns < 0 ? 0 : t_ns) / 1000;
    char time_text[40];
    (void)std::snprintf(time_text, sizeof time_text, "(%010lld.%06lld) ", static_cast<long long>(t_us / 1000000),
        static_cast<long long>(t_us % 1000000));
    out += time_text;
    out += interface;
    out += ' ';
    if (f.error || f.extended) {
        put_hex(out, f.error ? (kErrFlag | (f.id & kErrClassMask)) : (f.id & kEffMask), 8);
    } else {
        put_hex(out, f.id & kSffMask, 3);
    }
    out += '#';
    if (f.rtr && !f.fd) {
        out += 'R';
        if (f.len != 0) {
            out += static_cast<char>('0' + (f.len > 8 ? 8 : f.len));
        }
    } else {
        std::size_t len = f.len;
        if (f.fd) {
            out += '#';
            put_hex(out, (f.brs ? 1u : 0u) | (f.esi ? 2u : 0u), 1);
            len = len > kFdMaxLen ? kFdMaxLen : len;
        } else {
            len = len > kClassicMaxLen ? kClassicMaxLen : len;
        }
        for (std::size_t i = 0; i < len; ++i) {
            put_hex(out, f.data[i], 2);
        }
    }
    out += '\n';
}

std::string format_log_line(int64_t t_ns, std::string_view interface, const CanFrame& frame)
{
    std::string s;
    append_log_line(s, t_ns, interface, frame);
    return s;
}

LogWriter::~LogWriter()
{
    close();
}

int LogWriter::open(const std::string& path, std::string interface)
{
    close();
    file_ = std::fopen(path.c_str(), "w");
    if (file_ == nullptr) {
        return -errno;
    }
    interface_ = std::move(interface);
    line_.reserve(256);
    return 0;
}

int LogWriter::write(const CanFrame& frame)
{
    if (file_ == nullptr) {
        return -EBADF;
    }
    line_.clear();
    append_log_line(line_, frame.t_ns != 0 ? frame.t_ns : realtime_ns(), interface_, frame);
    if (std::fwrite(line_.data(), 1, line_.size(), file_) != line_.size()) {
        return -EIO;
    }
    ++lines_;
    return 0;
}

int LogWriter::close()
{
    if (file_ == nullptr) {
        return 0;
    }
    const int rc = std::fclose(file_);
    file_ = nullptr;
    return rc == 0 ? 0 : -EIO;
}

LogReplay::LogReplay(const CanLog& log, CanBus& bus, ReplayOptions options) :
    log_(log), bus_(bus), options_(std::move(options))
{
    while (next_ < log_.records.size() && !wanted(log_.records[next_])) {
        ++next_;
        ++skipped_;
    }
    if (next_ < log_.records.size()) {
        first_log_ns_ = log_.records[next_].t_ns;
    }
}

bool LogReplay::wanted(const LogRecord& r) const
{
    if (options_.skip_error_frames && r.frame.error) {
        return false;
    }
    return options_.only_interface.empty() || r.interface == options_.only_interface;
}

int64_t LogReplay::next_due_ns() const
{
    if (done()) {
        return std::numeric_limits<int64_t>::max();
    }
    if (!options_.original_timing || start_mono_ns_ < 0) {
        return start_mono_ns_ < 0 ? 0 : start_mono_ns_;
    }
    const double offset = static_cast<double>(log_.records[next_].t_ns - first_log_ns_) / options_.speed;
    return start_mono_ns_ + static_cast<int64_t>(offset < 0 ? 0 : offset);
}

int LogReplay::step(int64_t now_ns)
{
    if (start_mono_ns_ < 0) {
        start_mono_ns_ = now_ns;
    }
    int sent_now = 0;
    while (!done() && (!options_.original_timing || next_due_ns() <= now_ns)) {
        const LogRecord& r = log_.records[next_];
        const int rc = bus_.send(r.frame);
        if (rc == -ENOBUFS || rc == -ENETDOWN) {
            return sent_now > 0 ? sent_now : rc;
        }
        if (rc != 0) {
            ++failed_;
        } else {
            ++sent_;
            ++sent_now;
        }
        ++next_;
        while (!done() && !wanted(log_.records[next_])) {
            ++next_;
            ++skipped_;
        }
    }
    return sent_now;
}

int LogReplay::run()
{
    while (!done()) {
        const int rc = step(monotonic_ns());
        if (rc < 0 && rc != -ENOBUFS) {
            return rc;
        }
        const int64_t due = rc == -ENOBUFS ? monotonic_ns() + 1000000 : next_due_ns();
        const int64_t wait = due - monotonic_ns();
        if (wait > 0 && !done()) {
            timespec ts {static_cast<time_t>(wait / 1000000000), static_cast<long>(wait % 1000000000)};
            nanosleep(&ts, nullptr);
        }
    }
    return bus_.flush();
}

} // namespace ocellus::can
