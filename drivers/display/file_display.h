#pragma once
// A display that writes what it would show to image files: the host double of the DRM display. Each
// frame is composed exactly as the DRM display composes its scan-out buffer (display.h: centred on black,
// GREY expanded) and written as an 8-bit colour PNG (or any format OpenCV writes, by the extension).
// With "{n}" in the path every frame gets its own file ({n} = frame number from 0); without, each frame
// replaces the last. Writing a file allocates, so this is for tests and previews, not the frame loop.

#include "display/display.h"

#include <memory>
#include <string>
#include <vector>

namespace ocellus {

struct FileDisplayOptions {
    std::string path = "display.png"; // "frame-{n}.png" for one file per frame
    int width = 1024; // pixels of the simulated mode
    int height = 768;
    int refresh_hz = 60;
};

class FileDisplay final : public Display {
public:
    FileDisplay() = default;
    ~FileDisplay() override = default;
    FileDisplay(const FileDisplay&) = delete;
    FileDisplay& operator=(const FileDisplay&) = delete;

    int open(const FileDisplayOptions& options);

    DisplayState state() const override { return state_; }
    const DisplayInfo& info() const override { return info_; }
    int show(const DisplayImage& image) override;
    void close() override;
    DisplayCounters counters() const override { return counters_; }
    const std::string& last_error() const override { return last_error_; }

    // The composed XRGB8888 screen of the last frame (stride width * 4).
    const std::vector<uint8_t>& screen() const { return screen_; }
    // The file the last frame went to.
    const std::string& last_path() const { return last_path_; }

private:
    int fail(int err, std::string message);

    FileDisplayOptions options_;
    DisplayInfo info_;
    DisplayState state_ = DisplayState::Closed;
    DisplayCounters counters_;
    std::string last_error_;
    std::vector<uint8_t> screen_;
    std::string last_path_;
};

// 0 with `out` Configured, or -EINVAL with *why naming the bad option.
int open_file_display(const FileDisplayOptions& options, std::unique_ptr<Display>& out, std::string* why);

} // namespace ocellus
