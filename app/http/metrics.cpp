#include "http/metrics.h"

#include <algorithm>
#include <cinttypes>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <stdexcept>

namespace ocellus {

namespace {
constexpr double kNsPerMs = 1e6;
constexpr double kNsPerS = 1e9;
constexpr double kMsPerS = 1e3;
constexpr double kMilliDegreesPerDegree = 1000.0;

const char* type_name(MetricType type)
{
    switch (type) {
    case MetricType::Counter: return "counter";
    case MetricType::Gauge: return "gauge";
    case MetricType::Histogram: return "histogram";
    }
    return "untyped";
}

// Prometheus floats: integers without a fraction, others with enough digits, and the special values.
void append_value(std::string* out, double v)
{
    char text[40];
    if (std::isnan(v)) {
        out->append("NaN");
        return;
    }
    if (std::isinf(v)) {
        out->append(v > 0 ? "+Inf" : "-Inf");
        return;
    }
    // The shortest of 15..17 significant digits that reads back as the same double.
    for (int digits = 15; digits <= 17; ++digits) {
        std::snprintf(text, sizeof text, "%.*g", digits, v);
        if (std::strtod(text, nullptr) == v) {
            break;
        }
    }
    out->append(text);
}

void append_sample(std::string* out, const std::string& name, const std::string& labels, double v)
{
    out->append(name);
    if (!labels.empty()) {
        out->push_back('{');
        out->append(labels);
        out->push_back('}');
    }
    out->push_back(' ');
    append_value(out, v);
    out->push_back('\n');
}

// HELP text escapes backslash and newline only.
std::string escape_help(const std::string& help)
{
    std::string out;
    for (char c : help) {
        if (c == '\\') {
            out += "\\\\";
        } else if (c == '\n') {
            out += "\\n";
        } else {
            out += c;
        }
    }
    return out;
}
} // namespace

void Histogram::observe_ms(double ms)
{
    const double s = ms / kMsPerS;
    std::size_t i = 0;
    while (i < kBuckets && s > kBounds_s[i]) {
        ++i;
    }
    buckets_[i].fetch_add(1, std::memory_order_relaxed);
    sum_ns_.fetch_add(static_cast<uint64_t>(std::max(0.0, ms) * kNsPerMs), std::memory_order_relaxed);
    count_.fetch_add(1, std::memory_order_relaxed);
}

void Histogram::read(std::array<uint64_t, kBuckets + 1>* cumulative, double* sum_s, uint64_t* count) const
{
    uint64_t total = 0;
    for (std::size_t i = 0; i <= kBuckets; ++i) {
        total += buckets_[i].load(std::memory_order_relaxed);
        (*cumulative)[i] = total;
    }
    // The count is the +Inf bucket, so that a scrape never shows count != bucket{le="+Inf"}.
    *count = total;
    *sum_s = static_cast<double>(sum_ns_.load(std::memory_order_relaxed)) / kNsPerS;
}

MetricsRegistry::Family& MetricsRegistry::family(const std::string& name, const std::string& help, MetricType type)
{
    for (Family& f : families_) {
        if (f.name == name) {
            if (f.type != type) {
                throw std::logic_error("metric " + name + " registered with two types");
            }
            return f;
        }
    }
    families_.push_back({name, help, type, {}});
    return families_.back();
}

void MetricsRegistry::counter(
    const std::string& name, const std::string& help, const std::string& labels, std::function<uint64_t()> read)
{
    std::lock_guard lock(mutex_);
    family(name, help, MetricType::Counter)
        .samples.push_back({labels, [r = std::move(read)] { return static_cast<double>(r()); }, nullptr});
}

void MetricsRegistry::gauge(
    const std::string& name, const std::string& help, const std::string& labels, std::function<double()> read)
{
    std::lock_guard lock(mutex_);
    family(name, help, MetricType::Gauge).samples.push_back({labels, std::move(read), nullptr});
}

void MetricsRegistry::histogram(
    const std::string& name, const std::string& help, const std::string& labels, const Histogram* histogram)
{
    std::lock_guard lock(mutex_);
    family(name, help, MetricType::Histogram).samples.push_back({labels, {}, histogram});
}

bool MetricsRegistry::has(const std::string& name) const
{
    std::lock_guard lock(mutex_);
    return std::any_of(families_.begin(), families_.end(), [&](const Family& f) { return f.name == name; });
}

std::string MetricsRegistry::render() const
{
    std::lock_guard lock(mutex_);
    std::string out;
    out.reserve(families_.size() * 256);
    for (const Family& f : families_) {
        out += "# HELP " + f.name + " " + escape_help(f.help) + "\n";
        out += "# TYPE " + f.name + " " + type_name(f.type) + "\n";
        for (const Sample& s : f.samples) {
            if (f.type != MetricType::Histogram) {
                append_sample(&out, f.name, s.labels, s.read());
                continue;
            }
            std::array<uint64_t, Histogram::kBuckets + 1> cumulative {};
            double sum_s = 0.0;
            uint64_t count = 0;
            s.histogram->read(&cumulative, &sum_s, &count);
            const std::string prefix = s.labels.empty() ? std::string() : s.labels + ",";
            char le[40];
            for (std::size_t i = 0; i < Histogram::kBuckets; ++i) {
                std::snprintf(le, sizeof le, "le=\"%g\"", Histogram::kBounds_s[i]);
                append_sample(&out, f.name + "_bucket", prefix + le, static_cast<double>(cumulative[i]));
            }
            append_sample(
                &out, f.name + "_bucket", prefix + "le=\"+Inf\"", static_cast<double>(cumulative[Histogram::kBuckets]));
            append_sample(&out, f.name + "_sum", s.labels, sum_s);
            append_sample(&out, f.name + "_count", s.labels, static_cast<double>(count));
        }
    }
    return out;
}

std::string escape_label_value(const std::string& value)
{
    std::string out;
    for (char c : value) {
        if (c == '\\') {
            out += "\\\\";
        } else if (c == '"') {
            out += "\\\"";
        } else if (c == '\n') {
            out += "\\n";
        } else {
            out += c;
        }
    }
    return out;
}

namespace {
bool read_line(const std::filesystem::path& path, std::string* out)
{
    std::ifstream in(path);
    return static_cast<bool>(std::getline(in, *out));
}

bool read_millidegrees(const std::filesystem::path& path, double* celsius)
{
    std::string text;
    if (!read_line(path, &text)) {
        return false;
    }
    char* end = nullptr;
    const long long v = std::strtoll(text.c_str(), &end, 10);
    if (end == text.c_str()) {
        return false;
    }
    *celsius = static_cast<double>(v) / kMilliDegreesPerDegree;
    return true;
}
} // namespace

int register_thermal_zones(MetricsRegistry& registry, const std::string& sysfs_root)
{
    std::error_code ec;
    std::vector<std::filesystem::path> zones;
    for (const auto& entry : std::filesystem::directory_iterator(sysfs_root, ec)) {
        const std::string name = entry.path().filename().string();
        if (name.rfind("thermal_zone", 0) == 0) {
            zones.push_back(entry.path());
        }
    }
    std::sort(zones.begin(), zones.end());
    int found = 0;
    for (const auto& zone : zones) {
        double celsius = 0.0;
        if (!read_millidegrees(zone / "temp", &celsius)) {
            continue; // some zones refuse reads (e.g. when the sensor is off); leave them out
        }
        std::string type;
        if (!read_line(zone / "type", &type)) {
            type = "unknown";
        }
        const std::string labels =
            "zone=\"" + escape_label_value(zone.filename().string()) + "\",type=\"" + escape_label_value(type) + "\"";
        registry.gauge("ocellus_temperature_celsius", "Temperature of a thermal zone of the board.", labels,
            [path = zone / "temp"] {
                double c = 0.0;
                return read_millidegrees(path, &c) ? c : std::nan("");
            });
        ++found;
    }
    return found;
}

} // namespace ocellus
