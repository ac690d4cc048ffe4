#pragma once
// `ocellus record`: capture from the configured camera into an ASL recording.

#include "config/config.h"
#include "runtime/notify.h"

#include <cstdint>
#include <string>

namespace ocellus {

struct RecordResult {
    bool ok = true;
    std::string error;
    uint64_t frames_written = 0;
};

// Records until `frames` captures are written (0: until the input ends or a stop is requested).
RecordResult run_record(const Config& config, const std::string& output, int64_t frames, Notifier& notifier);

} // namespace ocellus
