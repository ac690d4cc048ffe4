#include "camera/camera.h"

namespace ocellus {

const char* to_string(DeviceState state)
{
    switch (state) {
    case DeviceState::Closed: return "closed";
    case DeviceState::Configured: return "configured";
    case DeviceState::Streaming: return "streaming";
    case DeviceState::Faulted: return "faulted";
    }
    return "?";
}

} // namespace ocellus
