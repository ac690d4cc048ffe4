#include "display/display.h"

#include <cerrno>
#include <cstddef>
#include <cstring>

namespace ocellus {

const char* to_string(DisplayState state)
{
    switch (state) {
    case DisplayState::Closed: return "closed";
    case DisplayState::Configured: return "configured";
    case DisplayState::Faulted: return "faulted";
    }
    return "?";
}

const char* to_string(DisplayFormat format)
{
    switch (format) {
    case DisplayFormat::Grey8: return "GREY";
    case DisplayFormat::Xrgb8888: return "XRGB8888";
    }
    return "?";
}

int bytes_per_pixel(DisplayFormat format)
{
    return format == DisplayFormat::Xrgb8888 ? 4 : 1;
}

int check_image(const DisplayImage& image, int width, int height, std::string* why)
{
    auto bad = [why](std::string message) {
        if (why != nullptr) {
            *why = std::move(message);
        }
        return -EINVAL;
    };
    if (image.format != DisplayFormat::Grey8 && image.format != DisplayFormat::Xrgb8888) {
        return bad("display: unknown pixel format " + std::to_string(static_cast<int>(image.format)));
    }
    if (image.data == nullptr || image.width <= 0 || image.height <= 0) {
        return bad("display: empty image");
    }
    if (image.stride_bytes < image.width * bytes_per_pixel(image.format)) {
        return bad("display: stride " + std::to_string(image.stride_bytes) + " bytes is less than a " +
            to_string(image.format) + " row of " + std::to_string(image.width) + " pixels");
    }
    if (image.width > width || image.height > height) {
        return bad("display: image " + std::to_string(image.width) + "x" + std::to_string(image.height) +
            " larger than the mode " + std::to_string(width) + "x" + std::to_string(height));
    }
    return 0;
}

void compose_xrgb(const DisplayImage& image, uint8_t* xrgb, int stride_bytes, int width, int height)
{
    const int x0 = (width - image.width) / 2;
    const int y0 = (height - image.height) / 2;
    const bool border = image.width != width || image.height != height;
    for (int y = 0; y < height; ++y) {
        uint8_t* row = xrgb + static_cast<ptrdiff_t>(y) * stride_bytes;
        const int sy = y - y0;
        if (sy < 0 || sy >= image.height) {
            std::memset(row, 0, static_cast<size_t>(width) * 4);
            continue;
        }
        if (border) {
            std::memset(row, 0, static_cast<size_t>(x0) * 4);
            std::memset(row + static_cast<ptrdiff_t>(x0 + image.width) * 4, 0,
                static_cast<size_t>(width - x0 - image.width) * 4);
        }
        const uint8_t* src = image.data + static_cast<ptrdiff_t>(sy) * image.stride_bytes;
        uint8_t* dst = row + static_cast<ptrdiff_t>(x0) * 4;
        if (image.format == DisplayFormat::Xrgb8888) {
            std::memcpy(dst, src, static_cast<size_t>(image.width) * 4);
            continue;
        }
        for (int x = 0; x < image.width; ++x) {
            const uint32_t v = src[x];
            const uint32_t pixel = v | (v << 8) | (v << 16);
            std::memcpy(dst + static_cast<ptrdiff_t>(x) * 4, &pixel, 4);
        }
    }
}

void fill_test_pattern(uint8_t* xrgb, int stride_bytes, int width, int height)
{
    // White, yellow, cyan, green, magenta, red, blue, black (SMPTE order), as 0xRRGGBB.
    static constexpr uint32_t kBars[8] = {
        0xffffff, 0xffff00, 0x00ffff, 0x00ff00, 0xff00ff, 0xff0000, 0x0000ff, 0x000000};
    constexpr uint32_t kWhite = 0xffffff;
    for (int y = 0; y < height; ++y) {
        uint8_t* row = xrgb + static_cast<ptrdiff_t>(y) * stride_bytes;
        for (int x = 0; x < width; ++x) {
            uint32_t pixel = 0;
            if (x == 0 || y == 0 || x == width - 1 || y == height - 1) {
                pixel = kWhite;
            } else if (y < height / 2) {
                pixel = kBars[static_cast<size_t>(x) * 8 / static_cast<size_t>(width)];
            } else {
                const uint32_t v = static_cast<uint32_t>(x * 256 / width);
                pixel = v | (v << 8) | (v << 16);
            }
            std::memcpy(row + static_cast<ptrdiff_t>(x) * 4, &pixel, 4);
        }
    }
}

} // namespace ocellus
