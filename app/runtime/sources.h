#pragma once
// Opens the camera a configuration asks for.

#include "camera/camera.h"
#include "config/config.h"

#include <memory>
#include <string>

namespace ocellus {

// nullptr with a reason naming the config key and the device or path at fault.
std::unique_ptr<Camera> open_camera(const Config& config, std::string* why);

// Replay as fast as possible: every frame is processed and slow stages run deterministically.
bool replay_is_deterministic(const Config& config);

} // namespace ocellus
