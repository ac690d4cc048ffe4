#include "camera/v4l2_camera.h"

#include "camera/mjpeg_decoder.h"

#include <linux/videodev2.h>
#include <sys/ioctl.h>
#include <sys/mman.h>
#include <sys/stat.h>
#include <system_error>

#include <atomic>
#include <cerrno>
#include <cmath>
#include <cstring>
#include <ctime>
#include <fcntl.h>
#include <mutex>
#include <poll.h>
#include <thread>
#include <unistd.h>

namespace ocellus {

namespace {

constexpr int kMaxBuffers = 32;
constexpr int64_t kNsPerS = 1'000'000'000;
constexpr int64_t kNsPerUs = 1'000;

int xioctl(int fd, unsigned long request, void* arg)
{
    int rc = 0;
    do {
        rc = ioctl(fd, request, arg);
    } while (rc < 0 && errno == EINTR);
    return rc < 0 ? -errno : 0;
}

int64_t monotonic_ns()
{
    timespec ts {};
    clock_gettime(CLOCK_MONOTONIC, &ts);
    return static_cast<int64_t>(ts.tv_sec) * kNsPerS + ts.tv_nsec;
}

std::string errno_text(int rc)
{
    return std::generic_category().message(-rc);
}

bool is_disconnect(int rc)
{
    return rc == -ENODEV || rc == -EIO || rc == -ENXIO;
}

} // namespace

// The mmap'd buffers of one open of the device. Frames point into it; recycle() re-queues a
// buffer while the device is open and streaming, otherwise marks it free. After a disconnect the
// set is retired: fd is -1, recycle only counts it back, and the camera unmaps it once no frame
// holds it any more.
struct V4l2Camera::BufferSet final : FrameSource {
    struct Slot {
        FrameBuffer views[kMaxCameras]; // whole frame, or left and right halves
        std::atomic<int> holders {0}; // views of this slot with live handles
        void* memory = MAP_FAILED;
        size_t length = 0;
        bool queued = false;
    };

    int fd = -1;
    bool mplane = false;
    bool streaming = false;
    bool retired = false;
    std::vector<Slot> slots;
    std::mutex mutex;
    std::atomic<int> outstanding {0}; // slots handed out and not yet recycled
    std::atomic<uint64_t> queue_errors {0};

    explicit BufferSet(size_t count) : slots(count) { }
    BufferSet(const BufferSet&) = delete;
    BufferSet& operator=(const BufferSet&) = delete;
    ~BufferSet()
    {
        for (Slot& s : slots) {
            release_slot_locked(s);
        }
    }

    int queue_locked(uint32_t index)
    {
        v4l2_buffer buf {};
        v4l2_plane planes[VIDEO_MAX_PLANES] {};
        buf.type = mplane ? V4L2_BUF_TYPE_VIDEO_CAPTURE_MPLANE : V4L2_BUF_TYPE_VIDEO_CAPTURE;
        buf.memory = V4L2_MEMORY_MMAP;
        buf.index = index;
        if (mplane) {
            buf.m.planes = planes;
            buf.length = 1;
        }
        const int rc = xioctl(fd, VIDIOC_QBUF, &buf);
        if (rc == 0) {
            slots[index].queued = true;
        } else {
            queue_errors.fetch_add(1, std::memory_order_relaxed);
        }
        return rc;
    }

    void recycle(FrameBuffer& buffer) noexcept override
    {
        Slot& slot = slots[buffer.index];
        if (slot.holders.fetch_sub(1, std::memory_order_acq_rel) != 1) {
            return; // the other half of a side-by-side frame is still held
        }
        std::lock_guard lock(mutex);
        if (fd >= 0 && streaming) {
            queue_locked(buffer.index);
        } else if (retired) {
            release_slot_locked(slot);
        }
        outstanding.fetch_sub(1, std::memory_order_acq_rel);
    }

    // Unmaps a buffer of a lost device and closes its DMABUF. The last mapping holds the old device
    // file open (and with it the driver module), so this happens as soon as no frame needs it.
    static void release_slot_locked(Slot& s)
    {
        if (s.views[0].dmabuf_fd >= 0) {
            ::close(s.views[0].dmabuf_fd);
            for (FrameBuffer& v : s.views) {
                v.dmabuf_fd = -1;
            }
        }
        if (s.memory != MAP_FAILED) {
            munmap(s.memory, s.length);
            s.memory = MAP_FAILED;
        }
    }

    // The device is gone: unmap every buffer no frame holds; held ones follow on release.
    void retire()
    {
        std::lock_guard lock(mutex);
        streaming = false;
        fd = -1;
        retired = true;
        for (Slot& s : slots) {
            if (s.holders.load(std::memory_order_acquire) == 0) {
                release_slot_locked(s);
            }
        }
    }
};

std::string resolve_v4l2_device(const std::string& name, std::string* why)
{
    if (name.empty()) {
        *why = "no device named";
        return {};
    }
    std::vector<std::string> candidates;
    if (name[0] == '/') {
        candidates.push_back(name);
    } else {
        candidates.push_back("/dev/v4l/by-id/" + name);
        candidates.push_back("/dev/v4l/by-path/" + name);
    }
    for (const std::string& c : candidates) {
        struct stat st { };
        if (::stat(c.c_str(), &st) == 0) {
            if (!S_ISCHR(st.st_mode)) {
                *why = c + " is not a character device";
                return {};
            }
            return c;
        }
    }
    *why = name[0] == '/' ? name + " does not exist" : "no " + name + " in /dev/v4l/by-id or /dev/v4l/by-path";
    return {};
}

V4l2Camera::V4l2Camera(const V4l2Options& options) : options_(options)
{
    info_.name = options.device;
    info_.cameras = options.side_by_side ? 2 : 1;
}

V4l2Camera::~V4l2Camera()
{
    stop();
    close_device(false);
}

std::unique_ptr<V4l2Camera> V4l2Camera::open(const V4l2Options& options, std::string* why)
{
    if (options.buffers < 2 || options.buffers > kMaxBuffers) {
        *why = "buffers: " + std::to_string(options.buffers) + " is outside 2.." + std::to_string(kMaxBuffers);
        return nullptr;
    }
    if (options.mjpg_output != PixelFormat::Grey8 && options.mjpg_output != PixelFormat::Bgr8) {
        *why = "MJPG frames decode to GREY or BGR only";
        return nullptr;
    }
    std::unique_ptr<V4l2Camera> camera(new V4l2Camera(options));
    if (camera->open_device() < 0) {
        *why = camera->error_;
        return nullptr;
    }
    return camera;
}

int V4l2Camera::fail(int rc, const std::string& why)
{
    error_ = path_.empty() ? why : path_ + ": " + why;
    return rc;
}

int V4l2Camera::open_device()
{
    std::string why;
    path_ = resolve_v4l2_device(options_.device, &why);
    if (path_.empty()) {
        error_ = why;
        return -ENOENT;
    }
    fd_ = ::open(path_.c_str(), O_RDWR | O_NONBLOCK | O_CLOEXEC);
    if (fd_ < 0) {
        const int rc = -errno;
        return fail(rc, "cannot open: " + errno_text(rc));
    }
    const auto bail = [&](int rc, const std::string& text) {
        fail(rc, text);
        ::close(fd_);
        fd_ = -1;
        return rc;
    };

    v4l2_capability cap {};
    if (int rc = xioctl(fd_, VIDIOC_QUERYCAP, &cap); rc < 0) {
        return bail(rc, "not a V4L2 device (VIDIOC_QUERYCAP: " + errno_text(rc) + ")");
    }
    const uint32_t caps = (cap.capabilities & V4L2_CAP_DEVICE_CAPS) ? cap.device_caps : cap.capabilities;
    if (!(caps & V4L2_CAP_STREAMING)) {
        return bail(-ENOTSUP, "the device does not support streaming I/O");
    }
    if (caps & V4L2_CAP_VIDEO_CAPTURE) {
        mplane_ = false;
    } else if (caps & V4L2_CAP_VIDEO_CAPTURE_MPLANE) {
        mplane_ = true;
    } else {
        return bail(-ENOTSUP,
            "the device has no video capture (driver " + std::string(reinterpret_cast<char*>(cap.driver)) + ")");
    }
    const uint32_t type = mplane_ ? V4L2_BUF_TYPE_VIDEO_CAPTURE_MPLANE : V4L2_BUF_TYPE_VIDEO_CAPTURE;

    // Negotiate the pixel format among those the device enumerates.
    std::vector<uint32_t> offered;
    for (uint32_t i = 0;; ++i) {
        v4l2_fmtdesc desc {};
        desc.index = i;
        desc.type = type;
        if (xioctl(fd_, VIDIOC_ENUM_FMT, &desc) < 0) {
            break;
        }
        offered.push_back(desc.pixelformat);
    }
    const std::optional<CaptureFormat> chosen = negotiate_format(options_.format, offered, &why);
    if (!chosen) {
        return bail(-EINVAL, why);
    }
    format_ = *chosen;
    fourcc_ = chosen->fourcc;

    v4l2_format fmt {};
    fmt.type = type;
    if (mplane_) {
        fmt.fmt.pix_mp.width = static_cast<uint32_t>(options_.width);
        fmt.fmt.pix_mp.height = static_cast<uint32_t>(options_.height);
        fmt.fmt.pix_mp.pixelformat = fourcc_;
        fmt.fmt.pix_mp.field = V4L2_FIELD_NONE;
        fmt.fmt.pix_mp.num_planes = 1;
    } else {
        fmt.fmt.pix.width = static_cast<uint32_t>(options_.width);
        fmt.fmt.pix.height = static_cast<uint32_t>(options_.height);
        fmt.fmt.pix.pixelformat = fourcc_;
        fmt.fmt.pix.field = V4L2_FIELD_NONE;
    }
    if (int rc = xioctl(fd_, VIDIOC_S_FMT, &fmt); rc < 0) {
        return bail(rc, "VIDIOC_S_FMT " + fourcc_name(fourcc_) + ": " + errno_text(rc));
    }
    uint32_t got_fourcc = 0;
    uint32_t width = 0;
    uint32_t height = 0;
    if (mplane_) {
        if (fmt.fmt.pix_mp.num_planes != 1) {
            return bail(-ENOTSUP,
                "format " + fourcc_name(fmt.fmt.pix_mp.pixelformat) + " has " +
                    std::to_string(fmt.fmt.pix_mp.num_planes) +
                    " memory planes; Ocellus captures single-plane formats (NV12, not NV12M)");
        }
        got_fourcc = fmt.fmt.pix_mp.pixelformat;
        width = fmt.fmt.pix_mp.width;
        height = fmt.fmt.pix_mp.height;
        bytes_per_line_ = fmt.fmt.pix_mp.plane_fmt[0].bytesperline;
        size_image_ = fmt.fmt.pix_mp.plane_fmt[0].sizeimage;
    } else {
        got_fourcc = fmt.fmt.pix.pixelformat;
        width = fmt.fmt.pix.width;
        height = fmt.fmt.pix.height;
        bytes_per_line_ = fmt.fmt.pix.bytesperline;
        size_image_ = fmt.fmt.pix.sizeimage;
    }
    if (got_fourcc != fourcc_) {
        return bail(-EINVAL, "asked for " + fourcc_name(fourcc_) + ", the driver set " + fourcc_name(got_fourcc));
    }
    if (static_cast<int>(width) != options_.width || static_cast<int>(height) != options_.height) {
        return bail(-EINVAL,
            "asked for " + std::to_string(options_.width) + "x" + std::to_string(options_.height) +
                ", the driver offers " + std::to_string(width) + "x" + std::to_string(height) + " in " +
                fourcc_name(fourcc_));
    }
    if (options_.side_by_side && (format_.compressed || width % 4 != 0)) {
        return bail(-EINVAL, "side-by-side splitting needs an uncompressed format and a width divisible by 4");
    }
    info_.width = options_.side_by_side ? static_cast<int>(width) / 2 : static_cast<int>(width);
    info_.height = static_cast<int>(height);
    info_.format = format_.compressed ? options_.mjpg_output : format_.delivered;

    // Frame rate.
    info_.rate_hz = 0;
    v4l2_streamparm parm {};
    parm.type = type;
    if (xioctl(fd_, VIDIOC_G_PARM, &parm) == 0) {
        if (options_.rate_hz > 0 && (parm.parm.capture.capability & V4L2_CAP_TIMEPERFRAME)) {
            constexpr uint32_t kRateScale = 1000;
            parm.parm.capture.timeperframe.numerator = kRateScale;
            parm.parm.capture.timeperframe.denominator =
                static_cast<uint32_t>(std::lround(options_.rate_hz * kRateScale));
            if (int rc = xioctl(fd_, VIDIOC_S_PARM, &parm); rc < 0) {
                return bail(rc, "VIDIOC_S_PARM " + std::to_string(options_.rate_hz) + " fps: " + errno_text(rc));
            }
        }
        const v4l2_fract t = parm.parm.capture.timeperframe;
        if (t.numerator > 0) {
            info_.rate_hz = static_cast<double>(t.denominator) / t.numerator;
        }
    }

    // Controls: a name table, then the configured settings.
    controls_.clear();
    v4l2_query_ext_ctrl q {};
    q.id = V4L2_CTRL_FLAG_NEXT_CTRL | V4L2_CTRL_FLAG_NEXT_COMPOUND;
    while (xioctl(fd_, VIDIOC_QUERY_EXT_CTRL, &q) == 0) {
        if (q.type != V4L2_CTRL_TYPE_CTRL_CLASS && !(q.flags & V4L2_CTRL_FLAG_DISABLED)) {
            controls_.push_back({control_key(q.name), q.id, q.type});
        }
        q.id |= V4L2_CTRL_FLAG_NEXT_CTRL | V4L2_CTRL_FLAG_NEXT_COMPOUND;
    }
    for (const ControlSetting& c : options_.controls) {
        if (int rc = set_control(c); rc < 0) {
            ::close(fd_);
            fd_ = -1;
            return rc;
        }
    }

    // Buffers.
    v4l2_requestbuffers req {};
    req.count = static_cast<uint32_t>(options_.buffers);
    req.type = type;
    req.memory = V4L2_MEMORY_MMAP;
    if (int rc = xioctl(fd_, VIDIOC_REQBUFS, &req); rc < 0) {
        return bail(rc, "VIDIOC_REQBUFS " + std::to_string(options_.buffers) + ": " + errno_text(rc));
    }
    if (req.count < 2) {
        return bail(-ENOMEM, "the driver granted " + std::to_string(req.count) + " buffers, 2 are needed");
    }
    auto set = std::make_unique<BufferSet>(req.count);
    set->fd = fd_;
    set->mplane = mplane_;
    for (uint32_t i = 0; i < req.count; ++i) {
        v4l2_buffer buf {};
        v4l2_plane planes[VIDEO_MAX_PLANES] {};
        buf.type = type;
        buf.memory = V4L2_MEMORY_MMAP;
        buf.index = i;
        if (mplane_) {
            buf.m.planes = planes;
            buf.length = VIDEO_MAX_PLANES;
        }
        if (int rc = xioctl(fd_, VIDIOC_QUERYBUF, &buf); rc < 0) {
            set->fd = -1;
            return bail(rc, "VIDIOC_QUERYBUF: " + errno_text(rc));
        }
        const size_t length = mplane_ ? planes[0].length : buf.length;
        const off_t offset = static_cast<off_t>(mplane_ ? planes[0].m.mem_offset : buf.m.offset);
        BufferSet::Slot& slot = set->slots[i];
        slot.memory = mmap(nullptr, length, PROT_READ | PROT_WRITE, MAP_SHARED, fd_, offset);
        if (slot.memory == MAP_FAILED) {
            const int rc = -errno;
            set->fd = -1;
            return bail(rc, "mmap of buffer " + std::to_string(i) + ": " + errno_text(rc));
        }
        slot.length = length;
        int dmabuf_fd = -1;
        if (options_.export_dmabuf) {
            v4l2_exportbuffer exp {};
            exp.type = type;
            exp.index = i;
            exp.flags = O_RDONLY | O_CLOEXEC;
            if (xioctl(fd_, VIDIOC_EXPBUF, &exp) == 0) {
                dmabuf_fd = exp.fd;
                ++counters_.dmabuf_exports;
            }
        }
        for (int v = 0; v < kMaxCameras; ++v) {
            FrameBuffer& fb = slot.views[v];
            fb.index = i;
            fb.source = set.get();
            fb.dmabuf_fd = dmabuf_fd;
            fb.view.width = info_.width;
            fb.view.height = info_.height;
            fb.view.format = format_.delivered;
            fb.view.stride_bytes = static_cast<int>(bytes_per_line_);
            fb.view.data = static_cast<const uint8_t*>(slot.memory) +
                (v == 1 ? static_cast<ptrdiff_t>(info_.width) * bytes_per_pixel(format_.delivered) : 0);
        }
    }
    buffers_ = std::move(set);

    if (format_.compressed) {
        if (!decoder_) {
            decoder_ = std::make_unique<MjpegDecoder>();
        }
        if (!decoded_ || decoded_->width() != info_.width || decoded_->height() != info_.height ||
            decoded_->format() != info_.format) {
            decoded_ =
                std::make_unique<FramePool>(static_cast<int>(req.count), info_.width, info_.height, info_.format);
        }
    }
    sequence_.reset();
    state_ = DeviceState::Configured;
    publish_counters();
    return 0;
}

void V4l2Camera::close_device(bool lost)
{
    if (buffers_) {
        buffers_->retire();
        if (buffers_->outstanding.load() > 0) {
            retired_.push_back(std::move(buffers_));
        }
        buffers_.reset();
    }
    if (fd_ >= 0) {
        ::close(fd_); // the driver frees the buffers once the last mapping goes
        fd_ = -1;
    }
    std::erase_if(retired_, [](const std::unique_ptr<BufferSet>& s) { return s->outstanding.load() == 0; });
    state_ = lost ? DeviceState::Faulted : DeviceState::Closed;
}

int V4l2Camera::start_streaming()
{
    std::lock_guard lock(buffers_->mutex);
    for (uint32_t i = 0; i < buffers_->slots.size(); ++i) {
        BufferSet::Slot& slot = buffers_->slots[i];
        if (slot.holders.load() == 0 && !slot.queued) {
            if (int rc = buffers_->queue_locked(i); rc < 0) {
                return fail(rc, "VIDIOC_QBUF: " + errno_text(rc));
            }
        }
    }
    int type = mplane_ ? V4L2_BUF_TYPE_VIDEO_CAPTURE_MPLANE : V4L2_BUF_TYPE_VIDEO_CAPTURE;
    if (int rc = xioctl(fd_, VIDIOC_STREAMON, &type); rc < 0) {
        return fail(rc, "VIDIOC_STREAMON: " + errno_text(rc));
    }
    buffers_->streaming = true;
    state_ = DeviceState::Streaming;
    return 0;
}

int V4l2Camera::start()
{
    if (state_ == DeviceState::Streaming) {
        return 0;
    }
    if (state_ == DeviceState::Faulted) {
        want_streaming_ = true; // resumes on reconnect
        return 0;
    }
    if (state_ != DeviceState::Configured) {
        return fail(-EBADFD, std::string("start() in state ") + to_string(state_));
    }
    want_streaming_ = true;
    return start_streaming();
}

void V4l2Camera::stop()
{
    want_streaming_ = false;
    if (state_ != DeviceState::Streaming) {
        return;
    }
    std::lock_guard lock(buffers_->mutex);
    int type = mplane_ ? V4L2_BUF_TYPE_VIDEO_CAPTURE_MPLANE : V4L2_BUF_TYPE_VIDEO_CAPTURE;
    xioctl(fd_, VIDIOC_STREAMOFF, &type); // returns every queued buffer to user space
    buffers_->streaming = false;
    for (BufferSet::Slot& slot : buffers_->slots) {
        slot.queued = false;
    }
    state_ = DeviceState::Configured;
}

int V4l2Camera::buffer_count() const
{
    return buffers_ ? static_cast<int>(buffers_->slots.size()) : 0;
}

void V4l2Camera::publish_counters()
{
    CameraCounters c = counters_;
    c.drops = sequence_.drops() + counters_.drops;
    if (buffers_) {
        c.errors += buffers_->queue_errors.load(std::memory_order_relaxed);
    }
    std::lock_guard lock(published_mutex_);
    published_ = c;
}

// Safe from any thread: the copy next(), start() and stop() leave behind.
CameraCounters V4l2Camera::counters() const
{
    std::lock_guard lock(published_mutex_);
    return published_;
}

uint32_t V4l2Camera::control_id(const ControlSetting& control, uint32_t* type)
{
    for (const Control& c : controls_) {
        if ((control.id != 0 && c.id == control.id) || (control.id == 0 && c.key == control.name)) {
            *type = c.type;
            return c.id;
        }
    }
    return 0;
}

int V4l2Camera::set_control(const ControlSetting& control)
{
    if (fd_ < 0) {
        return fail(-ENODEV, "set_control: the device is not open");
    }
    uint32_t type = 0;
    const uint32_t id = control_id(control, &type);
    const std::string label = control.id != 0 ? std::to_string(control.id) : control.name;
    if (id == 0) {
        std::string known;
        for (const Control& c : controls_) {
            known += (known.empty() ? "" : " ") + c.key;
        }
        return fail(-EINVAL, "no control " + label + " (the device has: " + known + ")");
    }
    v4l2_ext_control ctrl {};
    ctrl.id = id;
    if (type == V4L2_CTRL_TYPE_INTEGER64) {
        ctrl.value64 = control.value;
    } else {
        ctrl.value = static_cast<int32_t>(control.value);
    }
    v4l2_ext_controls ctrls {};
    ctrls.which = V4L2_CTRL_WHICH_CUR_VAL;
    ctrls.count = 1;
    ctrls.controls = &ctrl;
    if (int rc = xioctl(fd_, VIDIOC_S_EXT_CTRLS, &ctrls); rc < 0) {
        return fail(rc, "control " + label + " = " + std::to_string(control.value) + ": " + errno_text(rc));
    }
    return 0;
}

int V4l2Camera::get_control(const ControlSetting& control, int64_t* value)
{
    if (fd_ < 0) {
        return fail(-ENODEV, "get_control: the device is not open");
    }
    uint32_t type = 0;
    const uint32_t id = control_id(control, &type);
    const std::string label = control.id != 0 ? std::to_string(control.id) : control.name;
    if (id == 0) {
        return fail(-EINVAL, "no control " + label);
    }
    v4l2_ext_control ctrl {};
    ctrl.id = id;
    v4l2_ext_controls ctrls {};
    ctrls.which = V4L2_CTRL_WHICH_CUR_VAL;
    ctrls.count = 1;
    ctrls.controls = &ctrl;
    if (int rc = xioctl(fd_, VIDIOC_G_EXT_CTRLS, &ctrls); rc < 0) {
        return fail(rc, "control " + label + ": " + errno_text(rc));
    }
    *value = type == V4L2_CTRL_TYPE_INTEGER64 ? ctrl.value64 : ctrl.value;
    return 0;
}

int V4l2Camera::try_reconnect(int timeout_ms)
{
    const auto now = std::chrono::steady_clock::now();
    if (now < next_attempt_) {
        const auto wait =
            std::min(next_attempt_ - now, std::chrono::steady_clock::duration(std::chrono::milliseconds(timeout_ms)));
        std::this_thread::sleep_for(wait);
        if (std::chrono::steady_clock::now() < next_attempt_) {
            return -EAGAIN;
        }
    }
    ++counters_.reconnect_attempts;
    const std::string lost_reason = error_;
    int rc = open_device();
    if (rc == 0 && want_streaming_) {
        rc = start_streaming();
        if (rc < 0) {
            close_device(true);
        }
    }
    if (rc < 0) {
        state_ = DeviceState::Faulted;
        next_attempt_ =
            std::chrono::steady_clock::now() + std::chrono::milliseconds(options_.backoff.delay_ms(attempt_));
        ++attempt_;
        return -EAGAIN;
    }
    attempt_ = 0;
    ++counters_.reconnects;
    return 0;
}

int V4l2Camera::next(Capture& out, int timeout_ms)
{
    const int rc = next_frame(out, timeout_ms);
    publish_counters();
    return rc;
}

int V4l2Camera::next_frame(Capture& out, int timeout_ms)
{
    out.reset();
    // Buffers of a lost device whose last frame has been released: unmapping them lets go of the
    // old file (and with it the driver module, which can then be reloaded).
    std::erase_if(retired_, [](const std::unique_ptr<BufferSet>& s) { return s->outstanding.load() == 0; });
    if (state_ == DeviceState::Faulted) {
        if (try_reconnect(timeout_ms) < 0 || state_ != DeviceState::Streaming) {
            return -EAGAIN;
        }
    }
    if (state_ != DeviceState::Streaming) {
        return fail(-EBADFD, std::string("next() in state ") + to_string(state_));
    }
    const auto deadline = std::chrono::steady_clock::now() + std::chrono::milliseconds(timeout_ms);
    while (true) {
        const int rc = dequeue(out);
        if (rc != -EAGAIN) {
            if (is_disconnect(rc)) {
                ++counters_.disconnects;
                close_device(true);
                next_attempt_ =
                    std::chrono::steady_clock::now() + std::chrono::milliseconds(options_.backoff.delay_ms(0));
                attempt_ = 1;
                return -EAGAIN;
            }
            return rc;
        }
        const auto left =
            std::chrono::duration_cast<std::chrono::milliseconds>(deadline - std::chrono::steady_clock::now());
        if (left.count() <= 0) {
            ++counters_.timeouts;
            return -EAGAIN;
        }
        pollfd p {fd_, POLLIN, 0};
        const int n = ::poll(&p, 1, static_cast<int>(left.count()));
        if (n < 0 && errno != EINTR) {
            const int err = -errno;
            ++counters_.errors;
            return fail(err, "poll: " + errno_text(err));
        }
        if (n > 0 && (p.revents & (POLLERR | POLLHUP | POLLNVAL)) && !(p.revents & POLLIN)) {
            // The driver has gone (unregistered) or streaming broke: find out which from DQBUF.
            const int drc = dequeue(out);
            if (drc == 0) {
                return 0;
            }
            ++counters_.disconnects;
            fail(drc == -EAGAIN ? -EIO : drc, "stream lost (poll error), re-opening");
            close_device(true);
            next_attempt_ = std::chrono::steady_clock::now() + std::chrono::milliseconds(options_.backoff.delay_ms(0));
            attempt_ = 1;
            return -EAGAIN;
        }
    }
}

int V4l2Camera::dequeue(Capture& out)
{
    v4l2_buffer buf {};
    v4l2_plane planes[VIDEO_MAX_PLANES] {};
    buf.type = mplane_ ? V4L2_BUF_TYPE_VIDEO_CAPTURE_MPLANE : V4L2_BUF_TYPE_VIDEO_CAPTURE;
    buf.memory = V4L2_MEMORY_MMAP;
    if (mplane_) {
        buf.m.planes = planes;
        buf.length = VIDEO_MAX_PLANES;
    }
    int rc = 0;
    {
        std::lock_guard lock(buffers_->mutex);
        rc = xioctl(fd_, VIDIOC_DQBUF, &buf);
        if (rc == 0) {
            buffers_->slots[buf.index].queued = false;
        }
    }
    if (rc < 0) {
        if (rc != -EAGAIN) {
            ++counters_.errors;
            fail(rc, "VIDIOC_DQBUF: " + errno_text(rc));
        }
        return rc;
    }
    BufferSet::Slot& slot = buffers_->slots[buf.index];
    const auto requeue = [&] {
        std::lock_guard lock(buffers_->mutex);
        buffers_->queue_locked(buf.index);
    };
    if (buf.flags & V4L2_BUF_FLAG_ERROR) {
        ++counters_.buffer_errors;
        sequence_.update(buf.sequence);
        requeue();
        return -EAGAIN;
    }
    int64_t t_ns = 0;
    if ((buf.flags & V4L2_BUF_FLAG_TIMESTAMP_MASK) == V4L2_BUF_FLAG_TIMESTAMP_MONOTONIC) {
        t_ns = static_cast<int64_t>(buf.timestamp.tv_sec) * kNsPerS +
            static_cast<int64_t>(buf.timestamp.tv_usec) * kNsPerUs;
    } else {
        ++counters_.clock_fallbacks;
        t_ns = monotonic_ns();
    }
    sequence_.update(buf.sequence);

    if (format_.compressed) {
        const size_t used = mplane_ ? planes[0].bytesused : buf.bytesused;
        cv::Mat pixels;
        Frame frame = decoded_->acquire(&pixels, buf.sequence, t_ns);
        if (!frame) {
            ++counters_.drops; // every decoded frame is still held downstream
            requeue();
            return -EAGAIN;
        }
        std::string why;
        const int drc = decoder_->decode(static_cast<const uint8_t*>(slot.memory), used, info_.format, pixels.data,
            static_cast<int>(pixels.step[0]), info_.width, info_.height, &why);
        requeue();
        if (drc < 0) {
            ++counters_.decode_errors;
            fail(drc, "frame " + std::to_string(buf.sequence) + ": " + why);
            return -EAGAIN;
        }
        out.frames[0] = std::move(frame);
        out.cameras = 1;
    } else {
        const int views = options_.side_by_side ? 2 : 1;
        slot.holders.store(views, std::memory_order_relaxed);
        buffers_->outstanding.fetch_add(1, std::memory_order_acq_rel);
        for (int v = 0; v < views; ++v) {
            FrameBuffer& fb = slot.views[v];
            fb.sequence = buf.sequence;
            fb.view.t_ns = t_ns;
            fb.refs.store(1, std::memory_order_relaxed);
            out.frames[static_cast<size_t>(v)] = Frame(&fb);
        }
        out.cameras = views;
    }
    out.sequence = captures_++;
    out.t_ns = t_ns;
    ++counters_.captures;
    return 0;
}

} // namespace ocellus
