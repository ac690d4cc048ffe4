// The YAML subset reader (algorithms/core/yaml_subset.h): what OpenCV's FileStorage writes (tagged
// matrices, quoted strings, lists over several lines) reads back through open_file_storage(); what is
// outside the subset, or mangled the way that made OpenCV's own parser spin, is refused with the file
// and the line, and so is a matrix whose rows and cols do not match its data (OpenCV would allocate what
// rows x cols asks for).

#include "core/text_file.h"
#include "core/yaml_subset.h"

#include <doctest/doctest.h>
#include <opencv2/core.hpp>

#include <filesystem>
#include <fstream>
#include <string>

using namespace ocellus;

namespace {

std::string write_temp(const std::string& name, const std::string& text)
{
    const std::filesystem::path p = std::filesystem::temp_directory_path() / ("ocellus_test_yaml_" + name);
    std::ofstream(p, std::ios::binary) << text;
    return p.string();
}

} // namespace

TEST_CASE("what FileStorage writes is in the subset and reads back")
{
    const std::string path = (std::filesystem::temp_directory_path() / "ocellus_test_yaml_written.yml").string();
    cv::Mat K = (cv::Mat_<double>(3, 3) << 531.5, 0, 320.25, 0, 530.75, 240.5, 0, 0, 1);
    cv::Mat big(6, 40, CV_64F); // a list over several lines
    cv::randu(big, -1.0, 1.0);
    {
        cv::FileStorage out(path, cv::FileStorage::WRITE);
        out << "image_width" << 640 << "image_height" << 480 << "camera_matrix" << K << "per_view" << big;
        out << "calibration_time" << "Tue Dec 15 09:00:00 2026: a # in quotes";
    }
    std::string text;
    std::string why;
    REQUIRE_MESSAGE(yaml::read_checked(path, 1 << 20, &text, &why), why);
    yaml::Map root;
    REQUIRE(yaml::parse(text, &root, &why));
    const yaml::Value* k = yaml::find(root, "camera_matrix");
    REQUIRE(k != nullptr);
    CHECK(k->kind == yaml::Value::Kind::Mapping);
    CHECK(k->tag == "!!opencv-matrix");
    REQUIRE(yaml::find(k->map, "data") != nullptr);
    CHECK(yaml::find(k->map, "data")->items.size() == 9);
    CHECK(yaml::find(yaml::find(root, "per_view")->map, "data")->items.size() == 240);
    CHECK(yaml::find(root, "calibration_time")->scalar == "Tue Dec 15 09:00:00 2026: a # in quotes");

    cv::FileStorage fs;
    REQUIRE_MESSAGE(yaml::open_file_storage(path, &fs, &why), why);
    cv::Mat back;
    fs["camera_matrix"] >> back;
    CHECK(cv::norm(back, K, cv::NORM_INF) == 0.0);
    CHECK(static_cast<int>(fs["image_width"]) == 640);
}

TEST_CASE("mangled or foreign documents are refused with the file and the line")
{
    struct Case {
        const char* name;
        std::string text;
        const char* why;
    };
    const Case cases[] = {
        {"line without a key", "%YAML:1.0\nimage_width: 640\n  data: .06\n, -0.02, 0.9]\n", "line 3: unexpected indentation"},
        {"stray closing bracket", "a: 1\n, -0.02, 0.9]\n", "line 2: expected \"key: value\""},
        {"block list", "views:\n  - 1\n", "line 2: block lists"},
        {"two levels", "a:\n  b:\n    c: 1\n", "line 2: b: nested mappings go one level deep"},
        {"unclosed list", "K: !!opencv-matrix\n   data: [ 1, 2,\n", "line 2: data: the list has no closing ']'"},
        {"flow mapping", "a: {b: 1}\n", "flow mappings"},
        {"bracket key", "{ :\n", "line 1: expected \"key: value\""},
        {"quoted key", "\"a b\": 1\n", "line 1: expected \"key: value\""},
        {"NUL", std::string("a: 1\0\n", 6), "NUL"},
        {"empty", "# nothing\n", "no YAML mapping"},
        {"huge matrix", "K: !!opencv-matrix\n   rows: 100000\n   cols: 100000\n   dt: d\n   data: [ 1 ]\n",
            "K: 100000x100000x1 elements but data holds 1"},
        {"short matrix", "K: !!opencv-matrix\n   rows: 3\n   cols: 3\n   dt: d\n   data: [ 1, 2 ]\n",
            "K: 3x3x1 elements but data holds 2"},
        {"matrix without rows", "K: !!opencv-matrix\n   cols: 3\n   dt: d\n   data: [ 1 ]\n", "K: rows and cols"},
        {"negative cols", "K: !!opencv-matrix\n   rows: 1\n   cols: -3\n   dt: d\n   data: [ 1 ]\n", "K: rows and cols"},
        {"odd element type", "K: !!opencv-matrix\n   rows: 1\n   cols: 1\n   dt: xd\n   data: [ 1 ]\n", "not an element type"},
        {"other tag", "K: !!opencv-nd-matrix\n   sizes: [ 2 ]\n", "only !!opencv-matrix"},
        // OpenCV reads this as a matrix too, tag or not (a fuzzer's find: cols "*3" asked for 48 GB).
        {"untagged matrix", "K:\n   rows: 3\n   cols: *3\n   dt: d\n   data: [ 1 ]\n", "K: rows and cols"},
        {"untagged huge matrix", "K:\n   rows: 100000\n   cols: 100000\n   dt: d\n   data: [ 1 ]\n",
            "K: 100000x100000x1 elements but data holds 1"},
    };
    for (const Case& c : cases) {
        SUBCASE(c.name)
        {
            const std::string path = write_temp("bad.yml", c.text);
            cv::FileStorage fs;
            std::string why;
            CHECK_FALSE(yaml::open_file_storage(path, &fs, &why));
            INFO(why);
            CHECK(why.rfind(path + ": ", 0) == 0);
            CHECK(why.find(c.why) != std::string::npos);
        }
    }
    std::string why;
    cv::FileStorage fs;
    CHECK_FALSE(yaml::open_file_storage("/nonexistent/ocellus.yml", &fs, &why));
    CHECK(why.find("/nonexistent/ocellus.yml: No such file") == 0);
    std::string text;
    CHECK_FALSE(yaml::read_checked(write_temp("big.yml", std::string(2000, '#')), 1000, &text, &why));
    CHECK(why.find("larger than 1000 bytes") != std::string::npos);
}

TEST_CASE("read_text_file: the whole file, or the path and why not")
{
    const std::string path = write_temp("text.txt", "a,b\n1,2\n");
    std::string text = "stale";
    std::string why;
    REQUIRE(ocellus::read_text_file(path, 100, &text, &why));
    CHECK(text == "a,b\n1,2\n");
    CHECK(ocellus::read_text_file(path, 8, &text, &why)); // exactly the limit
    CHECK_FALSE(ocellus::read_text_file(path, 7, &text, &why));
    CHECK(why == path + ": larger than 7 bytes");
    const std::string dir = std::filesystem::path(path).parent_path().string();
    CHECK_FALSE(ocellus::read_text_file(dir, 100, &text, &why));
    CHECK(why.rfind(dir + ": read error", 0) == 0);
    CHECK_FALSE(ocellus::read_text_file("/nonexistent/ocellus.csv", 100, &text, nullptr));
}
