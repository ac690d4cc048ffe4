#pragma once
// Enumerates V4L2 video devices (/dev/video*): driver, card, bus, capture capability and the pixel
// formats, frame sizes and rates each offers. Used by `ocellus list-cameras`.

#include <string>
#include <vector>

namespace ocellus {

struct V4l2DeviceInfo {
    std::string path;
    std::string driver;
    std::string card;
    std::string bus;
    bool capture = false; // single- or multi-planar video capture
    std::vector<std::string> formats; // "YUYV 640x480 @ 30/1 fps ..." lines
};

// Returns 0, or a negative errno when `dev_dir` cannot be read. Devices that cannot be opened are
// listed with their error as the card name.
int enumerate_v4l2_devices(const std::string& dev_dir, std::vector<V4l2DeviceInfo>* out, std::string* why);

} // namespace ocellus
