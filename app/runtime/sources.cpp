#include "runtime/sources.h"

#include "camera/replay_camera.h"
#if OCELLUS_HAVE_LIBCAMERA
#include "camera/libcamera_camera.h"
#endif
#include "camera/v4l2_camera.h"
#include "camera/v4l2_stereo.h"
#include "recording/asl.h"

#include <utility>

namespace ocellus {

namespace {

constexpr double kNsPerMs = 1e6;

// A camera whose calibration comes from camera.calibration instead of the device or recording.
class CalibratedCamera final : public Camera {
public:
    CalibratedCamera(std::unique_ptr<Camera> camera, const CameraCalibration* calibration) :
        camera_(std::move(camera)), info_(camera_->info())
    {
        for (int c = 0; c < info_.cameras && c < kMaxCameras; ++c) {
            info_.calibration[c] = calibration[c];
        }
    }
    const CameraInfo& info() const override { return info_; }
    DeviceState state() const override { return camera_->state(); }
    int start() override { return camera_->start(); }
    int next(Capture& out, int timeout_ms) override { return camera_->next(out, timeout_ms); }
    void stop() override { camera_->stop(); }
    CameraCounters counters() const override { return camera_->counters(); }
    const std::string& last_error() const override { return camera_->last_error(); }

private:
    std::unique_ptr<Camera> camera_;
    CameraInfo info_;
};

// Reads <folder>/cam<N>/sensor.yaml for each of the camera's views. Each must give the intrinsics,
// and its resolution, when it states one, must be the camera's.
bool read_calibration(const std::string& folder, const CameraInfo& info, CameraCalibration* out, std::string* why)
{
    for (int c = 0; c < info.cameras && c < kMaxCameras; ++c) {
        const std::string path = folder + "/cam" + std::to_string(c) + "/sensor.yaml";
        std::string text;
        asl::SensorInfo sensor;
        if (!asl::read_text_file(path, &text, why) || !asl::parse_sensor_yaml(text, path, &sensor, why)) {
            return false;
        }
        if (!sensor.calibration.known) {
            *why = path + ": no intrinsics (camera_model pinhole with intrinsics [fu, fv, cu, cv])";
            return false;
        }
        if (sensor.width > 0 && (sensor.width != info.width || sensor.height != info.height)) {
            *why = path + ": calibrated at " + std::to_string(sensor.width) + "x" + std::to_string(sensor.height) +
                ", but " + info.name + " delivers " + std::to_string(info.width) + "x" + std::to_string(info.height);
            return false;
        }
        out[c] = sensor.calibration;
    }
    return true;
}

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

std::unique_ptr<Camera> open_device(const Config& config, std::string* why)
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

} // namespace

std::unique_ptr<Camera> open_camera(const Config& config, std::string* why)
{
    std::unique_ptr<Camera> camera = open_device(config, why);
    if (!camera || config.camera.calibration.empty()) {
        return camera;
    }
    CameraCalibration calibration[kMaxCameras];
    if (!read_calibration(config.camera.calibration, camera->info(), calibration, why)) {
        *why = config.path + ": camera.calibration: " + *why;
        return nullptr;
    }
    return std::make_unique<CalibratedCamera>(std::move(camera), calibration);
}

bool replay_is_deterministic(const Config& config)
{
    return config.camera.backend == "replay" && !config.replay.realtime;
}

} // namespace ocellus
