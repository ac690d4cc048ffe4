#include "recording/asl.h"

#include "core/lines.h"
#include "core/text_file.h"
#include "core/yaml_subset.h"

#include <algorithm>
#include <charconv>
#include <cmath>
#include <exception>
#include <sstream>

namespace ocellus::asl {

namespace {

constexpr int kLongestReportedField = 40; // characters of a bad field quoted in a message

std::string_view trim(std::string_view s)
{
    const auto is_space = [](char c) { return c == ' ' || c == '\t' || c == '\r' || c == '\n'; };
    while (!s.empty() && is_space(s.front())) {
        s.remove_prefix(1);
    }
    while (!s.empty() && is_space(s.back())) {
        s.remove_suffix(1);
    }
    return s;
}

std::string quote(std::string_view field)
{
    std::string out = "'";
    for (char c : field.substr(0, kLongestReportedField)) {
        const auto u = static_cast<unsigned char>(c);
        out += (u >= 0x20 && u < 0x7f) ? c : '?';
    }
    if (field.size() > static_cast<std::size_t>(kLongestReportedField)) {
        out += "...";
    }
    return out + "'";
}

// Splits a CSV line into exactly `n` trimmed fields; false when the count differs.
template <std::size_t N>
bool split_fields(std::string_view line, std::string_view (&fields)[N], std::string* why)
{
    std::size_t count = 0;
    std::size_t start = 0;
    for (;;) {
        const std::size_t comma = line.find(',', start);
        const std::string_view field = line.substr(start, comma == std::string_view::npos ? line.npos : comma - start);
        if (count < N) {
            fields[count] = trim(field);
        }
        ++count;
        if (comma == std::string_view::npos) {
            break;
        }
        start = comma + 1;
    }
    if (count != N) {
        if (why != nullptr) {
            *why = "expected " + std::to_string(N) + " comma-separated fields, found " + std::to_string(count);
        }
        return false;
    }
    return true;
}

bool parse_int64(std::string_view field, const char* what, int64_t* out, std::string* why)
{
    int64_t v = 0;
    const auto [end, ec] = std::from_chars(field.data(), field.data() + field.size(), v);
    if (field.empty() || ec != std::errc() || end != field.data() + field.size()) {
        if (why != nullptr) {
            *why = std::string(ec == std::errc::result_out_of_range ? "out-of-range " : "non-numeric ") + what + " " +
                quote(field);
        }
        return false;
    }
    *out = v;
    return true;
}

bool parse_timestamp(std::string_view field, int64_t* out, std::string* why)
{
    if (!parse_int64(field, "timestamp", out, why)) {
        return false;
    }
    if (*out < 0) {
        if (why != nullptr) {
            *why = "negative timestamp " + quote(field);
        }
        return false;
    }
    return true;
}

bool parse_double(std::string_view field, const char* what, double* out, std::string* why)
{
    double v = 0;
    // from_chars does not take a leading '+'; EuRoC files do not have one but tolerate it.
    std::string_view digits = field;
    if (!digits.empty() && digits.front() == '+') {
        digits.remove_prefix(1);
    }
    const auto [end, ec] = std::from_chars(digits.data(), digits.data() + digits.size(), v);
    if (digits.empty() || ec != std::errc() || end != digits.data() + digits.size() || !std::isfinite(v)) {
        if (why != nullptr) {
            *why = std::string("non-numeric ") + what + " " + quote(field);
        }
        return false;
    }
    *out = v;
    return true;
}

bool is_blank_or_comment(std::string_view line)
{
    const std::string_view t = trim(line);
    return t.empty() || t.front() == '#';
}

// Runs `parse_line` over every line of `text`, calling `accept(row, line_no, why)` for each row that
// parsed; `accept` returns false (with a reason) to reject a row on file-level grounds (ordering).
template <typename Row, typename ParseLine, typename Accept>
std::vector<Problem> for_each_row(
    std::string_view text, const std::string& file_name, ParsePolicy policy, ParseLine parse_line, Accept accept)
{
    std::vector<Problem> problems;
    std::string why;
    for_each_line(text, [&](std::string_view line, int line_no) {
        Row row {};
        why.clear();
        const LineKind kind = parse_line(line, &row, &why);
        if (kind == LineKind::Blank || (kind == LineKind::Row && accept(row, line_no, &why))) {
            return true;
        }
        problems.push_back(Problem {file_name, line_no, why});
        return policy != ParsePolicy::StopAtFirst;
    });
    return problems;
}

} // namespace

std::string Problem::to_string() const
{
    return file + ":" + std::to_string(line) + ": " + message;
}

// ---- index ---------------------------------------------------------------------------------------------

LineKind parse_index_line(std::string_view line, IndexEntry* out, std::string* why)
{
    if (is_blank_or_comment(line)) {
        return LineKind::Blank;
    }
    std::string_view fields[2];
    if (!split_fields(line, fields, why)) {
        return LineKind::Bad;
    }
    int64_t t_ns = 0;
    if (!parse_timestamp(fields[0], &t_ns, why)) {
        return LineKind::Bad;
    }
    const std::string_view name = fields[1];
    if (name.empty()) {
        if (why != nullptr) {
            *why = "empty filename";
        }
        return LineKind::Bad;
    }
    if (name.find('/') != std::string_view::npos || name.find('\\') != std::string_view::npos || name == "." ||
        name == ".." || name.find('\0') != std::string_view::npos) {
        if (why != nullptr) {
            *why = "filename " + quote(name) + " is not a plain file name";
        }
        return LineKind::Bad;
    }
    if (out != nullptr) {
        out->t_ns = t_ns;
        out->filename.assign(name);
    }
    return LineKind::Row;
}

IndexFile parse_index(std::string_view text, const std::string& file_name, ParsePolicy policy)
{
    IndexFile file;
    file.problems = for_each_row<IndexEntry>(
        text, file_name, policy, parse_index_line, [&file](IndexEntry& e, int line_no, std::string* why) {
            if (!file.entries.empty() && e.t_ns <= file.entries.back().t_ns) {
                *why = (e.t_ns == file.entries.back().t_ns ? "duplicate timestamp " : "timestamp not increasing: ") +
                    std::to_string(e.t_ns) + " after " + std::to_string(file.entries.back().t_ns) + " (line " +
                    std::to_string(file.entries.back().line) + ")";
                return false;
            }
            e.line = line_no;
            file.entries.push_back(std::move(e));
            return true;
        });
    return file;
}

std::string format_index_line(int64_t t_ns, std::string_view filename)
{
    std::string s = std::to_string(t_ns);
    s += ',';
    s += filename;
    s += '\n';
    return s;
}

std::string image_name(int64_t t_ns)
{
    return std::to_string(t_ns) + ".png";
}

// ---- odometry ------------------------------------------------------------------------------------------

LineKind parse_odometry_line(std::string_view line, OdometrySample* out, std::string* why)
{
    if (is_blank_or_comment(line)) {
        return LineKind::Blank;
    }
    std::string_view fields[3];
    if (!split_fields(line, fields, why)) {
        return LineKind::Bad;
    }
    OdometrySample s;
    if (!parse_timestamp(fields[0], &s.t_ns, why) || !parse_double(fields[1], "speed", &s.v_mps, why) ||
        !parse_double(fields[2], "yaw rate", &s.omega_radps, why)) {
        return LineKind::Bad;
    }
    if (out != nullptr) {
        *out = s;
    }
    return LineKind::Row;
}

OdometryFile parse_odometry(std::string_view text, const std::string& file_name, ParsePolicy policy)
{
    OdometryFile file;
    file.problems = for_each_row<OdometrySample>(
        text, file_name, policy, parse_odometry_line, [&file](const OdometrySample& s, int line_no, std::string* why) {
            if (!file.samples.empty() && s.t_ns <= file.samples.back().t_ns) {
                *why = (s.t_ns == file.samples.back().t_ns ? "duplicate timestamp " : "timestamp not increasing: ") +
                    std::to_string(s.t_ns) + " after " + std::to_string(file.samples.back().t_ns) + " (line " +
                    std::to_string(file.lines.back()) + ")";
                return false;
            }
            file.samples.push_back(s);
            file.lines.push_back(line_no);
            return true;
        });
    return file;
}

std::string format_odometry_line(const OdometrySample& sample)
{
    char buf[96];
    (void)std::snprintf(
        buf, sizeof buf, "%lld,%.9g,%.9g\n", static_cast<long long>(sample.t_ns), sample.v_mps, sample.omega_radps);
    return buf;
}

// ---- gpio ----------------------------------------------------------------------------------------------

LineKind parse_gpio_line(std::string_view line, GpioEvent* out, std::string* why)
{
    if (is_blank_or_comment(line) || trim(line) == "t_ns,line,value") {
        return LineKind::Blank;
    }
    std::string_view fields[3];
    if (!split_fields(line, fields, why)) {
        return LineKind::Bad;
    }
    GpioEvent e;
    int64_t line_offset = 0;
    int64_t value = 0;
    if (!parse_timestamp(fields[0], &e.t_ns, why) || !parse_int64(fields[1], "line", &line_offset, why) ||
        !parse_int64(fields[2], "value", &value, why)) {
        return LineKind::Bad;
    }
    constexpr int64_t kMaxLineOffset = 1 << 16; // far above any gpiochip
    if (line_offset < 0 || line_offset > kMaxLineOffset) {
        if (why != nullptr) {
            *why = "line offset " + quote(fields[1]) + " out of range";
        }
        return LineKind::Bad;
    }
    if (value != 0 && value != 1) {
        if (why != nullptr) {
            *why = "value " + quote(fields[2]) + " is not 0 or 1";
        }
        return LineKind::Bad;
    }
    e.line = static_cast<int>(line_offset);
    e.value = static_cast<int>(value);
    if (out != nullptr) {
        *out = e;
    }
    return LineKind::Row;
}

GpioFile parse_gpio(std::string_view text, const std::string& file_name, ParsePolicy policy)
{
    GpioFile file;
    file.problems = for_each_row<GpioEvent>(
        text, file_name, policy, parse_gpio_line, [&file](const GpioEvent& e, int line_no, std::string* why) {
            if (!file.events.empty() && e.t_ns < file.events.back().t_ns) {
                *why = "timestamp not increasing: " + std::to_string(e.t_ns) + " after " +
                    std::to_string(file.events.back().t_ns) + " (line " + std::to_string(file.lines.back()) + ")";
                return false;
            }
            file.events.push_back(e);
            file.lines.push_back(line_no);
            return true;
        });
    return file;
}

std::string format_gpio_line(const GpioEvent& event)
{
    return std::to_string(event.t_ns) + "," + std::to_string(event.line) + "," + std::to_string(event.value) + "\n";
}

// ---- sensor.yaml ---------------------------------------------------------------------------------------

namespace {

constexpr std::size_t kMaxSensorYamlBytes = 1 << 20; // a sensor.yaml is a few hundred bytes

using YamlValue = yaml::Value;
using YamlMap = yaml::Map;
using yaml::find;

bool read_scalar_number(std::string_view text, double* out)
{
    if (!text.empty() && text.front() == '+') {
        text.remove_prefix(1);
    }
    const auto [end, ec] = std::from_chars(text.data(), text.data() + text.size(), *out);
    return ec == std::errc() && end == text.data() + text.size() && !text.empty();
}

bool read_numbers(const YamlValue* node, std::size_t count, double* out, const char* key, std::string* why)
{
    if (node->kind != YamlValue::Kind::List || node->items.size() != count) {
        *why = std::string(key) + ": expected a list of " + std::to_string(count) + " numbers";
        return false;
    }
    for (std::size_t i = 0; i < count; ++i) {
        if (!read_scalar_number(node->items[i], &out[i])) {
            *why = std::string(key) + ": item " + std::to_string(i) + " is not a number";
            return false;
        }
        if (!std::isfinite(out[i])) {
            *why = std::string(key) + ": item " + std::to_string(i) + " is not finite";
            return false;
        }
    }
    return true;
}

bool read_number(const YamlValue* node, double* out, const char* key, std::string* why)
{
    if (node->kind != YamlValue::Kind::Scalar || !read_scalar_number(node->scalar, out)) {
        *why = std::string(key) + ": expected a number";
        return false;
    }
    if (!std::isfinite(*out)) {
        *why = std::string(key) + ": not finite";
        return false;
    }
    return true;
}

// A key that must hold the text `want` when present.
bool is_text(const YamlValue* node, std::string_view want)
{
    return node == nullptr || (node->kind == YamlValue::Kind::Scalar && node->scalar == want);
}

bool read_sensor(const YamlMap& root, SensorInfo* out, std::string* why)
{
    if (root.empty()) {
        *why = "not a YAML mapping";
        return false;
    }
    if (!is_text(find(root, "sensor_type"), "camera")) {
        *why = "sensor_type is not 'camera'";
        return false;
    }
    const YamlValue* comment = find(root, "comment");
    if (comment != nullptr && comment->kind == YamlValue::Kind::Scalar) {
        out->comment = comment->scalar;
    }
    if (const YamlValue* t_bs = find(root, "T_BS")) {
        if (t_bs->kind != YamlValue::Kind::Mapping) {
            *why = "T_BS: expected a mapping with cols, rows and data";
            return false;
        }
        double rows = 4;
        double cols = 4;
        const YamlValue* r = find(t_bs->map, "rows");
        const YamlValue* c = find(t_bs->map, "cols");
        if ((r != nullptr && !read_number(r, &rows, "T_BS.rows", why)) ||
            (c != nullptr && !read_number(c, &cols, "T_BS.cols", why))) {
            return false;
        }
        if (rows != 4 || cols != 4) {
            *why = "T_BS: expected a 4x4 matrix";
            return false;
        }
        const YamlValue* data = find(t_bs->map, "data");
        if (data == nullptr) {
            *why = "T_BS.data: expected a list of 16 numbers";
            return false;
        }
        if (!read_numbers(data, 16, out->calibration.T_BS, "T_BS.data", why)) {
            return false;
        }
    }
    if (const YamlValue* rate = find(root, "rate_hz")) {
        if (!read_number(rate, &out->rate_hz, "rate_hz", why)) {
            return false;
        }
    }
    if (out->rate_hz < 0) {
        *why = "rate_hz: negative";
        return false;
    }
    if (const YamlValue* resolution = find(root, "resolution")) {
        double wh[2] = {0, 0};
        if (!read_numbers(resolution, 2, wh, "resolution", why)) {
            return false;
        }
        constexpr double kMaxSide = 1 << 16;
        if (wh[0] < 0 || wh[1] < 0 || wh[0] > kMaxSide || wh[1] > kMaxSide) {
            *why = "resolution: out of range";
            return false;
        }
        out->width = static_cast<int>(wh[0]);
        out->height = static_cast<int>(wh[1]);
    }
    if (!is_text(find(root, "camera_model"), "pinhole")) {
        *why = "camera_model: only 'pinhole' is supported";
        return false;
    }
    if (const YamlValue* intrinsics = find(root, "intrinsics")) {
        double k[4] = {0, 0, 0, 0};
        if (!read_numbers(intrinsics, 4, k, "intrinsics", why)) {
            return false;
        }
        out->calibration.fx = k[0];
        out->calibration.fy = k[1];
        out->calibration.cx = k[2];
        out->calibration.cy = k[3];
        out->calibration.known = k[0] > 0 && k[1] > 0;
    }
    if (!is_text(find(root, "distortion_model"), "radial-tangential")) {
        *why = "distortion_model: only 'radial-tangential' is supported";
        return false;
    }
    if (const YamlValue* distortion = find(root, "distortion_coefficients")) {
        if (!read_numbers(distortion, 4, out->calibration.distortion, "distortion_coefficients", why)) {
            return false;
        }
    }
    return true;
}

} // namespace

bool parse_sensor_yaml(std::string_view text, const std::string& file_name, SensorInfo* out, std::string* why)
{
    std::string local_why;
    std::string& reason = why != nullptr ? *why : local_why;
    if (text.size() > kMaxSensorYamlBytes) {
        reason = file_name + ": too large for a sensor.yaml";
        return false;
    }
    if (text.find('\0') != std::string_view::npos) {
        reason = file_name + ": contains a NUL byte";
        return false;
    }
    YamlMap root;
    std::string what;
    SensorInfo info;
    if (!yaml::parse(text, &root, &what) || !read_sensor(root, &info, &what)) {
        reason = file_name + ": " + what;
        return false;
    }
    if (out != nullptr) {
        *out = std::move(info);
    }
    return true;
}

std::string format_sensor_yaml(const SensorInfo& info)
{
    std::ostringstream s;
    s.precision(17);
    const auto num = [](double v) {
        char buf[40];
        (void)std::snprintf(buf, sizeof buf, "%.12g", v);
        std::string t = buf;
        // Keep floats recognisable as floats for YAML readers that type by syntax.
        if (t.find_first_of(".eEn") == std::string::npos) {
            t += ".0";
        }
        return t;
    };
    // A plain YAML scalar: letters, digits and a few harmless marks; anything else becomes a space.
    std::string comment;
    for (const char c : info.comment) {
        const bool alnum = (c >= 'a' && c <= 'z') || (c >= 'A' && c <= 'Z') || (c >= '0' && c <= '9');
        const bool mark = c == ' ' || c == '_' || c == '.' || c == '(' || c == ')' || c == '-' || c == '/' || c == '+';
        const char out = (alnum || mark) ? c : ' ';
        if (out == ' ' && (comment.empty() || comment.back() == ' ')) {
            continue;
        }
        comment += out;
    }
    while (!comment.empty() && comment.back() == ' ') {
        comment.pop_back();
    }
    // YAML readers that type by syntax take a scalar that starts with a digit or a sign for a number.
    if (!comment.empty() && !((comment[0] >= 'a' && comment[0] <= 'z') || (comment[0] >= 'A' && comment[0] <= 'Z'))) {
        comment = "camera " + comment;
    }
    s << "# General sensor definitions.\n";
    s << "sensor_type: camera\n";
    s << "comment: " << (comment.empty() ? std::string("ocellus camera") : comment) << "\n\n";
    s << "# Sensor extrinsics wrt. the body-frame.\n";
    s << "T_BS:\n  cols: 4\n  rows: 4\n  data: [";
    for (int i = 0; i < 16; ++i) {
        s << num(info.calibration.T_BS[i]);
        if (i != 15) {
            s << ((i % 4 == 3) ? ",\n         " : ", ");
        }
    }
    s << "]\n\n";
    s << "# Camera specific definitions.\n";
    s << "rate_hz: " << num(info.rate_hz) << "\n";
    s << "resolution: [" << info.width << ", " << info.height << "]\n";
    s << "camera_model: pinhole\n";
    const CameraCalibration& c = info.calibration;
    s << "intrinsics: [" << num(c.fx) << ", " << num(c.fy) << ", " << num(c.cx) << ", " << num(c.cy)
      << "] #fu, fv, cu, cv\n";
    s << "distortion_model: radial-tangential\n";
    s << "distortion_coefficients: [" << num(c.distortion[0]) << ", " << num(c.distortion[1]) << ", "
      << num(c.distortion[2]) << ", " << num(c.distortion[3]) << "]\n";
    return s.str();
}

bool read_text_file(const std::string& path, std::string* text, std::string* why)
{
    return ocellus::read_text_file(path, kMaxTextFileBytes, text, why);
}

} // namespace ocellus::asl
