#include "display/file_display.h"

#include <opencv2/core.hpp>
#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>

#include <cerrno>

namespace ocellus {

namespace {

constexpr int kMaxSide = 16384; // DRM's own limit on most drivers

} // namespace

int FileDisplay::fail(int err, std::string message)
{
    last_error_ = std::move(message);
    return err;
}

int FileDisplay::open(const FileDisplayOptions& options)
{
    if (state_ != DisplayState::Closed) {
        return fail(-EBUSY, std::string("display: open while ") + to_string(state_));
    }
    if (options.path.empty()) {
        return fail(-EINVAL, "display: file sink path is empty");
    }
    if (options.width <= 0 || options.height <= 0 || options.width > kMaxSide || options.height > kMaxSide) {
        return fail(-EINVAL,
            "display: file sink size " + std::to_string(options.width) + "x" + std::to_string(options.height) +
                " outside 1.." + std::to_string(kMaxSide));
    }
    if (!cv::haveImageWriter(options.path)) {
        return fail(-EINVAL, "display: no image writer for '" + options.path + "' (use .png)");
    }
    options_ = options;
    info_ = {options.path, options.width, options.height, options.refresh_hz};
    screen_.assign(static_cast<size_t>(options.width) * static_cast<size_t>(options.height) * 4, 0);
    counters_ = {};
    state_ = DisplayState::Configured;
    return 0;
}

int FileDisplay::show(const DisplayImage& image)
{
    if (state_ != DisplayState::Configured) {
        return fail(-EBADFD, std::string("display: show while ") + to_string(state_));
    }
    std::string why;
    if (int err = check_image(image, info_.width, info_.height, &why); err < 0) {
        return fail(err, why);
    }
    compose_xrgb(image, screen_.data(), info_.width * 4, info_.width, info_.height);
    std::string path = options_.path;
    if (const size_t at = path.find("{n}"); at != std::string::npos) {
        path.replace(at, 3, std::to_string(counters_.frames));
    }
    const cv::Mat xrgb(info_.height, info_.width, CV_8UC4, screen_.data());
    cv::Mat bgr;
    cv::cvtColor(xrgb, bgr, cv::COLOR_BGRA2BGR);
    bool written = false;
    try {
        written = cv::imwrite(path, bgr);
    } catch (const cv::Exception& e) {
        ++counters_.errors;
        return fail(-EIO, "display: writing '" + path + "': " + e.what());
    }
    if (!written) {
        ++counters_.errors;
        return fail(-EIO, "display: cannot write '" + path + "'");
    }
    last_path_ = path;
    ++counters_.frames;
    return 0;
}

void FileDisplay::close()
{
    state_ = DisplayState::Closed;
}

int open_file_display(const FileDisplayOptions& options, std::unique_ptr<Display>& out, std::string* why)
{
    auto display = std::make_unique<FileDisplay>();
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
