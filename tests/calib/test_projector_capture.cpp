// `ocellus calibrate projector --capture` on the device, with a projector and a camera that see each other
// through the rendered scene of tests/calib/projector_scene: the display keeps what it was shown, the camera
// renders the board lit by it and, like a real one, keeps exposing the previous pattern for a while after a
// new one is on screen. capture_projector_patterns() must wait for frames exposed after the settle time:
// the captured poses then calibrate as the offline captures do; with no settle time the captures show the
// previous pattern. Plus the refusals (a pose folder captured already, a display smaller than the projector,
// a camera that stops).

#include "projector_scene.h"
#include "sar/calibrate_projector.h"
#include "temp_folder.h"

#include "camera/frame.h"

#include <doctest/doctest.h>
#include <opencv2/core.hpp>
#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>

#include <cerrno>
#include <chrono>
#include <cmath>
#include <filesystem>
#include <memory>
#include <thread>
#include <time.h>

using namespace ocellus;

namespace {

constexpr int kLagMs = 20; // the camera still exposes the previous pattern this long after a show
constexpr int kFramePeriodMs = 4;

int64_t now_ns()
{
    timespec ts {};
    clock_gettime(CLOCK_MONOTONIC, &ts);
    return static_cast<int64_t>(ts.tv_sec) * 1'000'000'000 + ts.tv_nsec;
}

// The projector: keeps the last two images it was shown and when.
class MemoryDisplay final : public Display {
public:
    MemoryDisplay(int width, int height)
    {
        info_.name = "memory projector";
        info_.width = width;
        info_.height = height;
        info_.refresh_hz = 60;
        current_ = cv::Mat(height, width, CV_8UC1, cv::Scalar(0));
        previous_ = current_.clone();
    }
    DisplayState state() const override { return DisplayState::Configured; }
    const DisplayInfo& info() const override { return info_; }
    int show(const DisplayImage& image) override
    {
        std::string why;
        if (check_image(image, info_.width, info_.height, &why) != 0 || image.format != DisplayFormat::Grey8) {
            error_ = why;
            return -EINVAL;
        }
        current_.copyTo(previous_);
        const cv::Mat view(image.height, image.width, CV_8UC1, const_cast<uint8_t*>(image.data),
            static_cast<std::size_t>(image.stride_bytes));
        view.copyTo(current_);
        shown_ns_ = now_ns();
        ++counters_.frames;
        return 0;
    }
    void close() override { }
    DisplayCounters counters() const override { return counters_; }
    const std::string& last_error() const override { return error_; }
    // What a frame exposed at t_ns saw.
    const cv::Mat& seen_at(int64_t t_ns) const
    {
        return t_ns - shown_ns_ < static_cast<int64_t>(kLagMs) * 1'000'000 ? previous_ : current_;
    }

private:
    DisplayInfo info_;
    cv::Mat current_;
    cv::Mat previous_;
    int64_t shown_ns_ = 0;
    DisplayCounters counters_;
    std::string error_;
};

// The camera: the board at one pose, lit by what the display showed when the frame was exposed.
class SceneCamera final : public Camera {
public:
    SceneCamera(const calib::synth::ProjectorScene& scene, const MemoryDisplay& display) :
        scene_(scene), display_(display), pool_(4, scene.camera_size.width, scene.camera_size.height, PixelFormat::Grey8)
    {
        info_.name = "scene camera";
        info_.width = scene.camera_size.width;
        info_.height = scene.camera_size.height;
        info_.format = PixelFormat::Grey8;
    }
    void set_pose(int pose) { renderer_ = std::make_unique<calib::synth::PoseRenderer>(scene_, pose); }
    void stop_after(int frames) { frames_left_ = frames; }
    const CameraInfo& info() const override { return info_; }
    DeviceState state() const override { return DeviceState::Streaming; }
    int start() override { return 0; }
    int next(Capture& out, int /*timeout_ms*/) override
    {
        if (frames_left_ == 0) {
            error_ = "unplugged";
            return -EIO;
        }
        --frames_left_;
        std::this_thread::sleep_for(std::chrono::milliseconds(kFramePeriodMs));
        const int64_t t = now_ns();
        const cv::Mat image = renderer_->render(display_.seen_at(t), static_cast<int>(sequence_ % 1000));
        cv::Mat pixels;
        out.frames[0] = pool_.acquire(&pixels, sequence_, t);
        image.copyTo(pixels);
        out.cameras = 1;
        out.sequence = sequence_++;
        out.t_ns = t;
        return 0;
    }
    void stop() override { }
    CameraCounters counters() const override { return {}; }
    const std::string& last_error() const override { return error_; }

private:
    const calib::synth::ProjectorScene& scene_;
    const MemoryDisplay& display_;
    FramePool pool_;
    CameraInfo info_;
    std::unique_ptr<calib::synth::PoseRenderer> renderer_;
    uint64_t sequence_ = 0;
    int frames_left_ = -1;
    std::string error_;
};

double mean_difference(const cv::Mat& a, const cv::Mat& b)
{
    cv::Mat d;
    cv::absdiff(a, b, d);
    return cv::mean(d)[0];
}

} // namespace

TEST_CASE("captured on the device, the poses calibrate; frames exposed before the settle time are not kept")
{
    const calib::synth::ProjectorScene scene = calib::synth::default_projector_scene();
    test::TempFolder dir("ocellus_test_projector_capture");
    MemoryDisplay display(scene.projector_size.width, scene.projector_size.height);
    SceneCamera camera(scene, display);
    ProjectorCaptureRequest request;
    request.projector_size = scene.projector_size;
    request.settle_ms = 2 * kLagMs;
    std::string why;
    for (std::size_t pose = 0; pose < scene.poses.size(); ++pose) {
        camera.set_pose(static_cast<int>(pose));
        request.pose_dir = (dir.path / ("pose_" + std::to_string(pose))).string();
        int written = 0;
        REQUIRE_MESSAGE(capture_projector_patterns(camera, display, request, &written, &why), why);
        CHECK(written == calib::projector_pattern_count(scene.projector_size));
    }
    CHECK(display.counters().frames == scene.poses.size() * calib::projector_pattern_count(scene.projector_size));

    ProjectorCalibrationRequest cal;
    cal.captures_dir = dir.path.string();
    cal.projector_size = scene.projector_size;
    cal.board_inner_corners = scene.inner_corners;
    cal.square_size_m = scene.square_m;
    cal.output_path = (dir.path / "projector.yaml").string();
    calib::ProjectorCalibration r;
    REQUIRE_MESSAGE(calibrate_projector_captures(cal, &r, &why), why);
    const cv::Matx44d& X = r.T_proj_from_cam;
    const cv::Vec3d t(X(0, 3), X(1, 3), X(2, 3));
    MESSAGE("device capture: projector fx " << r.projector_matrix(0, 0) << " (true " << scene.K_proj(0, 0)
                                            << "), X translation error " << cv::norm(t - scene.t_proj_from_cam) * 1e3
                                            << " mm, projector rms " << r.projector_rms_px << " px");
    CHECK(std::abs(r.projector_matrix(0, 0) / scene.K_proj(0, 0) - 1.0) < 0.01);
    CHECK(cv::norm(t - scene.t_proj_from_cam) < 0.004);

    // Without a settle time the first frame after a show still sees the previous pattern: the capture of
    // pattern 01 (black) is the board lit white.
    request.settle_ms = 0;
    request.pose_dir = (dir.path / "no_settle").string();
    camera.set_pose(0);
    int written = 0;
    REQUIRE(capture_projector_patterns(camera, display, request, &written, &why));
    const cv::Mat white = cv::imread((dir.path / "pose_0" / projector_pattern_file(0)).string(), cv::IMREAD_GRAYSCALE);
    const cv::Mat black = cv::imread((dir.path / "pose_0" / projector_pattern_file(1)).string(), cv::IMREAD_GRAYSCALE);
    const cv::Mat early = cv::imread((dir.path / "no_settle" / projector_pattern_file(1)).string(), cv::IMREAD_GRAYSCALE);
    REQUIRE(!early.empty());
    CHECK(mean_difference(early, white) < 3.0);
    CHECK(mean_difference(black, white) > 30.0);
}

TEST_CASE("the device capture refuses what it cannot do, naming it")
{
    const calib::synth::ProjectorScene scene = calib::synth::default_projector_scene();
    test::TempFolder dir("ocellus_test_projector_capture_errors");
    MemoryDisplay display(scene.projector_size.width, scene.projector_size.height);
    SceneCamera camera(scene, display);
    camera.set_pose(0);
    ProjectorCaptureRequest request;
    request.projector_size = scene.projector_size;
    request.settle_ms = 0;
    request.pose_dir = (dir.path / "pose_0").string();
    std::string why;
    int written = 0;
    // A camera that stops half way: the pattern is named.
    camera.stop_after(5);
    CHECK_FALSE(capture_projector_patterns(camera, display, request, &written, &why));
    CHECK(written == 5);
    CHECK(why.find("pattern 05.png") != std::string::npos);
    CHECK(why.find("unplugged") != std::string::npos);
    // The pose folder holds captures now: not replaced without force.
    camera.stop_after(-1);
    CHECK_FALSE(capture_projector_patterns(camera, display, request, &written, &why));
    CHECK(why.find("captured already") != std::string::npos);
    request.force = true;
    CHECK(capture_projector_patterns(camera, display, request, &written, &why));
    // A display smaller than the projector.
    MemoryDisplay small(320, 200);
    CHECK_FALSE(capture_projector_patterns(camera, small, request, &written, &why));
    CHECK(why.find("smaller than the projector's 640x400") != std::string::npos);
}
