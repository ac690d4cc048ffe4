#include "runtime/log.h"

#include <sys/stat.h>

#include <array>
#include <atomic>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <ctime>
#include <mutex>

namespace ocellus {

namespace {

constexpr std::size_t kRingLines = 64;
constexpr std::size_t kMessageChars = 256;
// A ring line holds a message plus its "hh:mm:ss L " prefix (whose fields the compiler bounds loosely).
constexpr std::size_t kLineChars = kMessageChars + 64;

std::atomic<int> g_level {static_cast<int>(LogLevel::Info)};
std::atomic<int> g_journal {-1}; // -1: detect
std::mutex g_ring_mutex;
std::array<std::array<char, kLineChars>, kRingLines> g_ring {};
std::size_t g_ring_next = 0;
std::size_t g_ring_count = 0;

bool stderr_is_journal()
{
    const char* stream = std::getenv("JOURNAL_STREAM"); // NOLINT(concurrency-mt-unsafe): read at start-up
    if (stream == nullptr) {
        return false;
    }
    unsigned long long dev = 0;
    unsigned long long ino = 0;
    if (std::sscanf(stream, "%llu:%llu", &dev, &ino) != 2) {
        return false;
    }
    struct stat st { };
    if (fstat(2, &st) != 0) {
        return false;
    }
    return st.st_dev == dev && st.st_ino == ino;
}

char level_letter(LogLevel level)
{
    switch (level) {
    case LogLevel::Error: return 'E';
    case LogLevel::Warning: return 'W';
    case LogLevel::Info: return 'I';
    case LogLevel::Debug: return 'D';
    }
    return '?';
}

} // namespace

void set_log_level(LogLevel level)
{
    g_level.store(static_cast<int>(level));
}
LogLevel log_level()
{
    return static_cast<LogLevel>(g_level.load());
}
void set_log_journal(bool journal)
{
    g_journal.store(journal ? 1 : 0);
}

bool parse_log_level(const std::string& text, LogLevel* out)
{
    if (text == "error") {
        *out = LogLevel::Error;
    } else if (text == "warning") {
        *out = LogLevel::Warning;
    } else if (text == "info") {
        *out = LogLevel::Info;
    } else if (text == "debug") {
        *out = LogLevel::Debug;
    } else {
        return false;
    }
    return true;
}

void vlog(LogLevel level, const char* format, va_list args)
{
    if (static_cast<int>(level) > g_level.load(std::memory_order_relaxed)) {
        return;
    }
    if (g_journal.load() < 0) {
        g_journal.store(stderr_is_journal() ? 1 : 0);
    }
    std::array<char, kMessageChars> message {};
    std::vsnprintf(message.data(), message.size(), format, args);

    timespec now {};
    clock_gettime(CLOCK_REALTIME, &now);
    tm local {};
    localtime_r(&now.tv_sec, &local);

    std::lock_guard lock(g_ring_mutex);
    if (g_journal.load() == 1) {
        std::fprintf(stderr, "<%d>%s\n", static_cast<int>(level), message.data());
    } else {
        std::fprintf(stderr, "%02d:%02d:%02d.%03ld %c %s\n", local.tm_hour, local.tm_min, local.tm_sec,
            now.tv_nsec / 1000000, level_letter(level), message.data());
    }
    std::snprintf(g_ring[g_ring_next].data(), kLineChars, "%02d:%02d:%02d %c %s", local.tm_hour, local.tm_min,
        local.tm_sec, level_letter(level), message.data());
    g_ring_next = (g_ring_next + 1) % kRingLines;
    g_ring_count = std::min(g_ring_count + 1, kRingLines);
}

void log(LogLevel level, const char* format, ...)
{
    va_list args;
    va_start(args, format);
    vlog(level, format, args);
    va_end(args);
}

std::vector<std::string> recent_log_lines(std::size_t max_lines)
{
    std::lock_guard lock(g_ring_mutex);
    const std::size_t n = std::min(max_lines, g_ring_count);
    std::vector<std::string> out;
    out.reserve(n);
    for (std::size_t i = 0; i < n; ++i) {
        const std::size_t index = (g_ring_next + kRingLines - n + i) % kRingLines;
        out.emplace_back(g_ring[index].data());
    }
    return out;
}

} // namespace ocellus
