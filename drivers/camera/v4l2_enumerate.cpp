#include "camera/v4l2_enumerate.h"

#include <linux/videodev2.h>
#include <sys/ioctl.h>
#include <system_error>

#include <algorithm>
#include <cerrno>
#include <cstring>
#include <fcntl.h>
#include <filesystem>
#include <unistd.h>

namespace ocellus {

namespace {

int xioctl(int fd, unsigned long request, void* arg)
{
    int rc = 0;
    do {
        rc = ioctl(fd, request, arg);
    } while (rc < 0 && errno == EINTR);
    return rc;
}

std::string fourcc_text(uint32_t f)
{
    std::string s(4, ' ');
    for (int i = 0; i < 4; ++i) {
        s[static_cast<std::size_t>(i)] = static_cast<char>((f >> (8 * i)) & 0xff);
    }
    return s;
}

std::string rates(int fd, uint32_t fourcc, uint32_t width, uint32_t height)
{
    std::string out;
    v4l2_frmivalenum iv {};
    iv.pixel_format = fourcc;
    iv.width = width;
    iv.height = height;
    for (iv.index = 0; xioctl(fd, VIDIOC_ENUM_FRAMEINTERVALS, &iv) == 0; ++iv.index) {
        if (iv.type != V4L2_FRMIVAL_TYPE_DISCRETE) {
            out += " (continuous rates)";
            break;
        }
        out += " " + std::to_string(iv.discrete.denominator) + "/" + std::to_string(iv.discrete.numerator) + " fps";
    }
    return out;
}

void list_formats(int fd, uint32_t buf_type, V4l2DeviceInfo* info)
{
    v4l2_fmtdesc desc {};
    desc.type = buf_type;
    for (desc.index = 0; xioctl(fd, VIDIOC_ENUM_FMT, &desc) == 0; ++desc.index) {
        const std::string name = fourcc_text(desc.pixelformat);
        v4l2_frmsizeenum size {};
        size.pixel_format = desc.pixelformat;
        bool any = false;
        for (size.index = 0; xioctl(fd, VIDIOC_ENUM_FRAMESIZES, &size) == 0; ++size.index) {
            any = true;
            if (size.type == V4L2_FRMSIZE_TYPE_DISCRETE) {
                info->formats.push_back(name + " " + std::to_string(size.discrete.width) + "x" +
                    std::to_string(size.discrete.height) +
                    rates(fd, desc.pixelformat, size.discrete.width, size.discrete.height));
            } else {
                info->formats.push_back(name + " " + std::to_string(size.stepwise.min_width) + "x" +
                    std::to_string(size.stepwise.min_height) + " to " + std::to_string(size.stepwise.max_width) + "x" +
                    std::to_string(size.stepwise.max_height));
                break;
            }
        }
        if (!any) {
            info->formats.push_back(name);
        }
    }
}

} // namespace

int enumerate_v4l2_devices(const std::string& dev_dir, std::vector<V4l2DeviceInfo>* out, std::string* why)
{
    std::error_code ec;
    std::filesystem::directory_iterator it(dev_dir, ec);
    if (ec) {
        *why = dev_dir + ": " + ec.message();
        return -ec.value();
    }
    std::vector<std::string> paths;
    for (const auto& entry : it) {
        const std::string name = entry.path().filename().string();
        if (name.rfind("video", 0) == 0) {
            paths.push_back(entry.path().string());
        }
    }
    std::sort(paths.begin(), paths.end());
    for (const std::string& path : paths) {
        V4l2DeviceInfo info;
        info.path = path;
        const int fd = open(path.c_str(), O_RDWR | O_NONBLOCK | O_CLOEXEC);
        if (fd < 0) {
            info.card = "cannot open: " + std::generic_category().message(errno);
            out->push_back(std::move(info));
            continue;
        }
        v4l2_capability cap {};
        if (xioctl(fd, VIDIOC_QUERYCAP, &cap) == 0) {
            info.driver = reinterpret_cast<const char*>(cap.driver);
            info.card = reinterpret_cast<const char*>(cap.card);
            info.bus = reinterpret_cast<const char*>(cap.bus_info);
            const uint32_t caps = (cap.capabilities & V4L2_CAP_DEVICE_CAPS) ? cap.device_caps : cap.capabilities;
            if (caps & V4L2_CAP_VIDEO_CAPTURE) {
                info.capture = true;
                list_formats(fd, V4L2_BUF_TYPE_VIDEO_CAPTURE, &info);
            } else if (caps & V4L2_CAP_VIDEO_CAPTURE_MPLANE) {
                info.capture = true;
                list_formats(fd, V4L2_BUF_TYPE_VIDEO_CAPTURE_MPLANE, &info);
            }
        } else {
            info.card = "not a V4L2 device: " + std::generic_category().message(errno);
        }
        close(fd);
        out->push_back(std::move(info));
    }
    return 0;
}

} // namespace ocellus
