#include "display/drm_display.h"
#include "display/file_display.h"

#include <doctest/doctest.h>
#include <opencv2/imgcodecs.hpp>

#include <cerrno>
#include <cstring>
#include <filesystem>
#include <string>
#include <unistd.h>
#include <vector>

using namespace ocellus;
namespace fs = std::filesystem;

namespace {

struct TempDir {
    fs::path path = fs::temp_directory_path() / ("ocellus-display-" + std::to_string(getpid()));
    TempDir() { fs::create_directories(path); }
    ~TempDir() { fs::remove_all(path); }
};

// BGR of a pixel of a PNG the sink wrote.
cv::Vec3b at(const cv::Mat& png, int x, int y)
{
    return png.at<cv::Vec3b>(y, x);
}

} // namespace

TEST_CASE("file display: a GREY frame is centred on black and written as PNG")
{
    TempDir dir;
    FileDisplayOptions options;
    options.path = (dir.path / "screen.png").string();
    options.width = 8;
    options.height = 6;
    std::unique_ptr<Display> display;
    std::string why;
    REQUIRE_MESSAGE(open_file_display(options, display, &why) == 0, why);
    CHECK(display->info().width == 8);

    // 4x2 grey frame with a stride wider than the row; values 10*(y*4+x)+5.
    constexpr int kStride = 7;
    std::vector<uint8_t> grey(static_cast<size_t>(kStride) * 2, 0xee);
    for (int y = 0; y < 2; ++y) {
        for (int x = 0; x < 4; ++x) {
            grey[static_cast<size_t>(y * kStride + x)] = static_cast<uint8_t>(10 * (y * 4 + x) + 5);
        }
    }
    REQUIRE_MESSAGE(display->show({grey.data(), kStride, 4, 2, DisplayFormat::Grey8}) == 0, display->last_error());
    const cv::Mat png = cv::imread(options.path, cv::IMREAD_UNCHANGED);
    REQUIRE(png.type() == CV_8UC3);
    REQUIRE(png.cols == 8);
    REQUIRE(png.rows == 6);
    for (int y = 0; y < 6; ++y) {
        for (int x = 0; x < 8; ++x) {
            const bool inside = x >= 2 && x < 6 && y >= 2 && y < 4;
            const uint8_t v = inside ? static_cast<uint8_t>(10 * ((y - 2) * 4 + (x - 2)) + 5) : 0;
            const cv::Vec3b p = at(png, x, y);
            CHECK_MESSAGE((p[0] == v && p[1] == v && p[2] == v), "pixel " << x << "," << y);
        }
    }
    CHECK(display->counters().frames == 1);
}

TEST_CASE("file display: an XRGB8888 test pattern keeps its channels; {n} numbers the files")
{
    TempDir dir;
    FileDisplayOptions options;
    options.path = (dir.path / "frame-{n}.png").string();
    options.width = 64;
    options.height = 32;
    auto display = std::make_unique<FileDisplay>();
    REQUIRE(display->open(options) == 0);
    std::vector<uint8_t> pattern(64 * 32 * 4);
    fill_test_pattern(pattern.data(), 64 * 4, 64, 32);
    const DisplayImage image {pattern.data(), 64 * 4, 64, 32, DisplayFormat::Xrgb8888};
    REQUIRE(display->show(image) == 0);
    REQUIRE(display->show(image) == 0);
    CHECK(fs::exists(dir.path / "frame-0.png"));
    CHECK(fs::exists(dir.path / "frame-1.png"));
    CHECK(display->last_path() == (dir.path / "frame-1.png").string());
    const cv::Mat png = cv::imread((dir.path / "frame-1.png").string(), cv::IMREAD_COLOR);
    REQUIRE(png.cols == 64);
    // Bars are 8 pixels wide: white, yellow, cyan, green, magenta, red, blue, black; BGR in OpenCV.
    const cv::Vec3b bars[8] = {
        {255, 255, 255}, {0, 255, 255}, {255, 255, 0}, {0, 255, 0}, {255, 0, 255}, {0, 0, 255}, {255, 0, 0}, {0, 0, 0}};
    for (int b = 0; b < 8; ++b) {
        CHECK_MESSAGE(at(png, b * 8 + 4, 8) == bars[b], "bar " << b);
    }
    CHECK(at(png, 0, 0) == cv::Vec3b(255, 255, 255)); // border
    CHECK(at(png, 63, 31) == cv::Vec3b(255, 255, 255));
    CHECK(at(png, 16, 24) == cv::Vec3b(64, 64, 64)); // ramp: x * 256 / width
    CHECK(at(png, 48, 24) == cv::Vec3b(192, 192, 192));
    // The sink's screen is the composed XRGB buffer, byte for byte the pattern.
    CHECK(std::memcmp(display->screen().data(), pattern.data(), pattern.size()) == 0);
}

TEST_CASE("file display: bad frames and options give errors naming the problem")
{
    TempDir dir;
    FileDisplayOptions options;
    options.path = (dir.path / "screen.png").string();
    options.width = 16;
    options.height = 16;
    FileDisplay display;
    uint8_t pixels[32 * 32] = {};
    CHECK(display.show({pixels, 16, 16, 16, DisplayFormat::Grey8}) == -EBADFD);
    REQUIRE(display.open(options) == 0);
    CHECK(display.open(options) == -EBUSY);

    struct Case {
        const char* name;
        DisplayImage image;
        const char* mentions;
    };
    const Case cases[] = {
        {"larger than the mode", {pixels, 32, 32, 32, DisplayFormat::Grey8}, "larger than the mode"},
        {"no data", {nullptr, 16, 16, 16, DisplayFormat::Grey8}, "empty"},
        {"stride shorter than a row", {pixels, 15, 16, 16, DisplayFormat::Grey8}, "stride"},
        {"XRGB stride of a grey row", {pixels, 16, 16, 16, DisplayFormat::Xrgb8888}, "XRGB8888"},
    };
    for (const Case& c : cases) {
        SUBCASE(c.name)
        {
            CHECK(display.show(c.image) == -EINVAL);
            CHECK_MESSAGE(display.last_error().find(c.mentions) != std::string::npos, display.last_error());
            CHECK(display.counters().frames == 0);
        }
    }
    SUBCASE("options")
    {
        FileDisplay other;
        FileDisplayOptions bad = options;
        bad.path = (dir.path / "screen.nope").string();
        CHECK(other.open(bad) == -EINVAL);
        CHECK(other.last_error().find("screen.nope") != std::string::npos);
        bad = options;
        bad.width = 0;
        CHECK(other.open(bad) == -EINVAL);
        CHECK(other.last_error().find("0x16") != std::string::npos);
    }
    SUBCASE("an unwritable path is an I/O error, counted")
    {
        FileDisplay other;
        FileDisplayOptions bad = options;
        bad.path = (dir.path / "missing-folder" / "screen.png").string();
        REQUIRE(other.open(bad) == 0);
        CHECK(other.show({pixels, 16, 16, 16, DisplayFormat::Grey8}) == -EIO);
        CHECK(other.counters().errors == 1);
    }
}

TEST_CASE("drm display: devices that are not there or not displays give clear errors")
{
    struct Case {
        const char* name;
        std::string device;
        int err;
        const char* mentions;
    };
    const Case cases[] = {
        {"no such node", "/nonexistent/dri/card0", -ENOENT, "/nonexistent/dri/card0"},
        {"not a DRM device", "/dev/null", -ENODEV, "/dev/null"},
    };
    for (const Case& c : cases) {
        SUBCASE(c.name)
        {
            DrmDisplayOptions options;
            options.device = c.device;
            std::unique_ptr<Display> display;
            std::string why;
            CHECK(open_drm_display(options, display, &why) == c.err);
            CHECK_MESSAGE(why.find(c.mentions) != std::string::npos, why);
            CHECK(display == nullptr);
        }
    }
    SUBCASE("a non-positive flip timeout")
    {
        DrmDisplayOptions options;
        options.flip_timeout_ms = 0;
        std::unique_ptr<Display> display;
        std::string why;
        CHECK(open_drm_display(options, display, &why) == -EINVAL);
        CHECK(why.find("flip_timeout_ms") != std::string::npos);
    }
}
