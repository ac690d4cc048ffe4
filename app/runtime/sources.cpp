#include "runtime/sources.h"

#include "camera/replay_camera.h"
#if OCELLUS_HAVE_LIBCAMERA
#include "camera/libcamera_camera.h"
#endif
#include "camera/v4l2_camera.h"
#include "camera/v4l2_stereo.h"

namespace ocellus {

namespace {

constexpr double kNsPerMs = 1e6;

std::unique_ptr<Camera> open_v4l2(const Config& config, std::string* why)
{
    const CameraConfig& c = config.camera;
    V4l2Options o;
    o.device = c.device;
    o.width = c.width;
    o.height = c.height;
    o.format = c.format;
    o.rate_hz = c.rate_hz;
    o.buffers = c.buffers;
    o.export_dmabuf = c.dmabuf;
    o.mjpg_output = c.mjpg_decode == "GREY" ? PixelFormat::Grey8 : PixelFormat::Bgr8;
    o.backoff = {c.reconnect_initial_ms, c.reconnect_max_ms};
    if (c.format == "BGR3") {
        *why = config.path +
            ": camera.format: BGR3 is a replay format; the v4l2 backend captures GREY, Y16, "
            "YUYV, NV12, MJPG or auto";
        return nullptr;
    }
    std::string reason;
    if (!parse_controls(c.controls, &o.controls, &reason)) {
        *why = config.path + ": camera.controls: " + reason;
        return nullptr;
    }
    if (c.reconnect_max_ms < c.reconnect_initial_ms) {
        *why = config.path + ": camera.reconnect_max_ms: smaller than camera.reconnect_initial_ms";
        return nullptr;
    }
    if (c.stereo == "pair") {
        if (c.device_right.empty()) {
            *why = config.path + ": camera.device_right: camera.stereo = \"pair\" needs the right camera's device";
            return nullptr;
        }
        V4l2Options right = o;
        right.device = c.device_right;
        auto camera = V4l2StereoCamera::open(o, right, static_cast<int64_t>(c.max_skew_ms * kNsPerMs), &reason);
        if (!camera) {
            *why = config.path + ": camera.device: " + reason;
        }
        return camera;
    }
    o.side_by_side = c.stereo == "side_by_side";
    auto camera = V4l2Camera::open(o, &reason);
    if (!camera) {
        *why = config.path + ": camera.device: " + reason;
    }
    return camera;
}

} // namespace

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
    if (c.backend == "v4l2") {
        return open_v4l2(config, why);
    }
#if OCELLUS_HAVE_LIBCAMERA
    if (c.backend == "libcamera") {
        if (c.stereo != "none" || c.format == "Y16" || c.format == "MJPG" || c.format == "BGR3") {
            *why = config.path +
                (c.stereo != "none" ? ": camera.stereo: the libcamera backend captures one camera"
                                    : ": camera.format: the libcamera backend captures GREY, YUYV, NV12 or auto");
            return nullptr;
        }
        LibcameraOptions o;
        o.camera_id = c.libcamera_id;
        o.width = c.width;
        o.height = c.height;
        o.format = c.format;
        o.rate_hz = c.rate_hz;
        o.buffers = c.buffers;
        o.backoff = {c.reconnect_initial_ms, c.reconnect_max_ms};
        std::string reason;
        std::unique_ptr<Camera> camera = open_libcamera_camera(o, &reason);
        if (!camera) {
            *why = config.path + ": camera.libcamera_id: " + reason;
        }
        return camera;
    }
#endif
    *why = config.path + ": camera.backend: the \"" + c.backend + "\" capture backend is not part of this build yet";
    return nullptr;
}

bool replay_is_deterministic(const Config& config)
{
    return config.camera.backend == "replay" && !config.replay.realtime;
}

} // namespace ocellus
