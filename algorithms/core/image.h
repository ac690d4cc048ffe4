#pragma once
// ImageView: a non-owning view of one image in memory, the only way pixels enter an algorithm.
// The memory belongs to whoever handed out the view (usually a driver frame handle); the view is
// valid for as long as that owner keeps it alive.

#include <opencv2/core/mat.hpp>

#include <cstdint>
#include <string_view>

namespace ocellus {

enum class PixelFormat : uint8_t {
    Grey8, // 8-bit luminance
    Grey16, // 16-bit luminance, little endian
    Bgr8, // 8-bit interleaved B, G, R (OpenCV's order)
    Yuyv, // packed 4:2:2, Y0 U Y1 V
    Nv12, // planar Y, then interleaved UV at half resolution
};

std::string_view to_string(PixelFormat format);
// The cv::Mat element type of the first plane (CV_8UC1, CV_16UC1, CV_8UC3, CV_8UC2).
int mat_type(PixelFormat format);
int bytes_per_pixel(PixelFormat format); // of the first plane; Yuyv counts 2, Nv12 counts 1

struct ImageView {
    const uint8_t* data = nullptr;
    int stride_bytes = 0; // bytes from one row to the next (of the first plane)
    int width = 0; // pixels
    int height = 0; // rows (of the first plane)
    PixelFormat format = PixelFormat::Grey8;
    int64_t t_ns = 0; // exposure timestamp

    bool empty() const { return data == nullptr || width <= 0 || height <= 0; }

    // A cv::Mat header over the same memory (no copy). For Nv12 this covers the Y plane only.
    // The Mat is read-only by contract: it aliases driver memory.
    cv::Mat mat() const;
};

// Makes a view over a continuous cv::Mat of type CV_8UC1 (Grey8), CV_16UC1 (Grey16) or CV_8UC3 (Bgr8).
ImageView view_of(const cv::Mat& image, int64_t t_ns);

// Converts any view to 8-bit grey into `out` (re-using its memory when the size matches).
void to_grey(const ImageView& in, cv::Mat& out);

// Converts any view to BGR into `out` (re-using its memory when the size matches).
void to_bgr(const ImageView& in, cv::Mat& out);

} // namespace ocellus
