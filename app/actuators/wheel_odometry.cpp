#include "actuators/wheel_odometry.h"

#include "actuators/wheel_drives.h"
#include "can/socketcan_bus.h"
#include "canopen/cia402.h"

#include <algorithm>
#include <cerrno>
#include <cmath>
#include <cstdio>
#include <numbers>

namespace ocellus {

namespace {
constexpr int64_t kNsPerMs = 1'000'000;
constexpr uint32_t kStandardIdMask = 0x7FF;

std::string hex_id(uint32_t id)
{
    char text[16];
    std::snprintf(text, sizeof text, "0x%03X", id);
    return text;
}
} // namespace

bool WheelOdometryOptions::valid(std::string* why) const
{
    if (left_node < 1 || left_node > 127 || right_node < 1 || right_node > 127) {
        *why = "node ids must be 1..127";
        return false;
    }
    if (left_node == right_node) {
        *why = "the left and right wheel drives have the same node id " + std::to_string(left_node);
        return false;
    }
    if (!(counts_per_rev > 0.0) || !(wheel_radius_m > 0.0) || !(track_m > 0.0) || stale_ns <= 0) {
        *why = "counts per revolution, wheel radius, track and staleness bound must be positive";
        return false;
    }
    return true;
}

WheelOdometryOptions wheel_odometry_options(const Config& config)
{
    WheelOdometryOptions o;
    o.left_node = static_cast<uint8_t>(config.canopen.left_node);
    o.right_node = static_cast<uint8_t>(config.canopen.right_node);
    o.counts_per_rev = config.canopen.counts_per_rev;
    o.wheel_radius_m = config.agv.wheel_radius_m;
    o.track_m = config.agv.track_m;
    o.stale_ns = static_cast<int64_t>(config.canopen.heartbeat_timeout_ms) * kNsPerMs;
    return o;
}

bool WheelOdometry::configure(const Config& config, std::string* why)
{
    const WheelOdometryOptions o = wheel_odometry_options(config);
    if (config.can.backend != "socketcan") {
        *why = "wheel odometry is read from the wheel drives on a real bus: can.backend = \"" + config.can.backend +
            "\" has no drives to listen to; set can.backend = \"socketcan\" and can.interface";
        return false;
    }
    if (!o.valid(why)) {
        *why = "canopen.left_node/right_node, canopen.counts_per_rev, agv.wheel_radius_m/track_m: " + *why;
        return false;
    }
    can::SocketCanOptions so;
    so.interface = config.can.interface;
    so.error_mask = 0; // bus errors are the master's business; a listener only counts its frames
    for (const uint8_t node : {o.left_node, o.right_node}) {
        so.filters.push_back({canopen::default_tpdo2(node).cob_id, kStandardIdMask, false});
    }
    auto bus = std::make_unique<can::SocketCanBus>(so);
    if (bus->open() < 0) {
        *why = "can.interface \"" + config.can.interface + "\": " + bus->last_error();
        return false;
    }
    own_bus_ = std::move(bus);
    return configure(*own_bus_, o, why);
}

bool WheelOdometry::configure(can::CanBus& bus, const WheelOdometryOptions& options, std::string* why)
{
    if (!options.valid(why)) {
        return false;
    }
    options_ = options;
    const uint8_t nodes[2] = {options.left_node, options.right_node};
    const canopen::PdoMapping* mappings[2] = {&options.left_tpdo, &options.right_tpdo};
    for (int w = 0; w < 2; ++w) {
        Wheel& wheel = wheels_[w];
        wheel = Wheel {};
        wheel.tpdo = mappings[w]->cob_id != 0 ? *mappings[w] : canopen::default_tpdo2(nodes[w]);
        std::string reason;
        if (!wheel.tpdo.valid(&reason)) {
            *why = "the velocity TPDO of node " + std::to_string(nodes[w]) + ": " + reason;
            return false;
        }
        wheel.velocity_entry = -1;
        for (int i = 0; i < wheel.tpdo.count; ++i) {
            if (wheel.tpdo.entries[i].index == canopen::od::kVelocityActual && wheel.tpdo.entries[i].bits == 32) {
                wheel.velocity_entry = i;
                break;
            }
        }
        if (wheel.velocity_entry < 0) {
            *why = "the TPDO " + hex_id(wheel.tpdo.cob_id) + " of node " + std::to_string(nodes[w]) +
                " does not map velocity actual (0x606C, 32 bits)";
            return false;
        }
    }
    if (wheels_[0].tpdo.cob_id == wheels_[1].tpdo.cob_id) {
        *why = "both wheels' velocity TPDOs use " + hex_id(wheels_[0].tpdo.cob_id);
        return false;
    }
    bus_ = &bus;
    last_sample_ns_ = INT64_MIN;
    counters_ = WheelOdometryCounters {};
    last_error_.clear();
    return true;
}

void WheelOdometry::on_velocity(int wheel, double radps, int64_t t_ns, std::vector<OdometrySample>* out)
{
    wheels_[wheel].radps = radps;
    wheels_[wheel].t_ns = t_ns;
    const Wheel& other = wheels_[1 - wheel];
    if (other.t_ns == INT64_MIN || t_ns - other.t_ns > options_.stale_ns) {
        ++counters_.stale;
        return;
    }
    // Receive times of frames read in one poll can tie or, across the realtime-to-monotonic move,
    // step back by a microsecond: samples stay in time order.
    const int64_t t = std::max(t_ns, last_sample_ns_ == INT64_MIN ? t_ns : last_sample_ns_ + 1);
    last_sample_ns_ = t;
    const WheelSpeeds speeds {wheels_[0].radps, wheels_[1].radps};
    out->push_back(body_speeds(t, speeds, options_.wheel_radius_m, options_.track_m));
    ++counters_.samples;
}

int WheelOdometry::poll(std::vector<OdometrySample>* out)
{
    if (!bus_) {
        last_error_ = "not configured";
        return -EINVAL;
    }
    const std::size_t before = out->size();
    const int64_t mono_now = can::monotonic_ns();
    const int64_t realtime_minus_mono = can::realtime_ns() - mono_now;
    const double radps_per_count = 2.0 * std::numbers::pi / options_.counts_per_rev;
    can::CanFrame frame;
    for (;;) {
        const int rc = bus_->receive(frame);
        if (rc == -EAGAIN) {
            break;
        }
        if (rc < 0) {
            last_error_ = bus_->name() + ": " + bus_->last_error();
            return rc;
        }
        if (frame.error || frame.extended || frame.rtr) {
            continue;
        }
        ++counters_.frames;
        for (int w = 0; w < 2; ++w) {
            Wheel& wheel = wheels_[w];
            if (frame.id != wheel.tpdo.cob_id) {
                continue;
            }
            uint32_t values[canopen::PdoMapping::kMaxEntries] {};
            if (canopen::unpack_pdo(wheel.tpdo, frame, values) < 0) {
                ++counters_.bad;
                break;
            }
            ++(w == 0 ? counters_.left : counters_.right);
            const int32_t counts = static_cast<int32_t>(values[wheel.velocity_entry]);
            const int64_t t = frame.t_ns > 0 ? std::min(frame.t_ns - realtime_minus_mono, mono_now) : mono_now;
            on_velocity(w, counts * radps_per_count, t, out);
            break;
        }
    }
    return static_cast<int>(out->size() - before);
}

bool WheelOdometry::fresh(int64_t t_ns) const
{
    return staleness(t_ns).empty();
}

std::string WheelOdometry::staleness(int64_t t_ns) const
{
    const uint8_t nodes[2] = {options_.left_node, options_.right_node};
    for (int w = 0; w < 2; ++w) {
        const Wheel& wheel = wheels_[w];
        const bool never = wheel.t_ns == INT64_MIN;
        if (!never && t_ns - wheel.t_ns <= options_.stale_ns) {
            continue; // fresh: no text to build (this runs on every frame)
        }
        const std::string what =
            "no velocity TPDO from node " + std::to_string(nodes[w]) + " (" + hex_id(wheel.tpdo.cob_id) + ")";
        return never ? what + " yet" : what + " for " + std::to_string((t_ns - wheel.t_ns) / kNsPerMs) + " ms";
    }
    return {};
}

nlohmann::json WheelOdometry::report() const
{
    return {{"interface", bus_ ? bus_->name() : ""}, {"left_cob_id", wheels_[0].tpdo.cob_id},
        {"right_cob_id", wheels_[1].tpdo.cob_id}, {"frames", counters_.frames}, {"left_tpdos", counters_.left},
        {"right_tpdos", counters_.right}, {"bad_tpdos", counters_.bad}, {"samples", counters_.samples},
        {"stale", counters_.stale}};
}

} // namespace ocellus
