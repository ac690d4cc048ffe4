#pragma once
// Line-by-line reading of text files held in memory (indexes, YAML).

#include <string_view>

namespace ocellus {

// Calls `visit(line, line_no)` for every line of `text` (without its '\n', numbered from 1) until it
// returns false.
template <typename Visit>
void for_each_line(std::string_view text, Visit visit)
{
    int line_no = 0;
    std::size_t pos = 0;
    while (pos < text.size()) {
        std::size_t eol = text.find('\n', pos);
        if (eol == std::string_view::npos) {
            eol = text.size();
        }
        const std::string_view line = text.substr(pos, eol - pos);
        pos = eol + 1;
        if (!visit(line, ++line_no)) {
            return;
        }
    }
}

} // namespace ocellus
