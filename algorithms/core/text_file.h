#pragma once
// Reading a whole (small) file into memory, bounded: configuration, calibration and recording-index
// files are read this way, and a wrong path (a device, a huge log) must give an error, not exhaust
// memory.

#include <cstddef>
#include <string>

namespace ocellus {

// The whole file at `path`, at most max_bytes. False with "<path>: <reason>" in *why (when why is
// not null): it cannot be opened, a read fails (a directory), or it is larger than max_bytes.
bool read_text_file(const std::string& path, std::size_t max_bytes, std::string* text, std::string* why);

} // namespace ocellus
