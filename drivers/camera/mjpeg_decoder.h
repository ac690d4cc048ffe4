#pragma once
// Decodes Motion-JPEG frames (USB cameras deliver MJPG at rates their bus cannot carry raw) with
// libturbojpeg into memory the caller sized beforehand, so that the frame loop does not allocate.
// libturbojpeg rather than OpenCV's imdecode: it decodes straight into a caller's buffer (imdecode
// allocates a new Mat per frame), it reads the header without decoding, and it decodes to 8-bit grey
// directly, skipping the colour conversion for grey pipelines.

#include "core/image.h"

#include <cstddef>
#include <cstdint>
#include <string>

namespace ocellus {

class MjpegDecoder {
public:
    MjpegDecoder();
    ~MjpegDecoder();
    MjpegDecoder(const MjpegDecoder&) = delete;
    MjpegDecoder& operator=(const MjpegDecoder&) = delete;

    // Reads the size of a JPEG image. 0 or -EINVAL with `why`.
    int header(const uint8_t* data, size_t size, int* width, int* height, std::string* why);
    // Decodes into `out` (Grey8 or Bgr8, continuous, of the image's size). 0 or -EINVAL with `why`
    // naming what is wrong (corrupt data, size mismatch). Damaged-but-decodable data (libjpeg
    // warnings) decodes and counts in warnings().
    int decode(const uint8_t* data, size_t size, PixelFormat format, uint8_t* out, int stride_bytes, int width,
        int height, std::string* why);

    uint64_t warnings() const { return warnings_; }

private:
    void* handle_ = nullptr;
    uint64_t warnings_ = 0;
};

} // namespace ocellus
