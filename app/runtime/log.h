#pragma once
// Logging for the app room. Lines go to stderr. When stderr is connected to the journal (systemd sets
// JOURNAL_STREAM to its device:inode) each line starts with the syslog priority prefix "<N>" that
// journald understands; on a terminal a line reads "20:13:09.123 W message".
// The most recent lines are kept in a fixed ring for the status surface.

#include <cstdarg>
#include <string>
#include <vector>

namespace ocellus {

enum class LogLevel : int { Error = 3, Warning = 4, Info = 6, Debug = 7 };

void set_log_level(LogLevel level);
LogLevel log_level();
bool parse_log_level(const std::string& text, LogLevel* out);
// Forces (or stops) the journald prefix; by default it is detected from JOURNAL_STREAM.
void set_log_journal(bool journal);

void log(LogLevel level, const char* format, ...) __attribute__((format(printf, 2, 3)));
void vlog(LogLevel level, const char* format, va_list args);

// Up to `max_lines` of the most recent lines, oldest first.
std::vector<std::string> recent_log_lines(std::size_t max_lines);

#define OCELLUS_LOG_ERROR(...) ::ocellus::log(::ocellus::LogLevel::Error, __VA_ARGS__)
#define OCELLUS_LOG_WARNING(...) ::ocellus::log(::ocellus::LogLevel::Warning, __VA_ARGS__)
#define OCELLUS_LOG_INFO(...) ::ocellus::log(::ocellus::LogLevel::Info, __VA_ARGS__)
#define OCELLUS_LOG_DEBUG(...) ::ocellus::log(::ocellus::LogLevel::Debug, __VA_ARGS__)

} // namespace ocellus
