#pragma once
// The "name=value name=value" text every driver's counters are reported as (the mode reports, the
// systemd STATUS= line, the logs). One builder so that every counter set reads the same way.

#include <cstdint>
#include <initializer_list>
#include <string>
#include <utility>

namespace ocellus {

using CounterField = std::pair<const char*, uint64_t>;

inline std::string format_counter_fields(std::initializer_list<CounterField> fields)
{
    std::string s;
    for (const auto& [name, value] : fields) {
        if (!s.empty()) {
            s += ' ';
        }
        s += name;
        s += '=';
        s += std::to_string(value);
    }
    return s;
}

} // namespace ocellus
