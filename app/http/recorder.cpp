#include "http/recorder.h"

#include "http/threads.h"
#include "recording/writer.h"
#include "runtime/log.h"

#include <cstring>

namespace ocellus {

namespace {
constexpr auto kTakeTimeout = std::chrono::milliseconds(100);
// One buffer per camera being written and one being copied.
constexpr int kPoolBuffersPerCamera = 2;

// The pool buffer has the recording's geometry (for NV12 its rows include the chroma plane, which
// follows the luma plane with the same stride).
void copy_pixels(const ImageView& in, cv::Mat& out)
{
    const std::size_t row_bytes = std::min(out.cols * out.elemSize(), static_cast<std::size_t>(in.stride_bytes));
    for (int y = 0; y < out.rows; ++y) {
        std::memcpy(
            out.ptr(y), in.data + static_cast<std::size_t>(y) * static_cast<std::size_t>(in.stride_bytes), row_bytes);
    }
}
} // namespace

ApiRecorder::ApiRecorder(const CameraInfo& camera, bool fsync) : camera_(camera), fsync_(fsync)
{
}

ApiRecorder::~ApiRecorder()
{
    stop();
}

bool ApiRecorder::start(const std::string& dir, std::string* why)
{
    std::lock_guard control(control_);
    if (active_.load()) {
        *why = "a recording is already running into " + status().dir;
        return false;
    }
    if (thread_.joinable()) {
        thread_.join();
    }
    std::unique_ptr<RecordingWriter> writer = RecordingWriter::create(dir, camera_, fsync_, why);
    if (!writer) {
        return false;
    }
    if (!pool_) {
        pool_ = std::make_unique<FramePool>(
            kPoolBuffersPerCamera * camera_.cameras, camera_.width, camera_.height, camera_.format);
    }
    {
        std::lock_guard lock(mutex_);
        writer_ = std::move(writer);
        dir_ = dir;
        error_.clear();
        dropped_before_ = 0;
    }
    written_.store(0);
    {
        std::lock_guard lock(slot_mutex_);
        slot_ = std::make_unique<LatestValue<Capture>>(Backpressure::DropOldest);
    }
    thread_ = std::thread([this] { run(); });
    active_.store(true, std::memory_order_release);
    OCELLUS_LOG_INFO("recording into %s", dir.c_str());
    return true;
}

RecorderStatus ApiRecorder::stop()
{
    std::lock_guard control(control_);
    const bool was_active = active_.exchange(false, std::memory_order_acq_rel);
    if (slot_) {
        slot_->close();
    }
    if (thread_.joinable()) {
        thread_.join();
    }
    RecorderStatus s = status();
    if (was_active) {
        std::lock_guard lock(mutex_);
        dropped_before_ = slot_ ? slot_->dropped() : 0;
        writer_.reset();
        s.dropped = dropped_before_;
        OCELLUS_LOG_INFO("recording into %s stopped: %llu frames, %llu dropped", s.dir.c_str(),
            static_cast<unsigned long long>(s.frames_written), static_cast<unsigned long long>(s.dropped));
    }
    return s;
}

RecorderStatus ApiRecorder::status() const
{
    RecorderStatus s;
    s.active = active_.load(std::memory_order_acquire);
    s.frames_written = written_.load();
    std::lock_guard lock(mutex_);
    s.dir = dir_;
    s.error = error_;
    std::lock_guard slot_lock(slot_mutex_);
    s.dropped = s.active && slot_ ? slot_->dropped() : dropped_before_;
    return s;
}

void ApiRecorder::offer(const Capture& capture)
{
    if (!active_.load(std::memory_order_acquire)) {
        return;
    }
    std::lock_guard lock(slot_mutex_);
    Capture shared;
    shared.cameras = std::min(capture.cameras, camera_.cameras);
    for (int i = 0; i < shared.cameras; ++i) {
        shared.frames[i] = capture.frames[i].share();
    }
    shared.sequence = capture.sequence;
    shared.t_ns = capture.t_ns;
    slot_->publish(std::move(shared));
}

void ApiRecorder::run()
{
    lower_this_thread_priority();
    while (true) {
        std::optional<Capture> in = slot_->take(kTakeTimeout);
        if (!in) {
            if (slot_->closed()) {
                return;
            }
            continue;
        }
        Capture copy;
        copy.cameras = in->cameras;
        copy.sequence = in->sequence;
        copy.t_ns = in->t_ns;
        bool ok = true;
        for (int i = 0; i < in->cameras; ++i) {
            const ImageView& view = in->frames[i].view();
            if (view.width != camera_.width || view.height != camera_.height || view.format != camera_.format) {
                ok = false;
                break;
            }
            cv::Mat pixels;
            copy.frames[i] = pool_->acquire(&pixels, in->sequence, in->frames[i].t_ns());
            if (!copy.frames[i]) {
                ok = false;
                break;
            }
            copy_pixels(view, pixels);
        }
        in->reset();
        if (!ok) {
            std::lock_guard lock(mutex_);
            error_ = "a frame did not match the recording's geometry or no copy buffer was free";
            continue;
        }
        std::lock_guard lock(mutex_);
        if (writer_->write(copy) < 0) {
            error_ = writer_->last_error();
            OCELLUS_LOG_WARNING("recording into %s: %s", dir_.c_str(), error_.c_str());
            continue;
        }
        written_.fetch_add(1);
        total_written_.fetch_add(1, std::memory_order_relaxed);
    }
}

} // namespace ocellus
