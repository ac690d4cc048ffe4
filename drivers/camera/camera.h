#pragma once
// The camera interface: one per device class, a Linux implementation per backend (V4L2, libcamera)
// and host doubles (replay of recordings, video files and image pairs).
//
// Error convention of the drivers room: functions return 0 on success or a negative errno, as V4L2
// and SocketCAN do; the human-readable reason of the last failure is kept in last_error(). Drivers
// never exit the process. Every device has an explicit state and every entry point checks it.

#include "camera/frame.h"

#include <cerrno>
#include <cstdint>
#include <string>

namespace ocellus {

enum class DeviceState : uint8_t { Closed, Configured, Streaming, Faulted };
const char* to_string(DeviceState state);

// Camera intrinsics as recorded in an ASL sensor.yaml (pinhole, radial-tangential).
struct CameraCalibration {
    bool known = false;
    double fx = 0, fy = 0, cx = 0, cy = 0; // pixels
    double distortion[4] = {0, 0, 0, 0}; // k1, k2, p1, p2
    double T_BS[16] = {1, 0, 0, 0, 0, 1, 0, 0, 0, 0, 1, 0, 0, 0, 0, 1}; // row-major, sensor in body frame
};

struct CameraInfo {
    std::string name; // device path, recording folder or file
    int cameras = 1; // 2 for a stereo pair
    int width = 0;
    int height = 0;
    PixelFormat format = PixelFormat::Grey8;
    double rate_hz = 0.0; // nominal, 0 when unknown
    CameraCalibration calibration[kMaxCameras];
};

struct CameraCounters {
    uint64_t captures = 0; // captures delivered
    uint64_t drops = 0; // sequence gaps and frames lost for want of a free buffer
    uint64_t skipped = 0; // corrupt input skipped by policy (replay)
    uint64_t timeouts = 0; // next() calls that timed out
    uint64_t errors = 0; // I/O errors
    uint64_t reconnects = 0; // successful re-opens after ENODEV/EIO
    uint64_t reconnect_attempts = 0; // re-opens tried (successful or not)
    uint64_t disconnects = 0; // device lost (ENODEV, EIO, poll error): closed and re-opened with backoff
    uint64_t buffer_errors = 0; // buffers the driver returned with V4L2_BUF_FLAG_ERROR (not delivered)
    uint64_t clock_fallbacks = 0; // frames without a monotonic kernel timestamp (stamped on dequeue)
    uint64_t decode_errors = 0; // MJPG frames that did not decode (not delivered)
    uint64_t unpaired = 0; // stereo: frames that found no partner within the maximum skew
    uint64_t dmabuf_exports = 0; // buffers exported as DMABUF (VIDIOC_EXPBUF)
};

class Camera {
public:
    virtual ~Camera() = default;

    virtual const CameraInfo& info() const = 0;
    virtual DeviceState state() const = 0;

    // Configured -> Streaming.
    virtual int start() = 0;
    // Waits up to timeout_ms for the next capture. Returns 0 with `out` filled, -EAGAIN on timeout,
    // -ENODATA at the end of a finite input (replay), another negative errno on failure.
    virtual int next(Capture& out, int timeout_ms) = 0;
    // Streaming -> Configured. Outstanding frames stay valid until released.
    virtual void stop() = 0;

    virtual CameraCounters counters() const = 0;
    virtual const std::string& last_error() const = 0;
};

} // namespace ocellus
