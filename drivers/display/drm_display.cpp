#include "display/drm_display.h"

#include <sys/mman.h>
#include <system_error>

#include <cerrno>
#include <cstdio>
#include <cstring>
#include <drm_fourcc.h>
#include <fcntl.h>
#include <poll.h>
#include <string>
#include <unistd.h>
#include <vector>
#include <xf86drm.h>
#include <xf86drmMode.h>

namespace ocellus {

namespace {

constexpr int kMaxCards = 16;
constexpr int kBuffers = 2;
constexpr int kBitsPerPixel = 32;

struct DumbBuffer {
    uint32_t handle = 0;
    uint32_t fb_id = 0;
    uint32_t pitch = 0;
    uint64_t size = 0;
    uint8_t* map = nullptr;
};

std::string errno_text(int err)
{
    return std::generic_category().message(err); // thread-safe, unlike strerror()
}

std::string connector_name(const drmModeConnector& connector)
{
    const char* type = drmModeGetConnectorTypeName(connector.connector_type);
    return std::string(type != nullptr ? type : "Unknown") + "-" + std::to_string(connector.connector_type_id);
}

std::string mode_name(const drmModeModeInfo& mode)
{
    return std::to_string(mode.hdisplay) + "x" + std::to_string(mode.vdisplay) + "@" + std::to_string(mode.vrefresh);
}

class DrmDisplay final : public Display {
public:
    DrmDisplay() = default;
    ~DrmDisplay() override { close(); }
    DrmDisplay(const DrmDisplay&) = delete;
    DrmDisplay& operator=(const DrmDisplay&) = delete;

    int open(const DrmDisplayOptions& options);

    DisplayState state() const override { return state_; }
    const DisplayInfo& info() const override { return info_; }
    int show(const DisplayImage& image) override;
    void close() override;
    DisplayCounters counters() const override { return counters_; }
    const std::string& last_error() const override { return last_error_; }

private:
    int fail(int err, std::string message)
    {
        last_error_ = std::move(message);
        return err;
    }
    // Looks for a usable connector, mode and CRTC on the open card. 0, -ENODEV (nothing connected) or
    // -EINVAL (the configured connector or mode is not there).
    int pick_output(const std::string& device);
    int make_buffer(DumbBuffer& buffer);
    void free_buffers();
    int set_crtc(int buffer);
    // Waits for the pending flip's event. 0 when it came, -ETIMEDOUT, or another negative errno.
    int wait_flip(int timeout_ms);
    static void on_flip(int fd, unsigned int sequence, unsigned int tv_sec, unsigned int tv_usec, void* user);

    DrmDisplayOptions options_;
    DisplayInfo info_;
    DisplayState state_ = DisplayState::Closed;
    DisplayCounters counters_;
    std::string last_error_;

    int fd_ = -1;
    uint32_t connector_id_ = 0;
    uint32_t crtc_id_ = 0;
    drmModeModeInfo mode_ {};
    drmModeCrtc* saved_crtc_ = nullptr;
    DumbBuffer buffers_[kBuffers];
    int front_ = 0;
    bool flip_pending_ = false;
    bool flips_work_ = true;
};

int DrmDisplay::pick_output(const std::string& device)
{
    drmModeRes* res = drmModeGetResources(fd_);
    if (res == nullptr) {
        return fail(-ENODEV, "display: " + device + " has no KMS resources (not a display device)");
    }
    int result = -ENODEV;
    std::string connected;
    std::string message = "display: no connected connector on " + device;
    for (int i = 0; i < res->count_connectors && connector_id_ == 0; ++i) {
        drmModeConnector* connector = drmModeGetConnector(fd_, res->connectors[i]);
        if (connector == nullptr) {
            continue;
        }
        const std::string name = connector_name(*connector);
        if (connector->connection == DRM_MODE_CONNECTED && connector->count_modes > 0) {
            connected += (connected.empty() ? "" : ", ") + name;
        }
        const bool wanted = options_.connector.empty() || options_.connector == name;
        if (!wanted || connector->connection != DRM_MODE_CONNECTED || connector->count_modes == 0) {
            drmModeFreeConnector(connector);
            continue;
        }
        // The mode: configured, else preferred, else the first.
        int chosen = -1;
        std::string offered;
        for (int m = 0; m < connector->count_modes; ++m) {
            const drmModeModeInfo& mode = connector->modes[m];
            offered += (offered.empty() ? "" : ", ") + mode_name(mode);
            if (!options_.mode.empty()) {
                const std::string size = std::to_string(mode.hdisplay) + "x" + std::to_string(mode.vdisplay);
                if (chosen < 0 && (options_.mode == size || options_.mode == mode_name(mode))) {
                    chosen = m;
                }
            } else if (chosen < 0 && (mode.type & DRM_MODE_TYPE_PREFERRED) != 0) {
                chosen = m;
            }
        }
        if (chosen < 0 && options_.mode.empty()) {
            chosen = 0;
        }
        if (chosen < 0) {
            message.assign("display: mode '")
                .append(options_.mode)
                .append("' not offered by ")
                .append(name)
                .append(" on ")
                .append(device)
                .append(" (offers ")
                .append(offered)
                .append(")");
            result = -EINVAL;
            drmModeFreeConnector(connector);
            break;
        }
        // The CRTC: the one the current encoder drives, else the first any encoder can drive.
        uint32_t crtc = 0;
        if (connector->encoder_id != 0) {
            if (drmModeEncoder* encoder = drmModeGetEncoder(fd_, connector->encoder_id); encoder != nullptr) {
                crtc = encoder->crtc_id;
                drmModeFreeEncoder(encoder);
            }
        }
        for (int e = 0; e < connector->count_encoders && crtc == 0; ++e) {
            drmModeEncoder* encoder = drmModeGetEncoder(fd_, connector->encoders[e]);
            if (encoder == nullptr) {
                continue;
            }
            for (int c = 0; c < res->count_crtcs && crtc == 0; ++c) {
                if ((encoder->possible_crtcs & (1u << c)) != 0) {
                    crtc = res->crtcs[c];
                }
            }
            drmModeFreeEncoder(encoder);
        }
        if (crtc == 0) {
            message.assign("display: no CRTC can drive ").append(name).append(" on ").append(device);
            drmModeFreeConnector(connector);
            continue;
        }
        connector_id_ = connector->connector_id;
        crtc_id_ = crtc;
        mode_ = connector->modes[chosen];
        info_ = {(device + " ").append(name), mode_.hdisplay, mode_.vdisplay, static_cast<int>(mode_.vrefresh)};
        result = 0;
        drmModeFreeConnector(connector);
    }
    drmModeFreeResources(res);
    if (result == -ENODEV && !options_.connector.empty()) {
        message = "display: connector '" + options_.connector + "' not connected on " + device +
            (connected.empty() ? " (none is)" : " (connected: " + connected + ")");
        result = -EINVAL;
    }
    return result == 0 ? 0 : fail(result, message);
}

int DrmDisplay::make_buffer(DumbBuffer& buffer)
{
    const uint32_t width = mode_.hdisplay;
    const uint32_t height = mode_.vdisplay;
    if (drmModeCreateDumbBuffer(fd_, width, height, kBitsPerPixel, 0, &buffer.handle, &buffer.pitch, &buffer.size) !=
        0) {
        const int err = -errno;
        return fail(err, std::string("display: cannot create a dumb buffer: ") + errno_text(-err));
    }
    const uint32_t handles[4] = {buffer.handle, 0, 0, 0};
    const uint32_t pitches[4] = {buffer.pitch, 0, 0, 0};
    const uint32_t offsets[4] = {0, 0, 0, 0};
    if (drmModeAddFB2(fd_, width, height, DRM_FORMAT_XRGB8888, handles, pitches, offsets, &buffer.fb_id, 0) != 0) {
        const int err = -errno;
        return fail(err, std::string("display: cannot add an XRGB8888 framebuffer: ") + errno_text(-err));
    }
    uint64_t offset = 0;
    if (drmModeMapDumbBuffer(fd_, buffer.handle, &offset) != 0) {
        const int err = -errno;
        return fail(err, std::string("display: cannot map a dumb buffer: ") + errno_text(-err));
    }
    void* map = mmap(nullptr, buffer.size, PROT_READ | PROT_WRITE, MAP_SHARED, fd_, static_cast<off_t>(offset));
    if (map == MAP_FAILED) {
        const int err = -errno;
        return fail(err, std::string("display: mmap of a dumb buffer: ") + errno_text(-err));
    }
    buffer.map = static_cast<uint8_t*>(map);
    std::memset(buffer.map, 0, buffer.size);
    return 0;
}

void DrmDisplay::free_buffers()
{
    for (DumbBuffer& buffer : buffers_) {
        if (buffer.map != nullptr) {
            munmap(buffer.map, buffer.size);
        }
        if (buffer.fb_id != 0) {
            drmModeRmFB(fd_, buffer.fb_id);
        }
        if (buffer.handle != 0) {
            drmModeDestroyDumbBuffer(fd_, buffer.handle);
        }
        buffer = {};
    }
}

int DrmDisplay::set_crtc(int buffer)
{
    if (drmModeSetCrtc(fd_, crtc_id_, buffers_[buffer].fb_id, 0, 0, &connector_id_, 1, &mode_) != 0) {
        const int err = -errno;
        ++counters_.errors;
        std::string message = std::string("display: mode set on ") + info_.name + " failed: " + errno_text(-err);
        if (err == -EACCES || err == -EPERM) {
            message += " (another process is DRM master: stop the compositor or console manager)";
        }
        return fail(err, message);
    }
    return 0;
}

void DrmDisplay::on_flip(int, unsigned int, unsigned int, unsigned int, void* user)
{
    auto* self = static_cast<DrmDisplay*>(user);
    self->flip_pending_ = false;
    ++self->counters_.flips;
}

int DrmDisplay::wait_flip(int timeout_ms)
{
    drmEventContext context {};
    context.version = 2;
    context.page_flip_handler = &DrmDisplay::on_flip;
    pollfd pfd {fd_, POLLIN, 0};
    while (flip_pending_) {
        const int n = poll(&pfd, 1, timeout_ms);
        if (n < 0) {
            if (errno == EINTR) {
                continue;
            }
            return -errno;
        }
        if (n == 0) {
            return -ETIMEDOUT;
        }
        if (drmHandleEvent(fd_, &context) != 0) {
            return -EIO;
        }
    }
    return 0;
}

int DrmDisplay::open(const DrmDisplayOptions& options)
{
    if (state_ != DisplayState::Closed) {
        return fail(-EBUSY, std::string("display: open while ") + to_string(state_));
    }
    if (options.flip_timeout_ms <= 0) {
        return fail(-EINVAL, "display: flip_timeout_ms must be positive");
    }
    options_ = options;
    std::vector<std::string> candidates;
    if (!options.device.empty()) {
        candidates.push_back(options.device);
    } else {
        for (int i = 0; i < kMaxCards; ++i) {
            const std::string path = "/dev/dri/card" + std::to_string(i);
            if (access(path.c_str(), F_OK) == 0) {
                candidates.push_back(path);
            }
        }
        if (candidates.empty()) {
            return fail(-ENODEV, "display: no DRM device (/dev/dri/card*)");
        }
    }
    int err = -ENODEV;
    std::string reasons;
    for (const std::string& device : candidates) {
        fd_ = ::open(device.c_str(), O_RDWR | O_CLOEXEC);
        if (fd_ < 0) {
            err = -errno;
            reasons += (reasons.empty() ? "" : "; ") + ("display: cannot open " + device + ": " + errno_text(errno));
            continue;
        }
        connector_id_ = 0;
        err = pick_output(device);
        if (err == 0) {
            break;
        }
        reasons += (reasons.empty() ? "" : "; ") + last_error_;
        ::close(fd_);
        fd_ = -1;
        if (err == -EINVAL) {
            break; // a configured connector or mode that is not there: say so, do not try other cards
        }
    }
    if (fd_ < 0) {
        return fail(err, reasons);
    }
    saved_crtc_ = drmModeGetCrtc(fd_, crtc_id_);
    for (DumbBuffer& buffer : buffers_) {
        if (err = make_buffer(buffer); err < 0) {
            const std::string why = last_error_;
            close();
            return fail(err, why);
        }
    }
    front_ = 0;
    if (err = set_crtc(front_); err < 0) {
        const std::string why = last_error_;
        close();
        return fail(err, why);
    }
    flips_work_ = options.page_flip;
    flip_pending_ = false;
    counters_ = {};
    state_ = DisplayState::Configured;
    return 0;
}

int DrmDisplay::show(const DisplayImage& image)
{
    if (state_ != DisplayState::Configured) {
        return fail(-EBADFD, std::string("display: show while ") + to_string(state_));
    }
    std::string why;
    if (int err = check_image(image, info_.width, info_.height, &why); err < 0) {
        return fail(err, why);
    }
    if (flip_pending_) {
        // The last flip's event never came in time: give it one more timeout, then force a mode set.
        if (wait_flip(options_.flip_timeout_ms) < 0) {
            flip_pending_ = false;
            if (int err = set_crtc(front_); err < 0) {
                return err;
            }
        }
    }
    const int back = 1 - front_;
    DumbBuffer& buffer = buffers_[back];
    compose_xrgb(image, buffer.map, static_cast<int>(buffer.pitch), info_.width, info_.height);
    if (flips_work_) {
        if (drmModePageFlip(fd_, crtc_id_, buffer.fb_id, DRM_MODE_PAGE_FLIP_EVENT, this) == 0) {
            flip_pending_ = true;
            front_ = back;
            ++counters_.frames;
            const int err = wait_flip(options_.flip_timeout_ms);
            if (err == -ETIMEDOUT) {
                ++counters_.flip_timeouts;
            } else if (err < 0) {
                ++counters_.errors;
                if (err == -ENODEV || err == -EIO) {
                    state_ = DisplayState::Faulted;
                }
                return fail(err, std::string("display: waiting for a page flip: ") + errno_text(-err));
            }
            return 0;
        }
        const int flip_errno = errno;
        if (flip_errno == ENODEV) {
            state_ = DisplayState::Faulted;
            ++counters_.errors;
            return fail(-ENODEV, "display: " + info_.name + " is gone");
        }
        if (flip_errno != EBUSY) {
            flips_work_ = false; // the driver does not flip: mode-set from now on
        }
    }
    if (int err = set_crtc(back); err < 0) {
        if (err == -ENODEV) {
            state_ = DisplayState::Faulted;
        }
        return err;
    }
    front_ = back;
    ++counters_.fallbacks;
    ++counters_.frames;
    return 0;
}

void DrmDisplay::close()
{
    if (fd_ >= 0) {
        if (flip_pending_) {
            wait_flip(options_.flip_timeout_ms);
            flip_pending_ = false;
        }
        if (saved_crtc_ != nullptr) {
            if (saved_crtc_->mode_valid != 0) {
                drmModeSetCrtc(fd_, saved_crtc_->crtc_id, saved_crtc_->buffer_id, saved_crtc_->x, saved_crtc_->y,
                    &connector_id_, 1, &saved_crtc_->mode);
            }
            drmModeFreeCrtc(saved_crtc_);
            saved_crtc_ = nullptr;
        }
        free_buffers();
        ::close(fd_);
        fd_ = -1;
    }
    state_ = DisplayState::Closed;
}

} // namespace

int open_drm_display(const DrmDisplayOptions& options, std::unique_ptr<Display>& out, std::string* why)
{
    auto display = std::make_unique<DrmDisplay>();
    if (int err = display->open(options); err < 0) {
        if (why != nullptr) {
            *why = display->last_error();
        }
        return err;
    }
    out = std::move(display);
    return 0;
}

} // namespace ocellus
