#pragma once
// Zero-copy frame handles.
//
// A driver owns its buffers (mmap'd V4L2 buffers, libcamera FrameBuffers, or a FramePool's memory for
// replay). It hands a filled buffer out as a Frame: a move-only handle. Frame::share() makes a second
// handle to the same buffer (for example for the preview); when the last handle is dropped the
// buffer goes back to its source (FrameSource::recycle), which re-queues it to the device. Pixels
// are read through the handle's ImageView, never copied on the way.

#include "core/image.h"

#include <array>
#include <atomic>
#include <chrono>
#include <condition_variable>
#include <cstdint>
#include <mutex>
#include <vector>

namespace ocellus {

class FrameSource;

// One buffer slot of a source. The source owns it; handles only point at it.
struct FrameBuffer {
    ImageView view; // valid while at least one handle is alive
    uint64_t sequence = 0; // driver sequence number of the frame in this buffer
    uint32_t index = 0; // the source's slot index
    int dmabuf_fd = -1; // a DMABUF exported for this buffer (V4L2 VIDIOC_EXPBUF), -1 when none
    FrameSource* source = nullptr;
    std::atomic<int> refs {0};
};

// Receives buffers whose last handle was dropped. May be called from any thread.
class FrameSource {
public:
    virtual void recycle(FrameBuffer& buffer) noexcept = 0;

protected:
    ~FrameSource() = default;
};

class Frame {
public:
    Frame() = default;
    // Adopts a buffer whose reference count the source has set to 1.
    explicit Frame(FrameBuffer* buffer) : buffer_(buffer) { }
    ~Frame() { reset(); }

    Frame(const Frame&) = delete;
    Frame& operator=(const Frame&) = delete;
    Frame(Frame&& other) noexcept : buffer_(other.buffer_) { other.buffer_ = nullptr; }
    Frame& operator=(Frame&& other) noexcept
    {
        if (this != &other) {
            reset();
            buffer_ = other.buffer_;
            other.buffer_ = nullptr;
        }
        return *this;
    }

    // Another handle to the same buffer; the buffer is recycled when both are gone.
    Frame share() const
    {
        if (buffer_ != nullptr) {
            buffer_->refs.fetch_add(1, std::memory_order_relaxed);
        }
        return Frame(buffer_);
    }

    void reset() noexcept
    {
        if (buffer_ != nullptr && buffer_->refs.fetch_sub(1, std::memory_order_acq_rel) == 1) {
            buffer_->source->recycle(*buffer_);
        }
        buffer_ = nullptr;
    }

    explicit operator bool() const { return buffer_ != nullptr; }
    const ImageView& view() const { return buffer_->view; }
    int64_t t_ns() const { return buffer_->view.t_ns; }
    uint64_t sequence() const { return buffer_->sequence; }
    // A DMABUF file descriptor of the buffer for zero-copy hand-off to DRM or an encoder, -1 when
    // the source offers none. Owned by the source: valid while this handle lives, never close it.
    int dmabuf_fd() const { return buffer_->dmabuf_fd; }

private:
    FrameBuffer* buffer_ = nullptr;
};

// What a camera delivers per trigger: one frame per sensor (two for a stereo pair), same instant.
inline constexpr int kMaxCameras = 2;

struct Capture {
    std::array<Frame, kMaxCameras> frames;
    int cameras = 0; // frames[0..cameras) are set
    uint64_t sequence = 0; // capture counter of the camera, gaps are drops
    int64_t t_ns = 0; // timestamp of frames[0]

    void reset()
    {
        for (Frame& f : frames) {
            f.reset();
        }
        cameras = 0;
    }
};

// A fixed set of CPU buffers with the same geometry, for sources that fill memory themselves
// (replay, test patterns, decoded MJPG). Allocates everything in the constructor.
class FramePool final : public FrameSource {
public:
    FramePool(int buffers, int width, int height, PixelFormat format);
    ~FramePool();
    FramePool(const FramePool&) = delete;
    FramePool& operator=(const FramePool&) = delete;

    // A free buffer as a writable cv::Mat header plus its handle, or an empty handle when every
    // buffer is in use (counted in exhausted()).
    Frame acquire(cv::Mat* pixels, uint64_t sequence, int64_t t_ns);
    // The same, but waits for a buffer to be recycled until `deadline` (time_point::max(): forever);
    // an empty handle on timeout, which is not counted as exhaustion. For sources that must not drop.
    Frame acquire_wait(
        cv::Mat* pixels, uint64_t sequence, int64_t t_ns, std::chrono::steady_clock::time_point deadline);

    int width() const { return width_; }
    int height() const { return height_; }
    PixelFormat format() const { return format_; }
    int size() const { return static_cast<int>(buffers_.size()); }
    int free_count() const;
    uint64_t exhausted() const { return exhausted_.load(std::memory_order_relaxed); }
    // Pixel memory of buffer `index` (for zero-copy checks), nullptr when out of range.
    const uint8_t* buffer_data(int index) const;

    void recycle(FrameBuffer& buffer) noexcept override;

private:
    uint32_t take_free_locked();
    Frame hand_out(uint32_t index, cv::Mat* pixels, uint64_t sequence, int64_t t_ns);

    int width_;
    int height_;
    PixelFormat format_;
    std::vector<cv::Mat> memory_;
    std::vector<FrameBuffer> buffers_;
    mutable std::mutex mutex_;
    std::condition_variable recycled_;
    std::vector<uint32_t> free_; // stack of free slot indices, capacity fixed at construction
    std::atomic<uint64_t> exhausted_ {0};
    std::atomic<int> outstanding_ {0};
};

} // namespace ocellus
