#pragma once
// The registry of pipeline modes.

#include "runtime/pipeline.h"

#include <memory>
#include <string>

namespace ocellus {

// The processor for `mode`, or nullptr with a reason when this build has no such mode.
std::unique_ptr<ModeProcessor> make_processor(const std::string& mode, std::string* why);

// Modes this build can run, for `ocellus version`.
const char* available_modes();

} // namespace ocellus
