#include "runtime/sources.h"

#include "camera/replay_camera.h"

namespace ocellus {

std::unique_ptr<Camera> open_camera(const Config& config, std::string* why)
{
    const CameraConfig& c = config.camera;
    if (c.backend == "replay") {
        if (c.input.empty()) {
            *why = config.path +
                ": camera.input: the replay backend needs an input (ASL folder, video file or "
                "image-pair folder)";
            return nullptr;
        }
        ReplayOptions options;
        options.input = c.input;
        options.realtime = config.replay.realtime;
        options.loop = config.replay.loop;
        options.max_frames = config.replay.max_frames;
        options.skip_corrupt = config.replay.on_error == "skip";
        options.preload = config.replay.preload;
        options.buffers = c.buffers;
        options.rate_hz = c.rate_hz;
        std::string reason;
        std::unique_ptr<Camera> camera = open_replay_camera(options, &reason);
        if (!camera) {
            *why = config.path + ": camera.input: " + reason;
        }
        return camera;
    }
    *why = config.path + ": camera.backend: the \"" + c.backend + "\" capture backend is not part of this build yet";
    return nullptr;
}

bool replay_is_deterministic(const Config& config)
{
    return config.camera.backend == "replay" && !config.replay.realtime;
}

} // namespace ocellus
