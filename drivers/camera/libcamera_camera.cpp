#include "camera/libcamera_camera.h"

#include <libcamera/libcamera.h>
#include <sys/mman.h>
#include <system_error>

#include <algorithm>
#include <chrono>
#include <condition_variable>
#include <cstring>
#include <deque>
#include <mutex>
#include <thread>
#include <vector>

namespace ocellus {

namespace {

namespace lc = libcamera;
using Clock = std::chrono::steady_clock;

// libcamera allows one CameraManager per process; cameras share it.
std::shared_ptr<lc::CameraManager> camera_manager(std::string* why)
{
    static std::mutex mutex;
    static std::weak_ptr<lc::CameraManager> shared;
    std::lock_guard lock(mutex);
    std::shared_ptr<lc::CameraManager> cm = shared.lock();
    if (!cm) {
        cm = std::make_shared<lc::CameraManager>();
        if (int rc = cm->start(); rc < 0) {
            *why = "libcamera camera manager did not start: " + std::generic_category().message(-rc);
            return nullptr;
        }
        shared = cm;
    }
    return cm;
}

struct FormatChoice {
    const char* name {};
    lc::PixelFormat pixel_format {};
    PixelFormat delivered {};
};

const FormatChoice kFormats[] = {
    {"GREY", lc::formats::R8, PixelFormat::Grey8},
    {"YUYV", lc::formats::YUYV, PixelFormat::Yuyv},
    {"NV12", lc::formats::NV12, PixelFormat::Nv12},
};

class LibcameraCamera final : public Camera, public FrameSource {
public:
    explicit LibcameraCamera(const LibcameraOptions& options) : options_(options) { }
    ~LibcameraCamera() override
    {
        stop();
        close_camera();
    }
    LibcameraCamera(const LibcameraCamera&) = delete;
    LibcameraCamera& operator=(const LibcameraCamera&) = delete;

    int open_camera()
    {
        cm_ = camera_manager(&error_);
        if (!cm_) {
            return -ENODEV;
        }
        if (options_.camera_id.empty()) {
            if (cm_->cameras().empty()) {
                error_ = "libcamera finds no camera";
                return -ENODEV;
            }
            camera_ = cm_->cameras().front();
        } else {
            camera_ = cm_->get(options_.camera_id);
            if (!camera_) {
                std::string known;
                for (const auto& c : cm_->cameras()) {
                    known += (known.empty() ? "" : ", ") + c->id();
                }
                error_ =
                    "no libcamera camera " + options_.camera_id + " (found: " + (known.empty() ? "none" : known) + ")";
                return -ENODEV;
            }
        }
        info_.name = camera_->id();
        if (camera_->acquire() < 0) {
            error_ = camera_->id() + " is in use by another process";
            camera_.reset();
            return -EBUSY;
        }
        camera_->disconnected.connect(this, &LibcameraCamera::on_disconnected);
        camera_->requestCompleted.connect(this, &LibcameraCamera::on_request_completed);
        if (int rc = configure(); rc < 0) {
            close_camera();
            return rc;
        }
        state_ = DeviceState::Configured;
        return 0;
    }

    const CameraInfo& info() const override { return info_; }
    DeviceState state() const override { return state_; }
    const std::string& last_error() const override { return error_; }

    int start() override
    {
        if (state_ == DeviceState::Streaming) {
            return 0;
        }
        if (state_ != DeviceState::Configured) {
            error_ = std::string("start() in state ") + to_string(state_);
            return -EBADFD;
        }
        want_streaming_ = true;
        return start_camera();
    }

    void stop() override
    {
        want_streaming_ = false;
        if (state_ != DeviceState::Streaming) {
            return;
        }
        {
            std::lock_guard lock(mutex_);
            running_ = false;
        }
        camera_->stop(); // completes every queued request as cancelled
        std::lock_guard lock(mutex_);
        completed_.clear();
        state_ = DeviceState::Configured;
    }

    int next(Capture& out, int timeout_ms) override
    {
        const int rc = next_frame(out, timeout_ms);
        CameraCounters c = counters_;
        c.drops = sequence_.drops();
        std::lock_guard lock(mutex_);
        c.errors += queue_errors_;
        published_ = c;
        return rc;
    }

    // Safe from any thread: the copy the last next() left behind.
    CameraCounters counters() const override
    {
        std::lock_guard lock(mutex_);
        return published_;
    }

    void recycle(FrameBuffer& buffer) noexcept override { requeue(slots_[buffer.index]); }

private:
    int next_frame(Capture& out, int timeout_ms)
    {
        out.reset();
        if (state_ == DeviceState::Faulted && reconnect(timeout_ms) < 0) {
            return -EAGAIN;
        }
        if (state_ != DeviceState::Streaming) {
            error_ = std::string("next() in state ") + to_string(state_);
            return -EBADFD;
        }
        std::unique_lock lock(mutex_);
        const auto deadline = Clock::now() + std::chrono::milliseconds(timeout_ms);
        while (true) {
            if (disconnected_) {
                lock.unlock();
                ++counters_.disconnects;
                error_ = info_.name + " disconnected, looking for it again";
                close_camera();
                state_ = DeviceState::Faulted;
                next_attempt_ = Clock::now() + std::chrono::milliseconds(options_.backoff.delay_ms(0));
                attempt_ = 1;
                return -EAGAIN;
            }
            if (!completed_.empty()) {
                break;
            }
            if (completed_cv_.wait_until(lock, deadline) == std::cv_status::timeout && completed_.empty() &&
                !disconnected_) {
                ++counters_.timeouts;
                return -EAGAIN;
            }
        }
        lc::Request* request = completed_.front();
        completed_.pop_front();
        lock.unlock();

        const uint32_t index = static_cast<uint32_t>(request->cookie());
        Slot& slot = slots_[index];
        if (request->status() != lc::Request::RequestComplete) {
            ++counters_.buffer_errors;
            requeue(slot);
            return -EAGAIN;
        }
        const lc::FrameBuffer* buffer = request->buffers().begin()->second;
        const lc::FrameMetadata& md = buffer->metadata();
        int64_t t_ns = 0;
        if (const auto sensor_ns = request->metadata().get(lc::controls::SensorTimestamp)) {
            t_ns = *sensor_ns;
        } else {
            ++counters_.clock_fallbacks;
            t_ns = static_cast<int64_t>(md.timestamp);
        }
        if (md.status != lc::FrameMetadata::FrameSuccess) {
            ++counters_.buffer_errors;
            sequence_.update(md.sequence);
            requeue(slot);
            return -EAGAIN;
        }
        sequence_.update(md.sequence);
        slot.buffer.sequence = md.sequence;
        slot.buffer.view.t_ns = t_ns;
        slot.buffer.refs.store(1, std::memory_order_relaxed);
        out.frames[0] = Frame(&slot.buffer);
        out.cameras = 1;
        out.t_ns = t_ns;
        out.sequence = captures_++;
        ++counters_.captures;
        return 0;
    }

    struct Slot {
        FrameBuffer buffer;
        std::unique_ptr<lc::Request> request;
        void* memory = MAP_FAILED;
        size_t length = 0;
    };

    int configure()
    {
        config_ = camera_->generateConfiguration({lc::StreamRole::Viewfinder});
        if (!config_ || config_->empty()) {
            error_ = info_.name + ": no viewfinder configuration";
            return -EINVAL;
        }
        lc::StreamConfiguration& sc = config_->at(0);
        const FormatChoice* choice = nullptr;
        for (const FormatChoice& f : kFormats) {
            const bool offered = [&] {
                for (const lc::PixelFormat& p : sc.formats().pixelformats()) {
                    if (p == f.pixel_format) {
                        return true;
                    }
                }
                return false;
            }();
            if ((options_.format == "auto" && offered) || (options_.format == f.name)) {
                if (!offered) {
                    error_ = info_.name + ": format " + options_.format + " is not offered";
                    return -EINVAL;
                }
                choice = &f;
                break;
            }
        }
        if (choice == nullptr) {
            error_ = info_.name + ": none of GREY YUYV NV12 is offered for \"" + options_.format + "\"";
            return -EINVAL;
        }
        sc.pixelFormat = choice->pixel_format;
        sc.size = lc::Size(static_cast<unsigned>(options_.width), static_cast<unsigned>(options_.height));
        sc.bufferCount = static_cast<unsigned>(options_.buffers);
        if (config_->validate() == lc::CameraConfiguration::Invalid) {
            error_ = info_.name + ": configuration refused";
            return -EINVAL;
        }
        if (sc.pixelFormat != choice->pixel_format || sc.size.width != static_cast<unsigned>(options_.width) ||
            sc.size.height != static_cast<unsigned>(options_.height)) {
            error_ = info_.name + ": asked for " + std::to_string(options_.width) + "x" +
                std::to_string(options_.height) + " " + choice->name + ", the pipeline offers " + sc.toString();
            return -EINVAL;
        }
        if (int rc = camera_->configure(config_.get()); rc < 0) {
            error_ = info_.name + ": configure: " + std::generic_category().message(-rc);
            return rc;
        }
        info_.width = options_.width;
        info_.height = options_.height;
        info_.format = choice->delivered;
        info_.rate_hz = options_.rate_hz;

        stream_ = sc.stream();
        allocator_ = std::make_unique<lc::FrameBufferAllocator>(camera_);
        if (allocator_->allocate(stream_) < 0) {
            error_ = info_.name + ": buffer allocation failed";
            return -ENOMEM;
        }
        const auto& buffers = allocator_->buffers(stream_);
        slots_ = std::vector<Slot>(buffers.size());
        for (size_t i = 0; i < buffers.size(); ++i) {
            lc::FrameBuffer* fb = buffers[i].get();
            const auto& planes = fb->planes();
            size_t length = 0;
            for (const auto& p : planes) {
                if (p.fd.get() == planes[0].fd.get()) {
                    length = std::max<size_t>(length, p.offset + p.length);
                }
            }
            Slot& slot = slots_[i];
            slot.memory = mmap(nullptr, length, PROT_READ, MAP_SHARED, planes[0].fd.get(), 0);
            if (slot.memory == MAP_FAILED) {
                error_ = info_.name + ": mmap of buffer " + std::to_string(i) + " failed";
                return -ENOMEM;
            }
            slot.length = length;
            slot.request = camera_->createRequest(i);
            if (!slot.request || slot.request->addBuffer(stream_, fb) < 0) {
                error_ = info_.name + ": cannot create request " + std::to_string(i);
                return -ENOMEM;
            }
            slot.buffer.index = static_cast<uint32_t>(i);
            slot.buffer.source = this;
            slot.buffer.dmabuf_fd = planes[0].fd.get();
            slot.buffer.view.data = static_cast<const uint8_t*>(slot.memory) + planes[0].offset;
            slot.buffer.view.width = info_.width;
            slot.buffer.view.height = info_.height;
            slot.buffer.view.stride_bytes = static_cast<int>(sc.stride);
            slot.buffer.view.format = info_.format;
        }
        ++counters_.dmabuf_exports; // libcamera buffers are DMABUFs
        return 0;
    }

    int start_camera()
    {
        lc::ControlList controls(camera_->controls());
        if (options_.rate_hz > 0 && camera_->controls().count(&lc::controls::FrameDurationLimits) > 0) {
            const int64_t frame_us = static_cast<int64_t>(1e6 / options_.rate_hz);
#if LIBCAMERA_VERSION_MAJOR == 0 && LIBCAMERA_VERSION_MINOR < 1
            controls.set(lc::controls::FrameDurationLimits, lc::Span<const int64_t, 2>({frame_us, frame_us}));
#else
            controls.set(lc::controls::FrameDurationLimits, {frame_us, frame_us});
#endif
        }
        if (int rc = camera_->start(&controls); rc < 0) {
            error_ = info_.name + ": start: " + std::generic_category().message(-rc);
            return rc;
        }
        {
            std::lock_guard lock(mutex_);
            running_ = true;
        }
        for (Slot& slot : slots_) {
            if (slot.buffer.refs.load() == 0) {
                slot.request->reuse(lc::Request::ReuseBuffers);
                if (camera_->queueRequest(slot.request.get()) < 0) {
                    ++counters_.errors;
                }
            }
        }
        state_ = DeviceState::Streaming;
        return 0;
    }

    void requeue(Slot& slot)
    {
        std::lock_guard lock(mutex_);
        if (running_ && camera_) {
            slot.request->reuse(lc::Request::ReuseBuffers);
            if (camera_->queueRequest(slot.request.get()) < 0) {
                ++queue_errors_;
            }
        }
    }

    void close_camera()
    {
        if (!camera_) {
            return;
        }
        {
            std::lock_guard lock(mutex_);
            running_ = false;
        }
        camera_->stop();
        camera_->requestCompleted.disconnect(this);
        camera_->disconnected.disconnect(this);
        for (Slot& s : slots_) {
            if (s.memory != MAP_FAILED) {
                munmap(s.memory, s.length);
            }
        }
        slots_.clear();
        allocator_.reset();
        config_.reset();
        camera_->release();
        camera_.reset();
        std::lock_guard lock(mutex_);
        completed_.clear();
        disconnected_ = false;
    }

    int reconnect(int timeout_ms)
    {
        const auto now = Clock::now();
        if (now < next_attempt_) {
            std::this_thread::sleep_for(
                std::min<Clock::duration>(next_attempt_ - now, std::chrono::milliseconds(timeout_ms)));
            if (Clock::now() < next_attempt_) {
                return -EAGAIN;
            }
        }
        ++counters_.reconnect_attempts;
        const std::string id = options_.camera_id.empty() ? info_.name : options_.camera_id;
        LibcameraOptions again = options_;
        again.camera_id = id;
        std::swap(options_, again);
        int rc = open_camera();
        std::swap(options_, again);
        if (rc == 0 && want_streaming_) {
            rc = start_camera();
        }
        if (rc < 0) {
            close_camera();
            state_ = DeviceState::Faulted;
            next_attempt_ = Clock::now() + std::chrono::milliseconds(options_.backoff.delay_ms(attempt_++));
            return -EAGAIN;
        }
        attempt_ = 0;
        ++counters_.reconnects;
        sequence_.reset();
        return 0;
    }

    // libcamera's thread.
    void on_request_completed(lc::Request* request)
    {
        std::lock_guard lock(mutex_);
        if (request->status() == lc::Request::RequestCancelled && !running_) {
            return;
        }
        completed_.push_back(request);
        completed_cv_.notify_one();
    }

    void on_disconnected()
    {
        std::lock_guard lock(mutex_);
        disconnected_ = true;
        completed_cv_.notify_one();
    }

    LibcameraOptions options_;
    CameraInfo info_;
    DeviceState state_ = DeviceState::Closed;
    bool want_streaming_ = false;
    std::string error_;
    std::shared_ptr<lc::CameraManager> cm_;
    std::shared_ptr<lc::Camera> camera_;
    std::unique_ptr<lc::CameraConfiguration> config_;
    std::unique_ptr<lc::FrameBufferAllocator> allocator_;
    lc::Stream* stream_ = nullptr;
    std::vector<Slot> slots_;
    mutable std::mutex mutex_;
    std::condition_variable completed_cv_;
    std::deque<lc::Request*> completed_;
    bool running_ = false;
    bool disconnected_ = false;
    uint64_t queue_errors_ = 0;
    SequenceTracker sequence_;
    CameraCounters counters_; // the capture thread's
    CameraCounters published_; // guarded by mutex_
    uint64_t captures_ = 0;
    int attempt_ = 0;
    Clock::time_point next_attempt_ {};
};

} // namespace

std::unique_ptr<Camera> open_libcamera_camera(const LibcameraOptions& options, std::string* why)
{
    if (options.buffers < 1 || options.buffers > 32) {
        *why = "buffers: " + std::to_string(options.buffers) + " is outside 1..32";
        return nullptr;
    }
    auto camera = std::make_unique<LibcameraCamera>(options);
    if (camera->open_camera() < 0) {
        *why = camera->last_error();
        return nullptr;
    }
    return camera;
}

} // namespace ocellus
