#pragma once
// Command-line and key-file values of the host tools.

#include <cstdlib>
#include <string>

namespace ocellus::tools {

// A whole number in [lo, hi], the whole of `s` (strtol's leading blanks allowed); false otherwise.
inline bool parse_int(const std::string& s, int lo, int hi, int* out)
{
    char* end = nullptr;
    const long v = std::strtol(s.c_str(), &end, 10);
    if (end == s.c_str() || *end != '\0' || v < lo || v > hi) {
        return false;
    }
    *out = static_cast<int>(v);
    return true;
}

} // namespace ocellus::tools
