// Replay of the other inputs: a video file and a folder of image pairs (opencv-doc's samples).
// Skipped (exit 77) when opencv-doc is not installed.
#include "camera/replay_camera.h"
#include "helpers.h"

#include <doctest/doctest.h>
#include <opencv2/imgcodecs.hpp>
#include <opencv2/videoio.hpp>

using namespace ocellus;
using namespace ocellus::test;

namespace {

constexpr int kNoWait = 1000;
constexpr int kVideoFrames = 20;

std::unique_ptr<ReplayCamera> open(const ReplayOptions& options)
{
    require_opencv_doc();
    std::string why;
    std::unique_ptr<Camera> cam = open_replay_camera(options, &why);
    INFO(why);
    REQUIRE(cam != nullptr);
    auto* replay = dynamic_cast<ReplayCamera*>(cam.release());
    REQUIRE(replay != nullptr);
    return std::unique_ptr<ReplayCamera>(replay);
}

} // namespace

TEST_CASE("video file")
{
    require_opencv_doc();
    const std::string video = kOpenCvData + "/vtest.avi";
    cv::VideoCapture reference(video);
    REQUIRE(reference.isOpened());
    const double fps = reference.get(cv::CAP_PROP_FPS);
    REQUIRE(fps > 0);

    for (const bool preload : {false, true}) {
        SUBCASE(preload ? "preloaded" : "streamed")
        {
            ReplayOptions o;
            o.input = video;
            o.max_frames = kVideoFrames;
            o.preload = preload;
            auto cam = open(o);
            CHECK(cam->input_kind() == ReplayInput::Video);
            CHECK(cam->info().cameras == 1);
            CHECK(cam->info().width == 768);
            CHECK(cam->info().height == 576);
            CHECK(cam->info().format == PixelFormat::Bgr8);
            CHECK(cam->info().rate_hz == fps);
            CHECK(cam->capture_count() == kVideoFrames);
            REQUIRE(cam->start() == 0);
            Capture c;
            cv::Mat expected;
            for (int i = 0; i < kVideoFrames; ++i) {
                REQUIRE(cam->next(c, kNoWait) == 0);
                CHECK(c.t_ns == static_cast<int64_t>(std::llround(i * 1e9 / fps)));
                CHECK(c.frames[0].view().format == PixelFormat::Bgr8);
                bool pooled = false;
                for (int k = 0; k < cam->pool_size(); ++k) {
                    pooled = pooled || cam->pool_buffer(0, k) == c.frames[0].view().data;
                }
                CHECK(pooled);
                REQUIRE(reference.read(expected));
                CHECK(cv::norm(expected, c.frames[0].view().mat(), cv::NORM_INF) == 0);
            }
            CHECK(cam->next(c, kNoWait) == -ENODATA);
            CHECK(cam->counters().captures == kVideoFrames);
            reference.open(video);
        }
    }
    SUBCASE("whole file count")
    {
        ReplayOptions o;
        o.input = video;
        auto cam = open(o);
        CHECK(cam->capture_count() == static_cast<int64_t>(reference.get(cv::CAP_PROP_FRAME_COUNT)));
    }
}

TEST_CASE("folder of image pairs")
{
    require_opencv_doc();
    TempDir tmp;
    const char* pairs[] = {"01", "02", "03", "04", "05"};
    for (const char* s : pairs) {
        fs::copy(kOpenCvData + "/left" + s + ".jpg", tmp / (std::string("left") + s + ".jpg"));
        fs::copy(kOpenCvData + "/right" + s + ".jpg", tmp / (std::string("right") + s + ".jpg"));
    }
    fs::copy(kOpenCvData + "/left06.jpg", tmp / "left06.jpg"); // no partner: a drop
    write_file(tmp / "README.txt", "not an image");

    ReplayOptions o;
    o.input = tmp.path();
    o.rate_hz = 10.0;
    auto cam = open(o);
    CHECK(cam->input_kind() == ReplayInput::ImagePairs);
    CHECK(cam->info().cameras == 2);
    CHECK(cam->info().width == 640);
    CHECK(cam->info().height == 480);
    CHECK(cam->info().format == PixelFormat::Grey8); // opencv-doc's chessboard JPEGs are grey
    CHECK(cam->capture_count() == 5);
    REQUIRE(cam->start() == 0);
    Capture c;
    for (int i = 0; i < 5; ++i) {
        REQUIRE(cam->next(c, kNoWait) == 0);
        CHECK(c.t_ns == i * 100'000'000);
        CHECK(c.cameras == 2);
        const cv::Mat left = cv::imread(tmp / (std::string("left") + pairs[i] + ".jpg"), cv::IMREAD_GRAYSCALE);
        const cv::Mat right = cv::imread(tmp / (std::string("right") + pairs[i] + ".jpg"), cv::IMREAD_GRAYSCALE);
        CHECK(cv::norm(left, c.frames[0].view().mat(), cv::NORM_INF) == 0);
        CHECK(cv::norm(right, c.frames[1].view().mat(), cv::NORM_INF) == 0);
    }
    CHECK(cam->next(c, kNoWait) == -ENODATA);
    CHECK(cam->counters().drops == 1);
}

TEST_CASE("colour image pairs replay as Bgr8; a differing size is corrupt")
{
    require_opencv_doc();
    TempDir tmp;
    fs::copy(kOpenCvData + "/aloeL.jpg", tmp / "left_a.jpg");
    fs::copy(kOpenCvData + "/aloeR.jpg", tmp / "right_a.jpg");
    fs::copy(kOpenCvData + "/left.jpg", tmp / "left_b.jpg"); // 612x459, not 1282x1110
    fs::copy(kOpenCvData + "/right.jpg", tmp / "right_b.jpg");
    ReplayOptions o;
    o.input = tmp.path();
    auto cam = open(o);
    CHECK(cam->info().format == PixelFormat::Bgr8);
    CHECK(cam->info().width == 1282);
    REQUIRE(cam->start() == 0);
    Capture c;
    REQUIRE(cam->next(c, kNoWait) == 0);
    CHECK(c.frames[0].view().format == PixelFormat::Bgr8);
    c.reset();
    CHECK(cam->next(c, kNoWait) == -ENODATA);
    CHECK(cam->counters().skipped == 1);
    CHECK(cam->last_error().find("left_b.jpg") != std::string::npos);
    CHECK(cam->last_error().find("differs from the first frame") != std::string::npos);
}
