// Fuzz target for the configuration parser: any bytes, as the text of a config file, must give either
// a Config or a list of errors; never a crash, a hang, a leak or an escaped exception.

#include "config/config.h"

#include <cstddef>
#include <cstdint>
#include <string>
#include <string_view>
#include <vector>

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size)
{
    const std::string_view text(reinterpret_cast<const char*>(data), size);
    ocellus::Config config;
    std::vector<ocellus::ConfigError> errors;
    // A name with a folder, so relative paths in the input go through path resolution.
    const bool ok = ocellus::parse_config(text, "/etc/ocellus/fuzz.toml", &config, &errors);
    // Success and errors exclude each other; an error always has a message.
    if (ok != errors.empty())
        __builtin_trap();
    for (const ocellus::ConfigError& e : errors) {
        if (e.message.empty() || e.to_string().empty())
            __builtin_trap();
    }
    return 0;
}
