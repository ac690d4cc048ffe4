// camera.calibration: a folder of EuRoC sensor.yaml files gives a camera its intrinsics and mounting
// (a live stereo pair has none of its own), replacing a recording's; a missing view, a file without
// intrinsics or one calibrated at another resolution is refused, naming the file and what is wrong.
#include "recording/asl.h"
#include "runtime/sources.h"
#include "temp_folder.h"

#include <doctest/doctest.h>

#include <filesystem>
#include <fstream>
#include <string>

using namespace ocellus;

namespace {

const std::string kRecording = std::string(OCELLUS_TEST_DATA) + "/recordings/slam"; // 320x240 stereo

void write_sensor(const std::filesystem::path& folder, int cam, double fx, int width, int height)
{
    asl::SensorInfo s;
    s.comment = "test cam" + std::to_string(cam);
    s.calibration.known = true;
    s.calibration.fx = fx;
    s.calibration.fy = fx;
    s.calibration.cx = 160;
    s.calibration.cy = 120;
    s.calibration.T_BS[3] = 0.2;
    s.calibration.T_BS[7] = cam == 0 ? 0.05 : -0.05;
    s.width = width;
    s.height = height;
    std::filesystem::create_directories(folder / ("cam" + std::to_string(cam)));
    std::ofstream(folder / ("cam" + std::to_string(cam)) / "sensor.yaml") << asl::format_sensor_yaml(s);
}

Config replay_config(const std::string& calibration)
{
    Config config;
    config.path = "test.toml";
    config.camera.backend = "replay";
    config.camera.input = kRecording;
    config.camera.calibration = calibration;
    return config;
}

} // namespace

TEST_CASE("camera.calibration replaces the camera's own calibration with the folder's sensor.yaml files")
{
    test::TempFolder folder("ocellus-test-calibration");
    write_sensor(folder.path, 0, 321.0, 320, 240);
    write_sensor(folder.path, 1, 322.0, 320, 240);
    std::string why;
    std::unique_ptr<Camera> own = open_camera(replay_config(""), &why);
    REQUIRE_MESSAGE(own, why);
    REQUIRE(own->info().calibration[0].known);
    CHECK(own->info().calibration[0].fx != doctest::Approx(321.0));

    std::unique_ptr<Camera> camera = open_camera(replay_config(folder.path.string()), &why);
    REQUIRE_MESSAGE(camera, why);
    const CameraInfo& info = camera->info();
    CHECK(info.cameras == 2);
    CHECK(info.width == 320);
    CHECK(info.calibration[0].known);
    CHECK(info.calibration[0].fx == doctest::Approx(321.0));
    CHECK(info.calibration[1].fx == doctest::Approx(322.0));
    CHECK(info.calibration[0].T_BS[7] == doctest::Approx(0.05));
    CHECK(info.calibration[1].T_BS[7] == doctest::Approx(-0.05));
    // Everything else is the camera's.
    REQUIRE(camera->start() == 0);
    Capture capture;
    REQUIRE(camera->next(capture, 1000) == 0);
    CHECK(capture.cameras == 2);
    CHECK(camera->counters().captures == 1);
    camera->stop();
}

TEST_CASE("camera.calibration refuses a missing view, a file without intrinsics and another resolution")
{
    test::TempFolder folder("ocellus-test-calibration-bad");
    const std::string cam0 = (folder.path / "cam0" / "sensor.yaml").string();
    const std::string cam1 = (folder.path / "cam1" / "sensor.yaml").string();
    std::string why;
    SUBCASE("no folder")
    {
        CHECK(open_camera(replay_config((folder.path / "none").string()), &why) == nullptr);
        CHECK(why.find("test.toml: camera.calibration: " + (folder.path / "none" / "cam0" / "sensor.yaml").string()) ==
            0);
    }
    SUBCASE("the right view missing")
    {
        write_sensor(folder.path, 0, 321.0, 320, 240);
        CHECK(open_camera(replay_config(folder.path.string()), &why) == nullptr);
        CHECK(why.find("test.toml: camera.calibration: " + cam1) == 0);
    }
    SUBCASE("no intrinsics")
    {
        std::filesystem::create_directories(folder.path / "cam0");
        std::ofstream(cam0) << "sensor_type: camera\nrate_hz: 2\nresolution: [320, 240]\n";
        CHECK(open_camera(replay_config(folder.path.string()), &why) == nullptr);
        INFO(why);
        CHECK(why.find(cam0 + ": no intrinsics") != std::string::npos);
    }
    SUBCASE("another resolution")
    {
        write_sensor(folder.path, 0, 321.0, 640, 480);
        write_sensor(folder.path, 1, 321.0, 640, 480);
        CHECK(open_camera(replay_config(folder.path.string()), &why) == nullptr);
        CHECK(why.find(cam0 + ": calibrated at 640x480, but " + kRecording + " delivers 320x240") != std::string::npos);
    }
    INFO(why);
}
