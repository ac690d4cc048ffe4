#include "recording/writer.h"

#include <sys/stat.h>
#include <system_error>

#include <opencv2/imgcodecs.hpp>

#include <cerrno>
#include <fcntl.h>
#include <filesystem>
#include <unistd.h>

namespace ocellus {

namespace {

namespace fs = std::filesystem;

constexpr mode_t kFileMode = 0644;
constexpr int kPngCompression = 3; // OpenCV's default: fast enough for 30 Hz VGA on a Cortex-A

std::string errno_text(int err)
{
    return std::generic_category().message(err); // thread-safe, unlike strerror()
}

// Writes all of `data`, retrying on EINTR and short writes. Returns 0 or -errno.
int write_all(int fd, const void* data, std::size_t size)
{
    const auto* p = static_cast<const unsigned char*>(data);
    while (size > 0) {
        const ssize_t n = ::write(fd, p, size);
        if (n < 0) {
            if (errno == EINTR) {
                continue;
            }
            return -errno;
        }
        p += n;
        size -= static_cast<std::size_t>(n);
    }
    return 0;
}

int open_append(const std::string& path, bool create_new)
{
    const int flags = O_WRONLY | O_APPEND | O_CLOEXEC | (create_new ? (O_CREAT | O_EXCL) : 0);
    return ::open(path.c_str(), flags, kFileMode);
}

void close_fd(int& fd)
{
    if (fd >= 0) {
        ::close(fd);
        fd = -1;
    }
}

} // namespace

std::unique_ptr<RecordingWriter> RecordingWriter::create(
    const std::string& dir, const CameraInfo& info, bool fsync, std::string* why)
{
    std::string local_why;
    std::string& reason = why != nullptr ? *why : local_why;
    if (dir.empty()) {
        reason = "recording folder not set";
        return nullptr;
    }
    if (info.cameras < 1 || info.cameras > kMaxCameras) {
        reason = dir + ": cannot record " + std::to_string(info.cameras) + " cameras";
        return nullptr;
    }
    std::error_code ec;
    if (fs::exists(dir, ec)) {
        if (!fs::is_directory(dir, ec)) {
            reason = dir + ": exists and is not a folder";
            return nullptr;
        }
        if (!fs::is_empty(dir, ec) || ec) {
            reason = dir + ": folder exists and is not empty; refusing to overwrite a recording";
            return nullptr;
        }
    }
    fs::create_directories(dir, ec);
    if (ec) {
        reason = dir + ": cannot create folder: " + ec.message();
        return nullptr;
    }

    std::unique_ptr<RecordingWriter> w(new RecordingWriter());
    w->dir_ = dir;
    w->info_ = info;
    w->fsync_ = fsync;
    for (int c = 0; c < info.cameras; ++c) {
        const std::string cam = dir + "/cam" + std::to_string(c);
        fs::create_directories(cam + "/data", ec);
        if (ec) {
            reason = cam + "/data: cannot create folder: " + ec.message();
            return nullptr;
        }
        asl::SensorInfo sensor;
        sensor.comment = info.name.empty() ? "ocellus cam" + std::to_string(c) : info.name + " cam" + std::to_string(c);
        sensor.calibration = info.calibration[c];
        sensor.width = info.width;
        sensor.height = info.height;
        sensor.rate_hz = info.rate_hz;
        const std::string yaml = asl::format_sensor_yaml(sensor);
        const std::string yaml_path = cam + "/sensor.yaml";
        int fd = ::open(yaml_path.c_str(), O_WRONLY | O_CREAT | O_EXCL | O_CLOEXEC, kFileMode);
        if (fd < 0 || write_all(fd, yaml.data(), yaml.size()) != 0 || (fsync && ::fsync(fd) != 0)) {
            reason = yaml_path + ": " + errno_text(errno);
            if (fd >= 0) {
                ::close(fd);
            }
            return nullptr;
        }
        ::close(fd);

        const std::string index_path = cam + "/data.csv";
        w->index_fd_[c] = open_append(index_path, true);
        const std::string header = std::string(asl::kIndexHeader) + "\n";
        if (w->index_fd_[c] < 0 || write_all(w->index_fd_[c], header.data(), header.size()) != 0) {
            reason = index_path + ": " + errno_text(errno);
            return nullptr;
        }
        w->data_dir_fd_[c] = ::open((cam + "/data").c_str(), O_RDONLY | O_DIRECTORY | O_CLOEXEC);
        if (w->data_dir_fd_[c] < 0) {
            reason = cam + "/data: " + errno_text(errno);
            return nullptr;
        }
    }
    return w;
}

RecordingWriter::~RecordingWriter()
{
    for (int c = 0; c < kMaxCameras; ++c) {
        if (fsync_ && index_fd_[c] >= 0) {
            ::fdatasync(index_fd_[c]);
        }
        close_fd(index_fd_[c]);
        close_fd(data_dir_fd_[c]);
    }
    close_fd(odometry_fd_);
    close_fd(gpio_fd_);
}

int RecordingWriter::fail(int err, std::string why)
{
    ++counters_.errors;
    last_error_ = std::move(why);
    return err;
}

int RecordingWriter::append(int fd, const std::string& line, const std::string& path)
{
    // One write(2) per line: a kill between lines leaves whole lines only.
    int rc = write_all(fd, line.data(), line.size());
    if (rc == 0 && fsync_ && ::fdatasync(fd) != 0) {
        rc = -errno;
    }
    if (rc != 0) {
        return fail(rc, path + ": " + errno_text(-rc));
    }
    return 0;
}

int RecordingWriter::write_image(int camera, const ImageView& view, int64_t t_ns)
{
    const std::string data_dir = dir_ + "/cam" + std::to_string(camera) + "/data/";
    const std::string name = asl::image_name(t_ns);
    const std::string final_path = data_dir + name;
    const std::string tmp_path = final_path + ".tmp";

    cv::Mat pixels;
    switch (view.format) {
    case PixelFormat::Grey8:
    case PixelFormat::Grey16:
    case PixelFormat::Bgr8: pixels = view.mat(); break;
    case PixelFormat::Yuyv:
    case PixelFormat::Nv12:
        to_bgr(view, converted_);
        pixels = converted_;
        break;
    }
    if (pixels.empty()) {
        return fail(-EINVAL, final_path + ": empty frame");
    }
    try {
        const std::vector<int> params = {cv::IMWRITE_PNG_COMPRESSION, kPngCompression};
        if (!cv::imencode(".png", pixels, encoded_, params)) {
            return fail(-EIO, final_path + ": PNG encoding failed");
        }
    } catch (const cv::Exception& e) {
        return fail(-EIO, final_path + ": PNG encoding failed: " + e.err);
    }

    const int fd = ::open(tmp_path.c_str(), O_WRONLY | O_CREAT | O_TRUNC | O_CLOEXEC, kFileMode);
    if (fd < 0) {
        const int err = errno;
        return fail(-err, tmp_path + ": " + errno_text(err));
    }
    int rc = write_all(fd, encoded_.data(), encoded_.size());
    if (rc == 0 && fsync_ && ::fsync(fd) != 0) {
        rc = -errno;
    }
    if (::close(fd) != 0 && rc == 0) {
        rc = -errno;
    }
    if (rc == 0 && ::rename(tmp_path.c_str(), final_path.c_str()) != 0) {
        rc = -errno;
    }
    if (rc == 0 && fsync_ && ::fsync(data_dir_fd_[camera]) != 0) {
        rc = -errno;
    }
    if (rc != 0) {
        ::unlink(tmp_path.c_str());
        return fail(rc, final_path + ": " + errno_text(-rc));
    }
    ++counters_.images;
    counters_.bytes += encoded_.size();
    return 0;
}

int RecordingWriter::write(const Capture& capture)
{
    if (capture.cameras < info_.cameras) {
        return fail(-EINVAL,
            dir_ + ": capture has " + std::to_string(capture.cameras) + " frames, the recording " +
                std::to_string(info_.cameras));
    }
    const int64_t t_ns = capture.t_ns;
    if (t_ns < 0 || t_ns <= last_t_ns_) {
        ++counters_.out_of_order;
        return fail(-EINVAL,
            dir_ + ": capture timestamp " + std::to_string(t_ns) + " is not after " + std::to_string(last_t_ns_));
    }
    for (int c = 0; c < info_.cameras; ++c) {
        if (!capture.frames[static_cast<std::size_t>(c)]) {
            return fail(-EINVAL, dir_ + ": capture has no frame for cam" + std::to_string(c));
        }
    }
    // All images first, then all index lines: a stereo pair is either fully indexed or, after a
    // crash between the two appends, cam0 has a line that cam1 lacks (replayed as an unpaired drop).
    for (int c = 0; c < info_.cameras; ++c) {
        const int rc = write_image(c, capture.frames[static_cast<std::size_t>(c)].view(), t_ns);
        if (rc != 0) {
            return rc;
        }
    }
    const std::string line = asl::format_index_line(t_ns, asl::image_name(t_ns));
    for (int c = 0; c < info_.cameras; ++c) {
        const int rc = append(index_fd_[c], line, dir_ + "/cam" + std::to_string(c) + "/data.csv");
        if (rc != 0) {
            return rc;
        }
    }
    last_t_ns_ = t_ns;
    ++counters_.captures;
    return 0;
}

int RecordingWriter::write_odometry(const OdometrySample& sample)
{
    const std::string path = dir_ + "/odometry.csv";
    if (sample.t_ns <= last_odometry_t_ns_) {
        return fail(-EINVAL, path + ": timestamp " + std::to_string(sample.t_ns) + " is not increasing");
    }
    if (odometry_fd_ < 0) {
        odometry_fd_ = open_append(path, true);
        const std::string header = std::string(asl::kOdometryHeader) + "\n";
        if (odometry_fd_ < 0 || write_all(odometry_fd_, header.data(), header.size()) != 0) {
            const int err = errno;
            close_fd(odometry_fd_);
            return fail(-err, path + ": " + errno_text(err));
        }
    }
    const int rc = append(odometry_fd_, asl::format_odometry_line(sample), path);
    if (rc == 0) {
        last_odometry_t_ns_ = sample.t_ns;
        ++counters_.odometry;
    }
    return rc;
}

int RecordingWriter::write_gpio(const asl::GpioEvent& event)
{
    const std::string path = dir_ + "/gpio.csv";
    if (event.t_ns < last_gpio_t_ns_) {
        return fail(-EINVAL, path + ": timestamp " + std::to_string(event.t_ns) + " goes backwards");
    }
    if (gpio_fd_ < 0) {
        gpio_fd_ = open_append(path, true);
        const std::string header = std::string(asl::kGpioHeader) + "\n";
        if (gpio_fd_ < 0 || write_all(gpio_fd_, header.data(), header.size()) != 0) {
            const int err = errno;
            close_fd(gpio_fd_);
            return fail(-err, path + ": " + errno_text(err));
        }
    }
    const int rc = append(gpio_fd_, asl::format_gpio_line(event), path);
    if (rc == 0) {
        last_gpio_t_ns_ = event.t_ns;
        ++counters_.gpio;
    }
    return rc;
}

} // namespace ocellus
