#include "head/head_model.h"

#include <algorithm>
#include <charconv>
#include <cmath>
#include <limits>
#include <numbers>
#include <set>
#include <vector>

namespace ocellus::head {

namespace {

constexpr double kDeg = std::numbers::pi / 180.0;
constexpr double kMm = 1e-3;
constexpr int kMaxNode = 127;

constexpr std::array<const char*, kAxisCount> kNames = {"neck_pan", "neck_tilt", "neck_swing", "left_pan", "left_tilt",
    "right_pan", "right_tilt", "baseline", "left_oca", "right_oca", "left_zoom", "left_focus", "left_iris",
    "right_zoom", "right_focus", "right_iris"};

// Unit of the text form per kind: degrees, millimetres, normalised.
double text_scale(AxisKind k)
{
    switch (k) {
    case AxisKind::Rotary: return kDeg;
    case AxisKind::Linear: return kMm;
    case AxisKind::Lens: break;
    }
    return 1.0;
}

std::string_view trim(std::string_view s)
{
    while (!s.empty() && (s.front() == ' ' || s.front() == '\t' || s.front() == '\n' || s.front() == '\r')) {
        s.remove_prefix(1);
    }
    while (!s.empty() && (s.back() == ' ' || s.back() == '\t' || s.back() == '\n' || s.back() == '\r')) {
        s.remove_suffix(1);
    }
    return s;
}

bool to_double(std::string_view s, double* out)
{
    s = trim(s);
    if (s.empty()) {
        return false;
    }
    const auto [end, ec] = std::from_chars(s.data(), s.data() + s.size(), *out);
    return ec == std::errc() && end == s.data() + s.size() && std::isfinite(*out);
}

std::vector<std::string_view> split(std::string_view s, char sep)
{
    std::vector<std::string_view> out;
    std::size_t start = 0;
    for (std::size_t i = 0; i <= s.size(); ++i) {
        if (i == s.size() || s[i] == sep) {
            out.push_back(s.substr(start, i - start));
            start = i + 1;
        }
    }
    return out;
}

JointSpec rotary(double min_deg, double max_deg, double vmax_degps, double amax_degps2, double precision_deg, int node)
{
    JointSpec j;
    j.present = true;
    j.min = min_deg * kDeg;
    j.max = max_deg * kDeg;
    j.max_velocity = vmax_degps * kDeg;
    j.max_acceleration = amax_degps2 * kDeg;
    j.counts_per_unit = 1.0 / (precision_deg * kDeg);
    j.node = node;
    j.home_position = 0.0;
    return j;
}

JointSpec linear(
    double min_mm, double max_mm, double vmax_mmps, double amax_mmps2, double precision_nm, int node, double home_mm)
{
    JointSpec j;
    j.present = true;
    j.min = min_mm * kMm;
    j.max = max_mm * kMm;
    j.max_velocity = vmax_mmps * kMm;
    j.max_acceleration = amax_mmps2 * kMm;
    j.counts_per_unit = 1.0 / (precision_nm * 1e-9);
    j.node = node;
    j.home_position = home_mm * kMm;
    return j;
}

JointSpec lens(int node)
{
    JointSpec j;
    j.present = true;
    j.min = 0.0;
    j.max = 1.0;
    j.max_velocity = 2.0; // full range in half a second
    j.max_acceleration = 20.0;
    j.counts_per_unit = 10000.0;
    j.node = node;
    j.home_position = 0.0;
    return j;
}

} // namespace

const char* to_string(Axis axis)
{
    const std::size_t i = index(axis);
    return i < kAxisCount ? kNames[i] : "?";
}

bool parse_axis(std::string_view name, Axis* out)
{
    for (std::size_t i = 0; i < kAxisCount; ++i) {
        if (name == kNames[i]) {
            *out = static_cast<Axis>(i);
            return true;
        }
    }
    return false;
}

AxisKind kind(Axis axis)
{
    switch (axis) {
    case Axis::Baseline:
    case Axis::LeftOca:
    case Axis::RightOca: return AxisKind::Linear;
    case Axis::LeftZoom:
    case Axis::LeftFocus:
    case Axis::LeftIris:
    case Axis::RightZoom:
    case Axis::RightFocus:
    case Axis::RightIris: return AxisKind::Lens;
    default: return AxisKind::Rotary;
    }
}

bool JointSpec::valid(std::string* why) const
{
    if (!present) {
        return true;
    }
    if (!(std::isfinite(min) && std::isfinite(max) && min < max)) {
        *why = "the range needs min < max";
        return false;
    }
    if (!(max_velocity > 0 && std::isfinite(max_velocity))) {
        *why = "the maximum velocity must be positive";
        return false;
    }
    if (!(max_acceleration > 0 && std::isfinite(max_acceleration))) {
        *why = "the maximum acceleration must be positive";
        return false;
    }
    if (!(counts_per_unit > 0 && std::isfinite(counts_per_unit))) {
        *why = "the encoder counts per unit must be positive";
        return false;
    }
    const double span_counts = std::max(std::abs(min), std::abs(max)) * counts_per_unit;
    if (span_counts > 2.0e9) {
        *why = "the range does not fit a 32-bit encoder count at this resolution";
        return false;
    }
    if (node < 1 || node > kMaxNode) {
        *why = "the CANopen node id must be 1..127";
        return false;
    }
    if (!(home_position >= min && home_position <= max)) {
        *why = "the home position lies outside the range";
        return false;
    }
    if (home_direction != -1 && home_direction != 1) {
        *why = "the home search direction must be -1 or +1";
        return false;
    }
    return true;
}

double HeadGeometry::oca_centred_m(Axis oca) const
{
    switch (oca) {
    case Axis::LeftOca: return left_oca_centred_m;
    case Axis::RightOca: return right_oca_centred_m;
    default: return std::numeric_limits<double>::quiet_NaN();
    }
}

bool HeadGeometry::valid(std::string* why) const
{
    for (double v : {tilt_forward_m, tilt_up_m, eye_forward_m, eye_up_m, left_oca_centred_m, right_oca_centred_m}) {
        if (!std::isfinite(v) || std::abs(v) > 2.0) {
            *why = "head geometry offsets must be finite and under 2 m";
            return false;
        }
    }
    if (!(default_baseline_m > 0 && default_baseline_m < 2.0)) {
        *why = "the default baseline must be in (0, 2) m";
        return false;
    }
    return true;
}

bool HeadModel::valid(std::string* why) const
{
    if (!geometry.valid(why)) {
        return false;
    }
    std::set<int> nodes;
    for (std::size_t i = 0; i < kAxisCount; ++i) {
        const JointSpec& j = joints[i];
        if (!j.valid(why)) {
            *why = std::string(kNames[i]) + ": " + *why;
            return false;
        }
        if (j.present && !nodes.insert(j.node).second) {
            *why = std::string(kNames[i]) + ": CANopen node " + std::to_string(j.node) + " is used twice";
            return false;
        }
    }
    if (!joints[index(Axis::NeckPan)].present || !joints[index(Axis::NeckTilt)].present) {
        *why = "the head needs at least neck_pan and neck_tilt";
        return false;
    }
    return true;
}

HeadModel isr_head_model()
{
    HeadModel m;
    m.joints[index(Axis::NeckPan)] = rotary(-110, 110, 360, 2000, 0.0036, 1);
    m.joints[index(Axis::NeckTilt)] = rotary(-32, 32, 360, 2000, 0.0036, 2);
    m.joints[index(Axis::NeckSwing)] = rotary(-27.5, 27.5, 360, 2000, 0.0036, 3);
    m.joints[index(Axis::LeftPan)] = rotary(-45, 45, 360, 4000, 0.0036, 4);
    m.joints[index(Axis::LeftTilt)] = rotary(-20, 20, 330, 4000, 0.0031, 5);
    m.joints[index(Axis::RightPan)] = rotary(-45, 45, 360, 4000, 0.0036, 6);
    m.joints[index(Axis::RightTilt)] = rotary(-20, 20, 330, 4000, 0.0031, 7);
    m.joints[index(Axis::Baseline)] = linear(137, 287, 5, 20, 20, 8, 137);
    m.joints[index(Axis::LeftOca)] = linear(0, 80, 1, 5, 8, 9, 0);
    m.joints[index(Axis::RightOca)] = linear(0, 80, 1, 5, 8, 10, 0);
    for (int k = 0; k < 6; ++k) {
        m.joints[index(Axis::LeftZoom) + static_cast<std::size_t>(k)] = lens(11 + k);
    }
    return m;
}

bool parse_joints(std::string_view text, HeadModel* model, std::string* why)
{
    HeadModel out = *model;
    int entry_no = 0;
    for (std::string_view entry : split(text, ';')) {
        entry = trim(entry);
        ++entry_no;
        if (entry.empty()) {
            continue;
        }
        const std::string where = "entry " + std::to_string(entry_no) + " \"" + std::string(entry) + "\"";
        const std::size_t colon = entry.find(':');
        if (colon == std::string_view::npos) {
            *why = where + ": expected name:min,max,vmax,amax,counts[,node[,home_line[,home_pos]]]";
            return false;
        }
        Axis axis;
        const std::string_view name = trim(entry.substr(0, colon));
        if (!parse_axis(name, &axis)) {
            *why = where + ": unknown joint \"" + std::string(name) + "\"";
            return false;
        }
        const std::string_view body = trim(entry.substr(colon + 1));
        JointSpec& j = out.joints[index(axis)];
        if (body == "off") {
            j.present = false;
            continue;
        }
        const std::vector<std::string_view> f = split(body, ',');
        if (f.size() < 5 || f.size() > 8) {
            *why = where + ": expected 5 to 8 comma-separated fields, found " + std::to_string(f.size());
            return false;
        }
        static constexpr std::array<const char*, 5> kField = {"min", "max", "vmax", "amax", "counts"};
        std::array<double, 5> v {};
        for (std::size_t i = 0; i < v.size(); ++i) {
            if (!to_double(f[i], &v[i])) {
                *why = where + ": " + kField[i] + " is not a number";
                return false;
            }
        }
        const double s = text_scale(kind(axis));
        JointSpec nj = j;
        nj.present = true;
        nj.min = v[0] * s;
        nj.max = v[1] * s;
        nj.max_velocity = v[2] * s;
        nj.max_acceleration = v[3] * s;
        nj.counts_per_unit = v[4] / s;
        if (nj.node == 0) {
            nj.node = static_cast<int>(index(axis)) + 1;
        }
        if (f.size() > 5) {
            double node;
            if (!to_double(f[5], &node) || node != std::floor(node)) {
                *why = where + ": node is not an integer";
                return false;
            }
            nj.node = static_cast<int>(std::clamp(node, -1.0, 1000.0));
        }
        if (f.size() > 6) {
            nj.home_line = std::string(trim(f[6]));
        }
        if (f.size() > 7) {
            double home;
            if (!to_double(f[7], &home)) {
                *why = where + ": home_pos is not a number";
                return false;
            }
            nj.home_position = home * s;
        } else if (!(nj.home_position >= nj.min && nj.home_position <= nj.max)) {
            nj.home_position = std::clamp(0.0, nj.min, nj.max);
        }
        if (!nj.valid(why)) {
            *why = where + ": " + *why;
            return false;
        }
        j = nj;
    }
    if (!out.valid(why)) {
        return false;
    }
    *model = out;
    return true;
}

} // namespace ocellus::head
