#pragma once
// Capture through libcamera, for CSI sensors behind an ISP that plain V4L2 cannot drive. Written
// against Debian 12's libcamera 0.0.3 and to build with newer releases (braced StreamRole lists,
// LIBCAMERA_VERSION_* guards where the API moved).
//
// Buffers come from a FrameBufferAllocator and are mmap'd once; a Request per buffer is queued at
// start. A completed request's buffer is handed out as a zero-copy Frame; dropping the last handle
// re-queues the request (Request::reuse(ReuseBuffers)). Timestamps are the SensorTimestamp metadata
// (start of exposure, CLOCK_MONOTONIC) or, where a pipeline does not report it, the buffer's
// timestamp (counted as a clock fallback); gaps in the buffer sequence are drops. A camera that
// disconnects is looked up again by id with exponential backoff.
//
// Every handle must be released before the camera is destroyed.

#include "camera/camera.h"
#include "camera/capture_logic.h"

#include <memory>
#include <string>

namespace ocellus {

struct LibcameraOptions {
    std::string camera_id; // libcamera's id; empty: the first camera
    int width = 640;
    int height = 480;
    std::string format = "auto"; // GREY (R8) | YUYV | NV12 | auto
    double rate_hz = 30.0; // 0: the pipeline's default (FrameDurationLimits when the camera has it)
    int buffers = 4;
    Backoff backoff;
};

// nullptr with `why` when no camera matches or the configuration is refused.
std::unique_ptr<Camera> open_libcamera_camera(const LibcameraOptions& options, std::string* why);

} // namespace ocellus
