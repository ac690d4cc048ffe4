#pragma once
// The preview: JPEG images of the frames the pipeline sees, with the mode's overlay, for the status
// page, /stream.mjpg and /snapshot.jpg.
//
// The frame thread calls offer() after each processed frame. At most stream_fps times a second it
// shares the capture's frames into a LatestValue slot (no copy, no allocation); the encoder thread
// takes them, converts to BGR into its own buffers, gives the frames back at once, draws the overlay
// and encodes with libturbojpeg. Every client reads the same encoded image, so the cost does not grow
// with the number of clients, and a slow client only misses images (counted by the server). When the
// encoder falls behind, the older offered capture is replaced: counted in dropped().

#include "http/metrics.h"
#include "http/overlay.h"
#include "runtime/queue.h"

#include <opencv2/core/mat.hpp>

#include <array>
#include <atomic>
#include <chrono>
#include <condition_variable>
#include <memory>
#include <mutex>
#include <string>
#include <thread>
#include <vector>

namespace ocellus {

struct PreviewImage {
    std::shared_ptr<const std::string> jpeg; // null before the first image
    uint64_t sequence = 0; // 1 for the first image of a camera, +1 per image
    int64_t t_ns = 0; // of the frame
};

class PreviewEncoder {
public:
    PreviewEncoder() = default;
    ~PreviewEncoder();
    PreviewEncoder(const PreviewEncoder&) = delete;
    PreviewEncoder& operator=(const PreviewEncoder&) = delete;

    // `overlay` may be null; it must outlive the encoder.
    bool configure(const CameraInfo& camera, double fps, int quality, const ModeOverlay* overlay, std::string* why);
    void start();
    void stop();

    // Frame thread: no allocation, no waiting beyond the slot's lock.
    void offer(const Capture& capture, std::chrono::steady_clock::time_point now);

    int cameras() const { return cameras_; }
    PreviewImage latest(int camera) const;
    // Waits up to `timeout` for an image newer than `after` of `camera`; the latest image either way.
    PreviewImage wait_newer(int camera, uint64_t after, std::chrono::milliseconds timeout) const;

    uint64_t encoded() const { return encoded_.load(std::memory_order_relaxed); }
    uint64_t dropped() const { return slot_.dropped(); }
    uint64_t errors() const { return errors_.load(std::memory_order_relaxed); }
    const Histogram& encode_latency() const { return encode_ms_; }

private:
    void run();
    bool encode(int camera, int64_t t_ns);

    int cameras_ = 0;
    int quality_ = 80;
    std::chrono::steady_clock::duration period_ {};
    std::chrono::steady_clock::time_point next_due_ {};
    const ModeOverlay* overlay_ = nullptr;
    LatestValue<Capture> slot_ {Backpressure::DropOldest};
    std::thread thread_;
    void* tj_ = nullptr; // tjhandle
    std::array<cv::Mat, kMaxCameras> bgr_;
    std::vector<unsigned char> buffer_; // sized for the worst case at configure()

    mutable std::mutex mutex_;
    mutable std::condition_variable fresh_;
    std::array<PreviewImage, kMaxCameras> images_;

    std::atomic<uint64_t> encoded_ {0};
    std::atomic<uint64_t> errors_ {0};
    Histogram encode_ms_;
};

} // namespace ocellus
