#pragma once
// The display interface: one full-screen output, the projector. A DRM/KMS implementation (drm_display.h)
// and a file sink for host tests (file_display.h).
//
// Error convention of the drivers room: 0 or a negative errno, the reason in last_error(); every entry
// point checks the state (Closed -> Configured, Faulted after a device error). show() converts the frame
// into the output's XRGB8888 scan-out buffer: GREY is expanded to grey XRGB, XRGB8888 is copied. A frame
// smaller than the mode is centred on black; a larger one is refused (-EINVAL).

#include <cstdint>
#include <string>

namespace ocellus {

enum class DisplayState : uint8_t { Closed, Configured, Faulted };
const char* to_string(DisplayState state);

enum class DisplayFormat : uint8_t {
    Grey8, // one byte per pixel
    Xrgb8888, // four bytes per pixel, little endian B, G, R, X in memory (DRM_FORMAT_XRGB8888)
};
const char* to_string(DisplayFormat format);
int bytes_per_pixel(DisplayFormat format);

// A non-owning view of the pixels to show.
struct DisplayImage {
    const uint8_t* data = nullptr;
    int stride_bytes = 0;
    int width = 0;
    int height = 0;
    DisplayFormat format = DisplayFormat::Grey8;
};

struct DisplayInfo {
    std::string name; // device node and connector ("/dev/dri/card0 Virtual-1"), or the sink's path
    int width = 0; // pixels of the mode
    int height = 0;
    int refresh_hz = 0;
};

struct DisplayCounters {
    uint64_t frames = 0; // frames shown
    uint64_t flips = 0; // page flips completed
    uint64_t flip_timeouts = 0; // flips whose completion event did not come in time
    uint64_t fallbacks = 0; // frames shown with a mode set because a page flip failed
    uint64_t errors = 0; // failed device calls and writes
};

class Display {
public:
    virtual ~Display() = default;

    virtual DisplayState state() const = 0;
    virtual const DisplayInfo& info() const = 0;
    // Shows one frame, waiting for it to be on screen (the flip completed) up to the configured timeout.
    virtual int show(const DisplayImage& image) = 0;
    // Restores what was on screen before (DRM) and frees the buffers. Idempotent.
    virtual void close() = 0;

    virtual DisplayCounters counters() const = 0;
    virtual const std::string& last_error() const = 0;
};

// Checks an image for show() on a `width` x `height` output: data, sizes, stride. Returns 0 or -EINVAL
// with the reason in *why.
int check_image(const DisplayImage& image, int width, int height, std::string* why);

// Writes `image` into an XRGB8888 buffer of width x height (stride in bytes), centred, the border black.
void compose_xrgb(const DisplayImage& image, uint8_t* xrgb, int stride_bytes, int width, int height);

// A test pattern that shows misaligned rows, swapped channels and wrong scaling at a glance: eight colour
// bars over the top half, a horizontal grey ramp below them, and a one-pixel white border. Fills an
// XRGB8888 buffer; the same function makes the image a screendump is compared with.
void fill_test_pattern(uint8_t* xrgb, int stride_bytes, int width, int height);

} // namespace ocellus
