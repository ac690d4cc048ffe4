#include "http/preview.h"

#include "core/latency.h"
#include "http/threads.h"
#include "runtime/log.h"

#include <turbojpeg.h>

namespace ocellus {

namespace {
using Clock = std::chrono::steady_clock;
constexpr auto kTakeTimeout = std::chrono::milliseconds(100);
} // namespace

PreviewEncoder::~PreviewEncoder()
{
    stop();
    if (tj_ != nullptr) {
        tjDestroy(static_cast<tjhandle>(tj_));
    }
}

bool PreviewEncoder::configure(
    const CameraInfo& camera, double fps, int quality, const ModeOverlay* overlay, std::string* why)
{
    if (camera.cameras < 1 || camera.cameras > kMaxCameras || camera.width <= 0 || camera.height <= 0) {
        *why = "preview: camera geometry " + std::to_string(camera.width) + "x" + std::to_string(camera.height) +
            " with " + std::to_string(camera.cameras) + " sensors cannot be previewed";
        return false;
    }
    if (fps <= 0.0) {
        *why = "preview: stream_fps must be positive";
        return false;
    }
    tj_ = tjInitCompress();
    if (tj_ == nullptr) {
        *why = std::string("preview: libturbojpeg: ") + tjGetErrorStr();
        return false;
    }
    cameras_ = camera.cameras;
    quality_ = quality;
    overlay_ = overlay;
    period_ = std::chrono::duration_cast<Clock::duration>(std::chrono::duration<double>(1.0 / fps));
    for (int i = 0; i < cameras_; ++i) {
        bgr_[i].create(camera.height, camera.width, CV_8UC3);
    }
    buffer_.resize(tjBufSize(camera.width, camera.height, TJSAMP_420));
    return true;
}

void PreviewEncoder::start()
{
    thread_ = std::thread([this] { run(); });
}

void PreviewEncoder::stop()
{
    slot_.close();
    if (thread_.joinable()) {
        thread_.join();
    }
    fresh_.notify_all();
}

void PreviewEncoder::offer(const Capture& capture, Clock::time_point now)
{
    if (now < next_due_ || capture.cameras < 1) {
        return;
    }
    next_due_ = now + period_;
    Capture shared;
    shared.cameras = std::min(capture.cameras, cameras_);
    for (int i = 0; i < shared.cameras; ++i) {
        shared.frames[i] = capture.frames[i].share();
    }
    shared.sequence = capture.sequence;
    shared.t_ns = capture.t_ns;
    slot_.publish(std::move(shared));
}

void PreviewEncoder::run()
{
    lower_this_thread_priority();
    while (true) {
        std::optional<Capture> capture = slot_.take(kTakeTimeout);
        if (!capture) {
            if (slot_.closed()) {
                return;
            }
            continue;
        }
        const auto t0 = Clock::now();
        const int n = capture->cameras;
        const int64_t t_ns = capture->t_ns;
        for (int i = 0; i < n; ++i) {
            to_bgr(capture->frames[i].view(), bgr_[i]);
        }
        capture->reset(); // the buffers go back to the camera before the slow part
        for (int i = 0; i < n; ++i) {
            if (overlay_ != nullptr) {
                overlay_->draw(i, bgr_[i]);
            }
            if (!encode(i, t_ns)) {
                errors_.fetch_add(1, std::memory_order_relaxed);
            }
        }
        encode_ms_.observe_ms(ms_since(t0));
    }
}

bool PreviewEncoder::encode(int camera, int64_t t_ns)
{
    const cv::Mat& image = bgr_[camera];
    unsigned char* out = buffer_.data();
    unsigned long size = buffer_.size(); // NOLINT(google-runtime-int): libturbojpeg's type
    if (tjCompress2(static_cast<tjhandle>(tj_), image.data, image.cols, static_cast<int>(image.step), image.rows,
            TJPF_BGR, &out, &size, TJSAMP_420, quality_, TJFLAG_NOREALLOC | TJFLAG_FASTDCT) != 0) {
        OCELLUS_LOG_WARNING("preview: JPEG encoding failed: %s", tjGetErrorStr2(static_cast<tjhandle>(tj_)));
        return false;
    }
    auto jpeg = std::make_shared<const std::string>(reinterpret_cast<const char*>(out), size);
    {
        std::lock_guard lock(mutex_);
        PreviewImage& image_slot = images_[camera];
        image_slot.jpeg = std::move(jpeg);
        ++image_slot.sequence;
        image_slot.t_ns = t_ns;
    }
    encoded_.fetch_add(1, std::memory_order_relaxed);
    fresh_.notify_all();
    return true;
}

PreviewImage PreviewEncoder::latest(int camera) const
{
    std::lock_guard lock(mutex_);
    return images_[camera];
}

PreviewImage PreviewEncoder::wait_newer(int camera, uint64_t after, std::chrono::milliseconds timeout) const
{
    std::unique_lock lock(mutex_);
    fresh_.wait_for(lock, timeout, [&] { return images_[camera].sequence > after; });
    return images_[camera];
}

} // namespace ocellus
