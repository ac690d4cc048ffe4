// Fuzz target of the ASL recording parsers: cam<N>/data.csv, odometry.csv, gpio.csv and sensor.yaml.
// Each parser must return (rows, problems) for any bytes without crashing, leaking or tripping a
// sanitizer; the invariants below are what the replay camera relies on.
#include "recording/asl.h"

#include <cstddef>
#include <cstdint>
#include <cstdlib>
#include <string>
#include <string_view>

using namespace ocellus::asl;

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

    for (const ParsePolicy policy : {ParsePolicy::SkipBad, ParsePolicy::StopAtFirst}) {
        const IndexFile index = parse_index(text, "cam0/data.csv", policy);
        for (std::size_t i = 0; i < index.entries.size(); ++i) {
            const IndexEntry& e = index.entries[i];
            check(e.t_ns >= 0 && e.line >= 1 && !e.filename.empty());
            check(e.filename.find('/') == std::string::npos && e.filename != "..");
            check(i == 0 || e.t_ns > index.entries[i - 1].t_ns);
        }
        for (const Problem& p : index.problems) {
            check(p.line >= 1 && !p.message.empty());
        }
        check(policy == ParsePolicy::SkipBad || index.problems.size() <= 1);

        const OdometryFile odometry = parse_odometry(text, "odometry.csv", policy);
        check(odometry.lines.size() == odometry.samples.size());
        for (std::size_t i = 1; i < odometry.samples.size(); ++i) {
            check(odometry.samples[i].t_ns > odometry.samples[i - 1].t_ns);
        }

        const GpioFile gpio = parse_gpio(text, "gpio.csv", policy);
        for (const GpioEvent& e : gpio.events) {
            check(e.value == 0 || e.value == 1);
            check(e.line >= 0);
        }
    }

    // A row parsed and formatted again parses to the same row.
    IndexEntry entry;
    std::string why;
    if (parse_index_line(text, &entry, &why) == LineKind::Row) {
        IndexEntry again;
        const std::string line = format_index_line(entry.t_ns, entry.filename);
        check(parse_index_line(std::string_view(line).substr(0, line.size() - 1), &again, &why) == LineKind::Row);
        check(again.t_ns == entry.t_ns);
    }

    SensorInfo sensor;
    if (parse_sensor_yaml(text, "cam0/sensor.yaml", &sensor, &why)) {
        SensorInfo again;
        check(parse_sensor_yaml(format_sensor_yaml(sensor), "again.yaml", &again, &why));
        check(again.width == sensor.width && again.height == sensor.height);
    }
    return 0;
}
