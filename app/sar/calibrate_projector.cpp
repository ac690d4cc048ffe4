#include "sar/calibrate_projector.h"

#include "core/image.h"

#include <opencv2/imgcodecs.hpp>

#include <time.h>

#include <algorithm>
#include <cerrno>
#include <cstdio>
#include <filesystem>
#include <system_error>

namespace ocellus {

namespace fs = std::filesystem;

namespace {

constexpr const char* kPatternExtension = ".png";

bool read_pose(const fs::path& folder, int count, std::vector<cv::Mat>* images, std::string* why)
{
    std::error_code ec;
    for (const fs::directory_entry& e : fs::directory_iterator(folder, ec)) {
        const std::string name = e.path().filename().string();
        bool known = false;
        for (int i = 0; i < count && !known; ++i) {
            known = name == projector_pattern_file(i);
        }
        if (!known) {
            *why = e.path().string() + ": not a pattern capture (a pose folder holds exactly " +
                projector_pattern_file(0) + " .. " + projector_pattern_file(count - 1) + ")";
            return false;
        }
    }
    if (ec) {
        *why = folder.string() + ": " + ec.message();
        return false;
    }
    images->clear();
    for (int i = 0; i < count; ++i) {
        const fs::path file = folder / projector_pattern_file(i);
        if (!fs::exists(file, ec)) {
            *why = file.string() + ": missing (the capture of pattern " + std::to_string(i) + ")";
            return false;
        }
        cv::Mat grey;
        try {
            grey = cv::imread(file.string(), cv::IMREAD_GRAYSCALE);
        } catch (const cv::Exception& ex) {
            *why = file.string() + ": " + ex.what();
            return false;
        }
        if (grey.empty()) {
            *why = file.string() + ": cannot be read as an image";
            return false;
        }
        images->push_back(grey);
    }
    return true;
}

int64_t monotonic_ns()
{
    timespec ts {};
    clock_gettime(CLOCK_MONOTONIC, &ts);
    return static_cast<int64_t>(ts.tv_sec) * 1'000'000'000 + ts.tv_nsec;
}

// The first frame exposed at least settle_ns after `shown_ns` (frames buffered before are dropped).
bool frame_after(Camera& camera, int64_t shown_ns, const ProjectorCaptureRequest& request, int pattern, cv::Mat* grey,
    std::string* why)
{
    const int64_t settle_ns = static_cast<int64_t>(request.settle_ms) * 1'000'000;
    const int64_t deadline = shown_ns + settle_ns + static_cast<int64_t>(request.timeout_ms) * 1'000'000;
    Capture capture;
    for (;;) {
        const int64_t left_ms = (deadline - monotonic_ns()) / 1'000'000;
        if (left_ms <= 0) {
            *why = "pattern " + projector_pattern_file(pattern) + ": no frame from " + camera.info().name +
                " exposed " + std::to_string(request.settle_ms) + " ms after showing it, within " +
                std::to_string(request.settle_ms + request.timeout_ms) + " ms";
            return false;
        }
        capture.reset();
        const int rc = camera.next(capture, static_cast<int>(left_ms));
        if (rc == -ETIMEDOUT || rc == -EAGAIN) {
            continue;
        }
        if (rc < 0) {
            *why = "pattern " + projector_pattern_file(pattern) + ": camera " + camera.info().name + ": " +
                (rc == -ENODATA ? std::string("ran out of frames") : camera.last_error());
            return false;
        }
        if (capture.t_ns >= shown_ns + settle_ns) {
            to_grey(capture.frames[0].view(), *grey);
            return true;
        }
    }
}

} // namespace

bool capture_projector_patterns(Camera& camera, Display& display, const ProjectorCaptureRequest& request,
    int* written, std::string* why)
{
    *written = 0;
    std::vector<cv::Mat> patterns;
    if (!calib::make_projector_patterns(request.projector_size, &patterns, why)) {
        return false;
    }
    if (display.info().width < request.projector_size.width || display.info().height < request.projector_size.height) {
        *why = "display " + display.info().name + " shows " + std::to_string(display.info().width) + "x" +
            std::to_string(display.info().height) + ", smaller than the projector's " +
            std::to_string(request.projector_size.width) + "x" + std::to_string(request.projector_size.height);
        return false;
    }
    const fs::path dir(request.pose_dir);
    std::error_code ec;
    fs::create_directories(dir, ec);
    if (ec) {
        *why = request.pose_dir + ": " + ec.message();
        return false;
    }
    if (!request.force && fs::exists(dir / projector_pattern_file(0))) {
        *why = (dir / projector_pattern_file(0)).string() + " exists: the pose was captured already (--force replaces it)";
        return false;
    }
    cv::Mat grey;
    for (std::size_t i = 0; i < patterns.size(); ++i) {
        const int index = static_cast<int>(i);
        const cv::Mat& p = patterns[i];
        DisplayImage image;
        image.data = p.data;
        image.stride_bytes = static_cast<int>(p.step);
        image.width = p.cols;
        image.height = p.rows;
        image.format = DisplayFormat::Grey8;
        if (display.show(image) != 0) {
            *why = "pattern " + projector_pattern_file(index) + ": display " + display.info().name + ": " +
                display.last_error();
            return false;
        }
        if (!frame_after(camera, monotonic_ns(), request, index, &grey, why)) {
            return false;
        }
        const fs::path file = dir / projector_pattern_file(index);
        try {
            if (!cv::imwrite(file.string(), grey)) {
                *why = file.string() + ": cannot be written";
                return false;
            }
        } catch (const cv::Exception& e) {
            *why = file.string() + ": " + e.what();
            return false;
        }
        ++*written;
    }
    return true;
}

std::string projector_pattern_file(int index)
{
    char buf[32];
    std::snprintf(buf, sizeof buf, "%02d%s", index, kPatternExtension);
    return buf;
}

bool write_projector_patterns(const std::string& dir, cv::Size projector, bool force, int* written, std::string* why)
{
    std::vector<cv::Mat> patterns;
    if (!calib::make_projector_patterns(projector, &patterns, why)) {
        return false;
    }
    std::error_code ec;
    fs::create_directories(dir, ec);
    if (ec) {
        *why = dir + ": " + ec.message();
        return false;
    }
    *written = 0;
    for (std::size_t i = 0; i < patterns.size(); ++i) {
        const fs::path file = fs::path(dir) / projector_pattern_file(static_cast<int>(i));
        if (!force && fs::exists(file, ec)) {
            *why = file.string() + ": exists (--force to replace the patterns)";
            return false;
        }
        bool ok = false;
        try {
            ok = cv::imwrite(file.string(), patterns[i]);
        } catch (const cv::Exception& e) {
            *why = file.string() + ": " + e.what();
            return false;
        }
        if (!ok) {
            *why = file.string() + ": cannot be written";
            return false;
        }
        ++*written;
    }
    return true;
}

bool calibrate_projector_captures(
    const ProjectorCalibrationRequest& request, calib::ProjectorCalibration* result, std::string* why)
{
    std::error_code ec;
    if (request.output_path.empty()) {
        *why = "an output file is required";
        return false;
    }
    if (!request.force && fs::exists(request.output_path, ec)) {
        *why = request.output_path + ": exists (--force to overwrite)";
        return false;
    }
    calib::ProjectorCalibParams params;
    params.projector_size = request.projector_size;
    params.board.inner_corners = request.board_inner_corners;
    params.board.square_size_m = request.square_size_m;
    if (!params.valid(why)) {
        return false;
    }
    calib::CameraCalibration camera;
    if (!request.camera_calibration_path.empty() &&
        !calib::read_calibration_yaml(request.camera_calibration_path, &camera, why)) {
        return false;
    }
    if (!fs::is_directory(request.captures_dir, ec)) {
        *why = request.captures_dir + ": not a folder";
        return false;
    }
    std::vector<fs::path> folders;
    for (const fs::directory_entry& e : fs::directory_iterator(request.captures_dir, ec)) {
        if (!e.is_directory(ec)) {
            *why = e.path().string() + ": not a pose folder (the captures folder holds one folder per pose)";
            return false;
        }
        folders.push_back(e.path());
    }
    if (ec) {
        *why = request.captures_dir + ": " + ec.message();
        return false;
    }
    std::sort(folders.begin(), folders.end());
    const int count = calib::projector_pattern_count(request.projector_size);
    std::vector<calib::PoseCorners> poses;
    for (const fs::path& folder : folders) {
        std::vector<cv::Mat> images;
        if (!read_pose(folder, count, &images, why)) {
            return false;
        }
        calib::PoseCorners corners;
        if (!calib::find_pose_corners(folder.string(), images, params, &corners, why)) {
            return false;
        }
        corners.name = folder.filename().string();
        poses.push_back(std::move(corners));
    }
    if (!calib::calibrate_projector(
            poses, params, request.camera_calibration_path.empty() ? nullptr : &camera, result, why)) {
        *why = request.captures_dir + ": " + *why;
        return false;
    }
    return calib::write_projector_calibration_yaml(request.output_path, *result, why);
}

} // namespace ocellus
