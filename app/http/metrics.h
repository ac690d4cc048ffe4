#pragma once
// Metrics in the Prometheus text exposition format 0.0.4.
//
// A MetricsRegistry holds families (one name, one # HELP and # TYPE each) of samples that are read
// when /metrics is scraped: a counter or gauge sample is a function returning the current value, so a
// part that already counts something (a camera's CameraCounters, a CAN bus's error counters) exposes
// it by registering a reader, and the registry never holds a copy that could go stale. Histograms
// are owned by the part that records them (Histogram below: fixed buckets, atomic, no allocation
// when observing) and registered by pointer. Register everything before the server starts; reads
// happen on HTTP threads, so readers must be thread-safe.

#include <array>
#include <atomic>
#include <cstdint>
#include <functional>
#include <mutex>
#include <string>
#include <vector>

namespace ocellus {

// A cumulative histogram of seconds with fixed upper bounds; observe() is lock-free and allocation-free.
class Histogram {
public:
    static constexpr std::size_t kBuckets = 14;
    // Upper bounds in seconds, from 50 us to 1 s; +Inf is implied.
    static constexpr std::array<double, kBuckets> kBounds_s = {
        0.00005, 0.0001, 0.00025, 0.0005, 0.001, 0.0025, 0.005, 0.01, 0.025, 0.05, 0.1, 0.25, 0.5, 1.0};

    void observe_ms(double ms);
    // Cumulative counts per bound (then +Inf), the sum in seconds and the count; consistent enough for
    // a scrape (each value is read once, atomically).
    void read(std::array<uint64_t, kBuckets + 1>* cumulative, double* sum_s, uint64_t* count) const;

private:
    std::array<std::atomic<uint64_t>, kBuckets + 1> buckets_ {}; // non-cumulative; last is +Inf
    std::atomic<uint64_t> sum_ns_ {0};
    std::atomic<uint64_t> count_ {0};
};

enum class MetricType { Counter, Gauge, Histogram };

class MetricsRegistry {
public:
    // `labels` is the inside of the braces, already escaped, e.g. `camera="0"`; empty for none.
    // Samples of one name must share its help text and type; the first registration sets them.
    void counter(
        const std::string& name, const std::string& help, const std::string& labels, std::function<uint64_t()> read);
    void gauge(
        const std::string& name, const std::string& help, const std::string& labels, std::function<double()> read);
    void histogram(
        const std::string& name, const std::string& help, const std::string& labels, const Histogram* histogram);

    std::string render() const;
    bool has(const std::string& name) const;

private:
    struct Sample {
        std::string labels;
        std::function<double()> read; // counters and gauges
        const Histogram* histogram = nullptr;
    };
    struct Family {
        std::string name;
        std::string help;
        MetricType type = MetricType::Counter;
        std::vector<Sample> samples;
    };
    Family& family(const std::string& name, const std::string& help, MetricType type);

    mutable std::mutex mutex_;
    std::vector<Family> families_;
};

// Escapes a label value for the exposition format (backslash, double quote, newline).
std::string escape_label_value(const std::string& value);

// Registers ocellus_temperature_celsius{zone,type} for every /sys/class/thermal/thermal_zone*/temp
// under `sysfs_root` that can be read now. Returns how many zones were found.
int register_thermal_zones(MetricsRegistry& registry, const std::string& sysfs_root = "/sys/class/thermal");

} // namespace ocellus
