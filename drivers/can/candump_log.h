#pragma once
// The `candump -l` log format of can-utils, read and written, so logs move both ways between Ocellus
// and can-utils (canplayer replays what Ocellus writes; what candump records replays into Ocellus):
//
//   (1700000000.123456) can0 123#DEADBEEF        classic, standard id (3 hex digits)
//   (1700000000.123456) can0 12345678#00         classic, extended id (8 hex digits)
//   (1700000000.123456) can0 123#R               remote frame (optionally R<len>)
//   (1700000000.123456) can0 123##1DEADBEEF      CAN FD: '##', one hex digit of flags (1 BRS, 2 ESI)
//   (1700000000.123456) can0 20000004#0004000000000000   error frame: CAN_ERR_FLAG|class, 8 digits
//
// Data bytes are two hex digits each, optionally separated by '.' (as cansend accepts). Parsing is a
// pure function over text that never crashes on any input (fuzzed by tests/fuzz/fuzz_candump.cpp);
// a whole log returns the good records plus problems naming the line. LogReplay sends a parsed log on
// any CanBus, with the original timing (optionally scaled) or as fast as the bus takes it.

#include "can/can_bus.h"

#include <cstdint>
#include <cstdio>
#include <string>
#include <string_view>
#include <vector>

namespace ocellus::can {

struct LogRecord {
    int64_t t_ns = 0; // as logged (CLOCK_REALTIME in candump), microsecond resolution
    std::string interface; // e.g. "can0"
    CanFrame frame; // frame.t_ns == t_ns
    int line = 0; // 1-based line in the log
};

enum class LogLineKind : uint8_t { Record, Blank, Bad };

// One line without its end-of-line ('\r' tolerated).
LogLineKind parse_log_line(std::string_view line, LogRecord* out, std::string* why);

struct LogProblem {
    int line = 0;
    std::string message;
};

struct CanLog {
    std::vector<LogRecord> records; // in file order
    std::vector<LogProblem> problems;
};

CanLog parse_log(std::string_view text);

// Appends one line, with '\n'. Times are written as seconds.microseconds (candump's resolution).
void append_log_line(std::string& out, int64_t t_ns, std::string_view interface, const CanFrame& frame);
std::string format_log_line(int64_t t_ns, std::string_view interface, const CanFrame& frame);

// Writes a candump -l log to a file, one line per frame. 0 / -errno.
class LogWriter {
public:
    LogWriter() = default;
    LogWriter(const LogWriter&) = delete;
    LogWriter& operator=(const LogWriter&) = delete;
    ~LogWriter();

    int open(const std::string& path, std::string interface);
    int write(const CanFrame& frame); // frame.t_ns as the time (realtime_ns() when 0)
    int close();
    uint64_t lines() const { return lines_; }

private:
    std::FILE* file_ = nullptr;
    std::string interface_;
    std::string line_;
    uint64_t lines_ = 0;
};

struct ReplayOptions {
    bool original_timing = true; // false: as fast as possible
    double speed = 1.0; // with original timing: 2.0 plays twice as fast
    std::string only_interface; // empty: every record; else only records of this interface
    bool skip_error_frames = true; // error frames are reports, a bus cannot send them
};

// Sends a log's frames on a bus. step(now) sends every frame that is due at monotonic time now_ns
// (the first step fixes the start); the caller sleeps until next_due_ns() or polls.
class LogReplay {
public:
    LogReplay(const CanLog& log, CanBus& bus, ReplayOptions options = {});

    // Number of frames sent by this call, or a -errno from the bus (the frame is retried next step
    // for -ENOBUFS/-ENETDOWN; others skip it and count it).
    int step(int64_t now_ns);
    int64_t next_due_ns() const; // monotonic; INT64_MAX when done
    bool done() const { return next_ >= log_.records.size(); }
    // Blocks until the whole log has been sent, sleeping between frames. 0 / -errno.
    int run();

    uint64_t sent() const { return sent_; }
    uint64_t skipped() const { return skipped_; }
    uint64_t failed() const { return failed_; }

private:
    bool wanted(const LogRecord& r) const;

    const CanLog& log_;
    CanBus& bus_;
    const ReplayOptions options_;
    std::size_t next_ = 0;
    int64_t start_mono_ns_ = -1;
    int64_t first_log_ns_ = 0;
    uint64_t sent_ = 0, skipped_ = 0, failed_ = 0;
};

} // namespace ocellus::can
