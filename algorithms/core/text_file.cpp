#include "core/text_file.h"

#include <cerrno>
#include <cstdio>
#include <system_error>

namespace ocellus {

bool read_text_file(const std::string& path, std::size_t max_bytes, std::string* text, std::string* why)
{
    const auto fail = [&](const std::string& reason) {
        if (why != nullptr) {
            *why = path + ": " + reason;
        }
        return false;
    };
    errno = 0;
    std::FILE* f = std::fopen(path.c_str(), "rb");
    if (f == nullptr) {
        return fail(std::generic_category().message(errno));
    }
    text->clear();
    char buf[1 << 14];
    std::size_t n = 0;
    bool too_large = false;
    while ((n = std::fread(buf, 1, sizeof buf, f)) > 0) {
        if (text->size() + n > max_bytes) {
            too_large = true;
            break;
        }
        text->append(buf, n);
    }
    const bool failed = std::ferror(f) != 0;
    const int read_errno = errno;
    (void)std::fclose(f);
    if (failed) {
        return fail(read_errno != 0 ? "read error (" + std::generic_category().message(read_errno) + ")" : "read error");
    }
    if (too_large) {
        return fail("larger than " + std::to_string(max_bytes) + " bytes");
    }
    return true;
}

} // namespace ocellus
