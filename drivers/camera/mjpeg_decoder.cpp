#include "camera/mjpeg_decoder.h"

#include <cerrno>
#include <turbojpeg.h>

namespace ocellus {

MjpegDecoder::MjpegDecoder() : handle_(tjInitDecompress())
{
}

MjpegDecoder::~MjpegDecoder()
{
    if (handle_ != nullptr) {
        tjDestroy(static_cast<tjhandle>(handle_));
    }
}

int MjpegDecoder::header(const uint8_t* data, size_t size, int* width, int* height, std::string* why)
{
    if (handle_ == nullptr) {
        *why = "libturbojpeg did not initialise";
        return -ENOMEM;
    }
    if (data == nullptr || size < 4 || data[0] != 0xff || data[1] != 0xd8) {
        *why = "not a JPEG image (no start-of-image marker)";
        return -EINVAL;
    }
    int subsampling = 0;
    int colourspace = 0;
    if (tjDecompressHeader3(static_cast<tjhandle>(handle_), data, static_cast<unsigned long>(size), width, height,
            &subsampling, &colourspace) != 0) {
        *why = std::string("JPEG header: ") + tjGetErrorStr2(static_cast<tjhandle>(handle_));
        return -EINVAL;
    }
    return 0;
}

int MjpegDecoder::decode(const uint8_t* data, size_t size, PixelFormat format, uint8_t* out, int stride_bytes,
    int width, int height, std::string* why)
{
    int w = 0;
    int h = 0;
    if (int rc = header(data, size, &w, &h, why); rc < 0) {
        return rc;
    }
    if (w != width || h != height) {
        *why = "JPEG is " + std::to_string(w) + "x" + std::to_string(h) + ", expected " + std::to_string(width) + "x" +
            std::to_string(height);
        return -EINVAL;
    }
    int pixel_format = 0;
    switch (format) {
    case PixelFormat::Grey8: pixel_format = TJPF_GRAY; break;
    case PixelFormat::Bgr8: pixel_format = TJPF_BGR; break;
    default: *why = "MJPG decodes to GREY or BGR only"; return -EINVAL;
    }
    const auto handle = static_cast<tjhandle>(handle_);
    if (tjDecompress2(handle, data, static_cast<unsigned long>(size), out, width, stride_bytes, height, pixel_format,
            TJFLAG_FASTDCT) != 0) {
        if (tjGetErrorCode(handle) == TJERR_WARNING) {
            ++warnings_;
            return 0;
        }
        *why = std::string("JPEG data: ") + tjGetErrorStr2(handle);
        return -EINVAL;
    }
    return 0;
}

} // namespace ocellus
