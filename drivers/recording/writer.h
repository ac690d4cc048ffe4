#pragma once
// RecordingWriter: writes captures, odometry and GPIO edges as an EuRoC/ASL recording (see asl.h).
//
// Crash safety: each image is encoded to cam<N>/data/<t>.png.tmp, optionally fsync'ed, renamed to
// <t>.png, and only THEN is its line appended to cam<N>/data.csv with a single write(2) (and
// fdatasync when `fsync` is set). So after kill -9 at any moment every frame named in an index is
// complete; a left-over *.png.tmp is ignored by the reader. With `fsync` the same holds after a power
// cut (the data folder is fsync'ed after each rename too); without it only after a process crash.
//
// A recording is never overwritten: create() refuses an existing non-empty folder.
// Errors follow the drivers' convention: 0 or a negative errno, the reason in last_error().
// Not thread-safe: one writer thread (the recorder) owns the object.

#include "camera/camera.h"
#include "core/types.h"
#include "recording/asl.h"

#include <cstdint>
#include <memory>
#include <string>
#include <vector>

namespace ocellus {

struct RecordingCounters {
    uint64_t captures = 0; // captures written (all cameras)
    uint64_t images = 0; // image files written
    uint64_t bytes = 0; // bytes of image files written
    uint64_t odometry = 0; // odometry rows
    uint64_t gpio = 0; // gpio rows
    uint64_t errors = 0; // failed writes (nothing was added to any index)
    uint64_t out_of_order = 0; // captures refused because their t_ns was not increasing
};

class RecordingWriter {
public:
    // Creates `dir` (and its parents), cam0/ (and cam1/ for info.cameras == 2) with data/, data.csv
    // and a sensor.yaml from info.calibration, info.width/height and info.rate_hz. Returns nullptr
    // with the reason in *why when `dir` exists and is not empty, or on any I/O failure.
    static std::unique_ptr<RecordingWriter> create(
        const std::string& dir, const CameraInfo& info, bool fsync, std::string* why);
    ~RecordingWriter();
    RecordingWriter(const RecordingWriter&) = delete;
    RecordingWriter& operator=(const RecordingWriter&) = delete;

    // Writes frames[0..info.cameras) of the capture under capture.t_ns (cam1 shares cam0's timestamp
    // so the pair matches by equal timestamps). -EINVAL when the capture has fewer frames than the
    // recording has cameras or its t_ns is not after the previous one, -EIO (or the errno) on a
    // failed write; on failure no index line is added.
    int write(const Capture& capture);
    // Appends a row to odometry.csv (created on first use). -EINVAL if t_ns is not increasing.
    int write_odometry(const OdometrySample& sample);
    // Appends a row to gpio.csv (created on first use). -EINVAL if t_ns goes backwards.
    int write_gpio(const asl::GpioEvent& event);

    const RecordingCounters& counters() const { return counters_; }
    const std::string& last_error() const { return last_error_; }
    const std::string& dir() const { return dir_; }

private:
    RecordingWriter() = default;
    int fail(int err, std::string why);
    int append(int fd, const std::string& line, const std::string& path);
    int write_image(int camera, const ImageView& view, int64_t t_ns);

    std::string dir_;
    CameraInfo info_;
    bool fsync_ = false;
    int index_fd_[kMaxCameras] = {-1, -1};
    int data_dir_fd_[kMaxCameras] = {-1, -1};
    int odometry_fd_ = -1;
    int gpio_fd_ = -1;
    int64_t last_t_ns_ = INT64_MIN;
    int64_t last_odometry_t_ns_ = INT64_MIN;
    int64_t last_gpio_t_ns_ = INT64_MIN;
    std::vector<unsigned char> encoded_; // re-used PNG buffer
    cv::Mat converted_; // re-used conversion buffer for YUYV/NV12 frames
    RecordingCounters counters_;
    std::string last_error_;
};

} // namespace ocellus
