// Unit tests of the operator surface's parts that need no server: the Prometheus exposition, the
// latency histogram, thermal zones, the constant-time token comparison and the embedded assets.

#include "http/assets.h"
#include "http/metrics.h"
#include "http/surface.h"

#include <doctest/doctest.h>

#include <filesystem>
#include <fstream>
#include <sstream>
#include <string>
#include <unistd.h>

using namespace ocellus;

namespace {
std::vector<std::string> lines_of(const std::string& text)
{
    std::vector<std::string> out;
    std::istringstream in(text);
    for (std::string line; std::getline(in, line);) {
        out.push_back(line);
    }
    return out;
}

bool contains_line(const std::string& text, const std::string& line)
{
    for (const std::string& l : lines_of(text)) {
        if (l == line) {
            return true;
        }
    }
    return false;
}
} // namespace

TEST_CASE("metrics: counters and gauges render with HELP and TYPE once per family")
{
    MetricsRegistry r;
    uint64_t frames = 41;
    r.counter("ocellus_frames_total", "Frames.", "", [&] { return frames; });
    r.counter("ocellus_drops_total", "Drops by where.", "where=\"queue\"", [] { return uint64_t {3}; });
    r.counter("ocellus_drops_total", "ignored", "where=\"camera\"", [] { return uint64_t {0}; });
    r.gauge("ocellus_fps", "Frames per second.", "", [] { return 29.5; });
    frames = 42; // read at render time, not at registration
    const std::string text = r.render();
    CHECK(contains_line(text, "# HELP ocellus_frames_total Frames."));
    CHECK(contains_line(text, "# TYPE ocellus_frames_total counter"));
    CHECK(contains_line(text, "ocellus_frames_total 42"));
    CHECK(contains_line(text, "ocellus_drops_total{where=\"queue\"} 3"));
    CHECK(contains_line(text, "ocellus_drops_total{where=\"camera\"} 0"));
    CHECK(contains_line(text, "# TYPE ocellus_fps gauge"));
    CHECK(contains_line(text, "ocellus_fps 29.5"));
    int help_lines = 0;
    for (const std::string& l : lines_of(text)) {
        help_lines += l.rfind("# HELP ocellus_drops_total", 0) == 0 ? 1 : 0;
    }
    CHECK(help_lines == 1);
    CHECK(r.has("ocellus_fps"));
    CHECK_FALSE(r.has("ocellus_nothing"));
    CHECK_THROWS(r.gauge("ocellus_frames_total", "x", "", [] { return 1.0; }));
}

TEST_CASE("metrics: a histogram is cumulative, with +Inf equal to the count")
{
    struct Case {
        std::vector<double> ms;
        std::string bucket_1ms; // cumulative count at le="0.001"
        std::string inf;
        std::string sum;
    };
    const Case cases[] = {
        {{}, "0", "0", "0"},
        {{0.01, 0.5, 1.0, 3.0, 2000.0}, "3", "5", "2.00451"},
        {{1.0000001}, "0", "1", "0.001"},
    };
    for (const Case& c : cases) {
        Histogram h;
        for (double ms : c.ms) {
            h.observe_ms(ms);
        }
        MetricsRegistry r;
        r.histogram("ocellus_stage_latency_seconds", "Latency.", "stage=\"frame\"", &h);
        const std::string text = r.render();
        CAPTURE(text);
        CHECK(contains_line(text, "# TYPE ocellus_stage_latency_seconds histogram"));
        CHECK(
            contains_line(text, "ocellus_stage_latency_seconds_bucket{stage=\"frame\",le=\"0.001\"} " + c.bucket_1ms));
        CHECK(contains_line(text, "ocellus_stage_latency_seconds_bucket{stage=\"frame\",le=\"+Inf\"} " + c.inf));
        CHECK(contains_line(text, "ocellus_stage_latency_seconds_count{stage=\"frame\"} " + c.inf));
        bool sum_found = false;
        for (const std::string& l : lines_of(text)) {
            if (l.rfind("ocellus_stage_latency_seconds_sum{stage=\"frame\"} ", 0) == 0) {
                sum_found = true;
                CHECK(std::stod(l.substr(l.rfind(' ') + 1)) == doctest::Approx(std::stod(c.sum)).epsilon(1e-3));
            }
        }
        CHECK(sum_found);
        // Buckets never decrease.
        double previous = -1;
        for (const std::string& l : lines_of(text)) {
            if (l.find("_bucket{") != std::string::npos) {
                const double v = std::stod(l.substr(l.rfind(' ') + 1));
                CHECK(v >= previous);
                previous = v;
            }
        }
    }
}

TEST_CASE("metrics: label values are escaped")
{
    CHECK(escape_label_value("plain") == "plain");
    CHECK(escape_label_value("a\"b") == "a\\\"b");
    CHECK(escape_label_value("a\\b") == "a\\\\b");
    CHECK(escape_label_value("a\nb") == "a\\nb");
}

TEST_CASE("metrics: thermal zones are found and read at scrape time")
{
    const auto root = std::filesystem::temp_directory_path() / ("ocellus-thermal-" + std::to_string(::getpid()));
    std::filesystem::remove_all(root);
    std::filesystem::create_directories(root / "thermal_zone0");
    std::filesystem::create_directories(root / "thermal_zone1");
    std::filesystem::create_directories(root / "cooling_device0");
    std::ofstream(root / "thermal_zone0" / "temp") << "45123\n";
    std::ofstream(root / "thermal_zone0" / "type") << "cpu-thermal\n";
    // thermal_zone1 has no readable temp: left out.
    MetricsRegistry r;
    CHECK(register_thermal_zones(r, root.string()) == 1);
    CHECK(contains_line(r.render(), "ocellus_temperature_celsius{zone=\"thermal_zone0\",type=\"cpu-thermal\"} 45.123"));
    std::ofstream(root / "thermal_zone0" / "temp") << "50000\n";
    CHECK(contains_line(r.render(), "ocellus_temperature_celsius{zone=\"thermal_zone0\",type=\"cpu-thermal\"} 50"));
    MetricsRegistry none;
    CHECK(register_thermal_zones(none, (root / "missing").string()) == 0);
    CHECK_FALSE(none.has("ocellus_temperature_celsius"));
    std::filesystem::remove_all(root);
}

TEST_CASE("token comparison")
{
    struct Case {
        const char* given;
        const char* expected;
        bool equal;
    };
    const Case cases[] = {
        {"s3cret", "s3cret", true},
        {"s3cre", "s3cret", false},
        {"s3cret!", "s3cret", false},
        {"S3cret", "s3cret", false},
        {"", "s3cret", false},
        {"s3cret\0", "s3cret", true}, // a C string: the NUL ends it
        {"", "", true},
    };
    for (const Case& c : cases) {
        CAPTURE(c.given);
        CHECK(secrets_equal(c.given, c.expected) == c.equal);
    }
    CHECK_FALSE(secrets_equal(std::string("s3cret\0", 7), "s3cret"));
}

TEST_CASE("the status page is embedded")
{
    bool index = false;
    bool script = false;
    for (std::size_t i = 0; i < kEmbeddedAssetCount; ++i) {
        const EmbeddedAsset& a = kEmbeddedAssets[i];
        CHECK(!a.data.empty());
        if (a.path == "/index.html") {
            index = a.content_type.rfind("text/html", 0) == 0 && a.data.find("/app.js") != std::string_view::npos;
        }
        if (a.path == "/app.js") {
            script = a.data.find("/api/status") != std::string_view::npos;
        }
        // Nothing is fetched from elsewhere.
        CHECK(a.data.find("http://") == std::string_view::npos);
        CHECK(a.data.find("https://") == std::string_view::npos);
    }
    CHECK(index);
    CHECK(script);
}
