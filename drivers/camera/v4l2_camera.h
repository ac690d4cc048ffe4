#pragma once
// Live capture from a V4L2 video device: format negotiation (GREY, Y16, YUYV, NV12, MJPG), mmap
// streaming with a configurable number of buffers, DMABUF export where the driver offers it, the
// single- and multi-planar APIs (single-plane formats), frame rate and controls from the config.
//
// Frames leave as zero-copy handles over the mmap'd buffers; when the last handle of a buffer is
// dropped, the buffer is queued back to the driver (VIDIOC_QBUF), from whichever thread dropped it.
// MJPG frames are decoded into a FramePool (the device buffer is re-queued right after decoding).
//
// Per frame: the kernel timestamp (frames without V4L2_BUF_FLAG_TIMESTAMP_MONOTONIC are stamped on
// dequeue and counted), the driver's sequence number (gaps are drops). next() waits with poll(); a
// timeout returns -EAGAIN and is counted. ENODEV, EIO or a poll error close the device; next() then
// re-opens it with exponential backoff (returning -EAGAIN meanwhile), so the process keeps running
// while a USB camera is re-plugged or a driver reloaded. Frames handed out before a disconnect stay
// valid (their mappings outlive the file descriptor) and are released normally.
//
// Every handle must be released before the camera is destroyed.

#include "camera/camera.h"
#include "camera/capture_logic.h"

#include <chrono>
#include <memory>
#include <mutex>
#include <string>
#include <vector>

namespace ocellus {

struct V4l2Options {
    std::string device = "/dev/video0"; // a path, or a name in /dev/v4l/by-id or /dev/v4l/by-path
    int width = 640;
    int height = 480;
    std::string format = "auto"; // GREY | Y16 | YUYV | NV12 | MJPG | auto
    double rate_hz = 30.0; // 0: leave the driver's rate
    int buffers = 4; // buffers requested from the driver (it may grant more)
    std::vector<ControlSetting> controls; // applied after every open, in order
    bool export_dmabuf = true; // export each buffer as DMABUF when the driver supports it
    PixelFormat mjpg_output = PixelFormat::Bgr8; // Grey8 or Bgr8
    bool side_by_side = false; // one sensor delivering left|right halves: two views per capture
    Backoff backoff; // between re-open attempts
};

// Resolves a device name: an absolute path as is, otherwise /dev/v4l/by-id/<name> or
// /dev/v4l/by-path/<name>. Returns the path, or empty with `why`.
std::string resolve_v4l2_device(const std::string& name, std::string* why);

class V4l2Camera final : public Camera {
public:
    // Opens and configures the device (Closed -> Configured). Returns nullptr with `why` on failure.
    static std::unique_ptr<V4l2Camera> open(const V4l2Options& options, std::string* why);
    ~V4l2Camera() override;
    V4l2Camera(const V4l2Camera&) = delete;
    V4l2Camera& operator=(const V4l2Camera&) = delete;

    const CameraInfo& info() const override { return info_; }
    DeviceState state() const override { return state_; }
    int start() override;
    int next(Capture& out, int timeout_ms) override;
    void stop() override;
    CameraCounters counters() const override;
    const std::string& last_error() const override { return error_; }

    // What was negotiated.
    uint32_t fourcc() const { return fourcc_; }
    bool multiplanar() const { return mplane_; }
    int buffer_count() const; // buffers granted by the driver
    const std::string& device_path() const { return path_; }
    // Controls by v4l2-ctl style name (see control_key) or numeric id. 0 or a negative errno.
    int set_control(const ControlSetting& control);
    int get_control(const ControlSetting& control, int64_t* value);
    // The file descriptor to poll() for a frame, -1 while the device is closed.
    int fd() const { return fd_; }

    struct BufferSet; // the mmap'd buffers of one open of the device (a FrameSource)

private:
    explicit V4l2Camera(const V4l2Options& options);
    int open_device();
    void close_device(bool lost);
    int start_streaming();
    int fail(int rc, const std::string& why);
    int dequeue(Capture& out);
    int next_frame(Capture& out, int timeout_ms);
    int try_reconnect(int timeout_ms);
    uint32_t control_id(const ControlSetting& control, uint32_t* type);
    void publish_counters();

    V4l2Options options_;
    CameraInfo info_;
    DeviceState state_ = DeviceState::Closed;
    bool want_streaming_ = false; // start() was called: a reconnect resumes streaming
    std::string error_;
    std::string path_;
    int fd_ = -1;
    bool mplane_ = false;
    uint32_t fourcc_ = 0;
    CaptureFormat format_;
    uint32_t bytes_per_line_ = 0;
    uint32_t size_image_ = 0;
    std::unique_ptr<BufferSet> buffers_;
    std::vector<std::unique_ptr<BufferSet>> retired_; // sets with frames still held after a disconnect
    struct Control {
        std::string key;
        uint32_t id;
        uint32_t type;
    };
    std::vector<Control> controls_;
    SequenceTracker sequence_;
    CameraCounters counters_; // the capture thread's
    mutable std::mutex published_mutex_;
    CameraCounters published_; // a copy for other threads, refreshed at the end of each call
    uint64_t captures_ = 0;
    int attempt_ = 0;
    std::chrono::steady_clock::time_point next_attempt_ {};
    std::unique_ptr<class MjpegDecoder> decoder_;
    std::unique_ptr<FramePool> decoded_;
};

} // namespace ocellus
