#pragma once
// Parsers and formatters of the EuRoC/ASL recording layout, the on-disk format of Ocellus recordings,
// so that Kalibr, OpenVINS and friends read them and real EuRoC folders replay unchanged:
//
//   <root>/cam0/data.csv      "#timestamp [ns],filename" then "<t_ns>,<t_ns>.png" (CRLF and spaces
//                             after the comma accepted, as EuRoC has them)
//   <root>/cam0/data/<t>.png  one image per line of the index
//   <root>/cam0/sensor.yaml   EuRoC-style camera description (no %YAML header)
//   <root>/cam1/...           the right camera of a stereo pair, paired with cam0 by equal timestamps
//   <root>/odometry.csv       optional, "#timestamp [ns],v [m/s],omega [rad/s]"
//   <root>/gpio.csv           optional, "#t_ns,line,value"
//   <root>/can0.log           optional, candump format; carried along untouched (read by the CAN driver)
//
// Every function here is pure (text in, values out), never throws and never crashes on any input:
// each is fuzzed (tests/fuzz/fuzz_asl_index.cpp). A whole-file parser returns the good rows plus a
// list of problems, each naming the file and its 1-based line.

#include "camera/camera.h"
#include "core/types.h"

#include <cstddef>
#include <cstdint>
#include <string>
#include <string_view>
#include <vector>

namespace ocellus::asl {

inline constexpr std::string_view kIndexHeader = "#timestamp [ns],filename";
inline constexpr std::string_view kOdometryHeader = "#timestamp [ns],v [m/s],omega [rad/s]";
inline constexpr std::string_view kGpioHeader = "#t_ns,line,value";

// One thing wrong with one line of one file.
struct Problem {
    std::string file; // as given to the parser, e.g. "cam0/data.csv"
    int line = 0; // 1-based
    std::string message;

    std::string to_string() const; // "cam0/data.csv:12: timestamp not increasing"
};

// What a whole-file parser does on a bad line: skip it and go on (every problem is listed), or stop
// at the first problem (the rows before it are returned).
enum class ParsePolicy : uint8_t { SkipBad, StopAtFirst };

enum class LineKind : uint8_t {
    Row, // a data row, parsed into the output
    Blank, // empty, whitespace or a '#' comment/header: nothing to do
    Bad, // malformed; the reason is in *why
};

// ---- cam<N>/data.csv ---------------------------------------------------------------------------------

struct IndexEntry {
    int64_t t_ns = 0;
    std::string filename; // relative to cam<N>/data/, never contains '/'
    int line = 0; // 1-based line in the index file
};

struct IndexFile {
    std::vector<IndexEntry> entries; // strictly increasing t_ns
    std::vector<Problem> problems; // in line order
};

// One line without its end-of-line (a trailing '\r' is tolerated).
LineKind parse_index_line(std::string_view line, IndexEntry* out, std::string* why);

// Timestamps must be strictly increasing: a line whose timestamp equals the previous good one is a
// "duplicate", one that is smaller "not increasing"; both are problems and are not returned.
IndexFile parse_index(std::string_view text, const std::string& file_name, ParsePolicy policy = ParsePolicy::SkipBad);

std::string format_index_line(int64_t t_ns, std::string_view filename); // with '\n'

// ---- odometry.csv --------------------------------------------------------------------------------------

struct OdometryFile {
    std::vector<OdometrySample> samples; // strictly increasing t_ns
    std::vector<int> lines; // 1-based line of each sample
    std::vector<Problem> problems;
};

LineKind parse_odometry_line(std::string_view line, OdometrySample* out, std::string* why);
OdometryFile parse_odometry(
    std::string_view text, const std::string& file_name, ParsePolicy policy = ParsePolicy::SkipBad);
std::string format_odometry_line(const OdometrySample& sample); // with '\n'

// ---- gpio.csv ------------------------------------------------------------------------------------------

// One edge of a GPIO line: `line` is the offset on its chip, `value` the new level (0 or 1).
struct GpioEvent {
    int64_t t_ns = 0;
    int line = 0;
    int value = 0;
};

struct GpioFile {
    std::vector<GpioEvent> events; // non-decreasing t_ns (several lines may change at one instant)
    std::vector<int> lines; // 1-based line of each event
    std::vector<Problem> problems;
};

LineKind parse_gpio_line(std::string_view line, GpioEvent* out, std::string* why);
GpioFile parse_gpio(std::string_view text, const std::string& file_name, ParsePolicy policy = ParsePolicy::SkipBad);
std::string format_gpio_line(const GpioEvent& event); // with '\n'

// ---- cam<N>/sensor.yaml --------------------------------------------------------------------------------

struct SensorInfo {
    std::string comment; // free text, e.g. "VI-Sensor cam0 (MT9M034)"
    CameraCalibration calibration; // known = intrinsics present
    int width = 0; // pixels, 0 when absent
    int height = 0;
    double rate_hz = 0.0; // 0 when absent
};

// Reads an EuRoC sensor.yaml (with or without a %YAML header). Returns false with the reason (naming
// file_name and, where OpenCV reports it, the line) when the text is not YAML, sensor_type is not
// "camera", or a present key has the wrong shape. Missing optional keys keep their defaults.
bool parse_sensor_yaml(std::string_view text, const std::string& file_name, SensorInfo* out, std::string* why);

// Writes the EuRoC layout (no %YAML header, so Kalibr's and OpenVINS' readers take it as is).
std::string format_sensor_yaml(const SensorInfo& info);

// ---- helpers -------------------------------------------------------------------------------------------

// "1700000000000000000.png" for t_ns, as EuRoC names its images.
std::string image_name(int64_t t_ns);

// Reads a whole index, sensor.yaml or log file of at most kMaxTextFileBytes (core/text_file.h); false
// with the reason (path and strerror) when it cannot.
inline constexpr std::size_t kMaxTextFileBytes = std::size_t {256} << 20;
bool read_text_file(const std::string& path, std::string* text, std::string* why);

} // namespace ocellus::asl
