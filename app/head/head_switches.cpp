#include "head/head_switches.h"

#include <string>
#include <vector>

namespace ocellus {

namespace {
using head::Axis;

std::string_view trim(std::string_view s)
{
    while (!s.empty() && (s.front() == ' ' || s.front() == '\t')) {
        s.remove_prefix(1);
    }
    while (!s.empty() && (s.back() == ' ' || s.back() == '\t')) {
        s.remove_suffix(1);
    }
    return s;
}

std::string line_or_none(std::string_view spec)
{
    spec = trim(spec);
    return spec == "-" ? std::string() : std::string(spec);
}

} // namespace

bool parse_switch_lines(const head::HeadModel& model, std::string_view limit_lines, HeadSwitchMap* out, std::string* why)
{
    HeadSwitchMap map {};
    for (std::size_t i = 0; i < head::kAxisCount; ++i) {
        if (model.joints[i].present) {
            map[i].home = model.joints[i].home_line;
        }
    }
    int entry_no = 0;
    std::size_t start = 0;
    while (start <= limit_lines.size()) {
        const std::size_t end = std::min(limit_lines.find(';', start), limit_lines.size());
        const std::string_view entry = trim(limit_lines.substr(start, end - start));
        start = end + 1;
        ++entry_no;
        if (entry.empty()) {
            continue;
        }
        const std::string where = "head.limit_lines entry " + std::to_string(entry_no) + " \"" + std::string(entry) + "\"";
        const std::size_t colon = entry.find(':');
        const std::size_t comma = entry.find(',', colon == std::string_view::npos ? 0 : colon);
        if (colon == std::string_view::npos || comma == std::string_view::npos ||
            entry.find(',', comma + 1) != std::string_view::npos) {
            *why = where + ": expected joint:negative_line,positive_line (\"-\" for none)";
            return false;
        }
        Axis axis;
        if (!head::parse_axis(trim(entry.substr(0, colon)), &axis)) {
            *why = where + ": unknown joint";
            return false;
        }
        if (!model.joint(axis).present) {
            *why = where + ": the head has no " + head::to_string(axis) + " joint";
            return false;
        }
        HeadSwitchLines& s = map[head::index(axis)];
        if (!s.limit_negative.empty() || !s.limit_positive.empty()) {
            *why = where + ": " + head::to_string(axis) + " is listed twice";
            return false;
        }
        s.limit_negative = line_or_none(entry.substr(colon + 1, comma - colon - 1));
        s.limit_positive = line_or_none(entry.substr(comma + 1));
        if (s.limit_negative.empty() && s.limit_positive.empty()) {
            *why = where + ": names no line";
            return false;
        }
    }
    *out = map;
    return true;
}

bool HeadSwitches::configure(const HeadSwitchMap& map, const HeadSwitchesOptions& options, std::string* why)
{
    lines_.reset();
    indices_ = {};
    levels_ = {};
    GpioOptions go;
    go.chip = options.chip;
    std::vector<std::pair<int*, std::string>> wanted;
    for (std::size_t i = 0; i < head::kAxisCount; ++i) {
        const std::string joint = head::to_string(static_cast<Axis>(i));
        const std::pair<const std::string*, std::string> specs[] = {{&map[i].home, joint + "_home"},
            {&map[i].limit_negative, joint + "_limit_negative"}, {&map[i].limit_positive, joint + "_limit_positive"}};
        for (const auto& [line, name] : specs) {
            if (line->empty()) {
                continue;
            }
            LineConfig c;
            c.name = name;
            c.line = *line;
            c.direction = LineDirection::Input;
            c.active_low = options.active_low;
            c.debounce = DebounceMode::Stable;
            c.debounce_ns = options.debounce_ns;
            go.lines.push_back(c);
        }
    }
    if (go.lines.empty()) {
        return true;
    }
    if (!valid(go, why)) {
        *why = "head switches: " + *why;
        return false;
    }
    if (open_gpio_lines(options.backend, go, lines_, why) < 0) {
        *why = "head switches on " + options.backend + " " + options.chip + ": " + *why;
        lines_.reset();
        return false;
    }
    for (std::size_t i = 0; i < head::kAxisCount; ++i) {
        const std::string joint = head::to_string(static_cast<Axis>(i));
        indices_[i].home = map[i].home.empty() ? -1 : lines_->find(joint + "_home");
        indices_[i].limit_negative = map[i].limit_negative.empty() ? -1 : lines_->find(joint + "_limit_negative");
        indices_[i].limit_positive = map[i].limit_positive.empty() ? -1 : lines_->find(joint + "_limit_positive");
    }
    return true;
}

int HeadSwitches::poll(HeadDrives& drives)
{
    if (!lines_) {
        return 0;
    }
    GpioEvent ev;
    while (lines_->wait(ev, 0) == 0) {
        // The levels are read below; the events only advance the debouncing.
    }
    int rc = 0;
    const auto read = [&](int index, bool* level) {
        if (index < 0) {
            return;
        }
        bool active = false;
        const int r = lines_->get(index, active);
        if (r < 0) {
            ++read_errors_;
            rc = rc < 0 ? rc : r;
            return; // keep the last good level
        }
        *level = active;
    };
    for (std::size_t i = 0; i < head::kAxisCount; ++i) {
        SwitchLevels& s = levels_[i];
        read(indices_[i].home, &s.home);
        read(indices_[i].limit_negative, &s.limit_negative);
        read(indices_[i].limit_positive, &s.limit_positive);
        if (indices_[i].home >= 0 || indices_[i].limit_negative >= 0 || indices_[i].limit_positive >= 0) {
            drives.set_switches(static_cast<Axis>(i), s);
        }
    }
    return rc;
}

} // namespace ocellus
