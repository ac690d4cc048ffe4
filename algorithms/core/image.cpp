#include "core/image.h"

#include <opencv2/imgproc.hpp>

namespace ocellus {

std::string_view to_string(PixelFormat format)
{
    switch (format) {
    case PixelFormat::Grey8: return "GREY";
    case PixelFormat::Grey16: return "Y16";
    case PixelFormat::Bgr8: return "BGR3";
    case PixelFormat::Yuyv: return "YUYV";
    case PixelFormat::Nv12: return "NV12";
    }
    return "?";
}

int bytes_per_pixel(PixelFormat format)
{
    switch (format) {
    case PixelFormat::Grey8: return 1;
    case PixelFormat::Grey16: return 2;
    case PixelFormat::Bgr8: return 3;
    case PixelFormat::Yuyv: return 2;
    case PixelFormat::Nv12: return 1;
    }
    return 1;
}

int mat_type(PixelFormat format)
{
    switch (format) {
    case PixelFormat::Grey8: return CV_8UC1;
    case PixelFormat::Grey16: return CV_16UC1;
    case PixelFormat::Bgr8: return CV_8UC3;
    case PixelFormat::Yuyv: return CV_8UC2;
    case PixelFormat::Nv12: return CV_8UC1;
    }
    return CV_8UC1;
}

cv::Mat ImageView::mat() const
{
    if (empty()) {
        return {};
    }
    // cv::Mat has no const-data constructor; the view's contract keeps it read-only.
    return cv::Mat(height, width, mat_type(format), const_cast<uint8_t*>(data), static_cast<size_t>(stride_bytes));
}

ImageView view_of(const cv::Mat& image, int64_t t_ns)
{
    ImageView v;
    if (image.empty()) {
        return v;
    }
    switch (image.type()) {
    case CV_8UC1: v.format = PixelFormat::Grey8; break;
    case CV_16UC1: v.format = PixelFormat::Grey16; break;
    case CV_8UC3: v.format = PixelFormat::Bgr8; break;
    default: return v;
    }
    v.data = image.data;
    v.stride_bytes = static_cast<int>(image.step[0]);
    v.width = image.cols;
    v.height = image.rows;
    v.t_ns = t_ns;
    return v;
}

void to_grey(const ImageView& in, cv::Mat& out)
{
    const cv::Mat m = in.mat();
    switch (in.format) {
    case PixelFormat::Grey8: m.copyTo(out); break;
    case PixelFormat::Grey16: m.convertTo(out, CV_8U, 1.0 / 256.0); break;
    case PixelFormat::Bgr8: cv::cvtColor(m, out, cv::COLOR_BGR2GRAY); break;
    case PixelFormat::Yuyv: cv::cvtColor(m, out, cv::COLOR_YUV2GRAY_YUYV); break;
    case PixelFormat::Nv12: m.copyTo(out); break; // the Y plane is the grey image
    }
}

void to_bgr(const ImageView& in, cv::Mat& out)
{
    const cv::Mat m = in.mat();
    switch (in.format) {
    case PixelFormat::Grey8: cv::cvtColor(m, out, cv::COLOR_GRAY2BGR); break;
    case PixelFormat::Grey16: {
        cv::Mat grey;
        m.convertTo(grey, CV_8U, 1.0 / 256.0);
        cv::cvtColor(grey, out, cv::COLOR_GRAY2BGR);
        break;
    }
    case PixelFormat::Bgr8: m.copyTo(out); break;
    case PixelFormat::Yuyv: cv::cvtColor(m, out, cv::COLOR_YUV2BGR_YUYV); break;
    case PixelFormat::Nv12: {
        const cv::Mat both(
            in.height * 3 / 2, in.width, CV_8UC1, const_cast<uint8_t*>(in.data), static_cast<size_t>(in.stride_bytes));
        cv::cvtColor(both, out, cv::COLOR_YUV2BGR_NV12);
        break;
    }
    }
}

} // namespace ocellus
