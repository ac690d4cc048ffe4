// Host tests of the v4l2 backend's failure paths, which need no capture device: the config keys at
// fault are named, and a device that is missing or is not a V4L2 device gives a clear error.
#include "camera/v4l2_camera.h"
#include "runtime/sources.h"

#include <doctest/doctest.h>

using namespace ocellus;

TEST_CASE("open_camera names the camera key at fault for the v4l2 backend")
{
    struct Case {
        const char* name;
        void (*edit)(CameraConfig&);
        const char* message;
    };
    const Case cases[] = {
        {"bad controls", [](CameraConfig& c) { c.controls = "gain=loud"; }, "camera.controls: control gain"},
        {"replay-only format", [](CameraConfig& c) { c.format = "BGR3"; }, "camera.format: BGR3"},
        {"backoff cap below start", [](CameraConfig& c) { c.reconnect_initial_ms = 500, c.reconnect_max_ms = 100; },
            "camera.reconnect_max_ms"},
        {"pair without right device", [](CameraConfig& c) { c.stereo = "pair"; }, "camera.device_right"},
        {"missing device", [](CameraConfig& c) { c.device = "/dev/ocellus-no-such-video"; },
            "camera.device: /dev/ocellus-no-such-video does not exist"},
        {"missing by-id name", [](CameraConfig& c) { c.device = "usb-No_Such_Camera-video-index0"; },
            "no usb-No_Such_Camera-video-index0 in /dev/v4l/by-id or /dev/v4l/by-path"},
        {"not a character device", [](CameraConfig& c) { c.device = "/etc/hostname"; }, "is not a character device"},
        {"not a V4L2 device", [](CameraConfig& c) { c.device = "/dev/null"; }, "not a V4L2 device"},
    };
    for (const Case& k : cases) {
        SUBCASE(k.name)
        {
            Config config;
            config.path = "test.toml";
            config.camera.backend = "v4l2";
            k.edit(config.camera);
            std::string why;
            CHECK(open_camera(config, &why) == nullptr);
            INFO(why);
            CHECK(why.find("test.toml: ") == 0);
            CHECK(why.find(k.message) != std::string::npos);
        }
    }
}

TEST_CASE("V4l2Camera::open checks its options before touching a device")
{
    V4l2Options o;
    o.buffers = 1;
    std::string why;
    CHECK(V4l2Camera::open(o, &why) == nullptr);
    CHECK(why.find("buffers: 1 is outside 2..32") != std::string::npos);
    o.buffers = 4;
    o.mjpg_output = PixelFormat::Yuyv;
    CHECK(V4l2Camera::open(o, &why) == nullptr);
    CHECK(why.find("GREY or BGR") != std::string::npos);
}

#if OCELLUS_HAVE_LIBCAMERA
TEST_CASE("the libcamera backend names an unknown camera and the cameras it found")
{
    Config config;
    config.path = "test.toml";
    config.camera.backend = "libcamera";
    config.camera.libcamera_id = "/base/no/such/camera";
    std::string why;
    CHECK(open_camera(config, &why) == nullptr);
    INFO(why);
    CHECK(why.find("test.toml: camera.libcamera_id: ") == 0);
    const bool named = why.find("no libcamera camera /base/no/such/camera (found: ") != std::string::npos;
    const bool no_manager = why.find("camera manager did not start") != std::string::npos;
    CHECK((named || no_manager));

    config.camera.libcamera_id.clear();
    config.camera.format = "MJPG";
    CHECK(open_camera(config, &why) == nullptr);
    CHECK(why.find("camera.format: the libcamera backend captures GREY, YUYV, NV12 or auto") != std::string::npos);
}
#endif
