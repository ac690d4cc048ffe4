// The pure parsers and formatters of the ASL layout: data.csv, odometry.csv, gpio.csv, sensor.yaml.
#include "recording/asl.h"

#include <doctest/doctest.h>

#include <cmath>
#include <string>
#include <vector>

using namespace ocellus;
using namespace ocellus::asl;

TEST_CASE("parse_index_line")
{
    struct Case {
        const char* name;
        std::string line;
        LineKind kind;
        int64_t t_ns;
        const char* filename;
        const char* why; // substring of the reason
    };
    const Case cases[] = {
        {"plain", "1403636579763555584,1403636579763555584.png", LineKind::Row, 1403636579763555584,
            "1403636579763555584.png", ""},
        {"CRLF", "1403636579763555584,1403636579763555584.png\r", LineKind::Row, 1403636579763555584,
            "1403636579763555584.png", ""},
        {"space after comma", "1403636579763555584, 1403636579763555584.png", LineKind::Row, 1403636579763555584,
            "1403636579763555584.png", ""},
        {"tabs and spaces", "  17 ,\t17.png  \r", LineKind::Row, 17, "17.png", ""},
        {"header", "#timestamp [ns],filename", LineKind::Blank, 0, "", ""},
        {"empty", "", LineKind::Blank, 0, "", ""},
        {"only CR", "\r", LineKind::Blank, 0, "", ""},
        {"one field", "1403636579763555584", LineKind::Bad, 0, "", "found 1"},
        {"three fields", "1,1.png,x", LineKind::Bad, 0, "", "found 3"},
        {"non-numeric", "abc,abc.png", LineKind::Bad, 0, "", "non-numeric timestamp 'abc'"},
        {"trailing junk", "12x,12.png", LineKind::Bad, 0, "", "non-numeric timestamp"},
        {"negative", "-5,5.png", LineKind::Bad, 0, "", "negative timestamp"},
        {"overflow", "99999999999999999999999,1.png", LineKind::Bad, 0, "", "out-of-range timestamp"},
        {"empty filename", "12,", LineKind::Bad, 0, "", "empty filename"},
        {"path traversal", "12,../../etc/passwd", LineKind::Bad, 0, "", "not a plain file name"},
        {"dot dot", "12,..", LineKind::Bad, 0, "", "not a plain file name"},
        {"empty timestamp", ",1.png", LineKind::Bad, 0, "", "non-numeric timestamp"},
    };
    for (const Case& c : cases) {
        SUBCASE(c.name)
        {
            IndexEntry e;
            std::string why;
            CHECK(parse_index_line(c.line, &e, &why) == c.kind);
            if (c.kind == LineKind::Row) {
                CHECK(e.t_ns == c.t_ns);
                CHECK(e.filename == c.filename);
            }
            CHECK(why.find(c.why) != std::string::npos);
        }
    }
}

TEST_CASE("parse_index over whole files")
{
    struct Case {
        const char* name;
        std::string text;
        std::vector<int64_t> t_ns;
        std::vector<std::string> problems; // expected Problem::to_string() prefixes
    };
    const Case cases[] = {
        {"EuRoC header and CRLF", "#timestamp [ns],filename\r\n10,10.png\r\n20, 20.png\r\n", {10, 20}, {}},
        {"no final newline", "#timestamp [ns],filename\n10,10.png\n20,20.png", {10, 20}, {}},
        {"blank lines", "\n10,10.png\n\n20,20.png\n\n", {10, 20}, {}},
        {"bad line", "#h\n10,10.png\ngarbage\n20,20.png\n", {10, 20}, {"cam0/data.csv:3: expected 2"}},
        {"non-numeric", "#h\n10,10.png\nx1,x1.png\n", {10}, {"cam0/data.csv:3: non-numeric timestamp"}},
        {"backwards", "#h\n10,10.png\n30,30.png\n20,20.png\n40,40.png\n", {10, 30, 40},
            {"cam0/data.csv:4: timestamp not increasing: 20 after 30 (line 3)"}},
        {"duplicate", "#h\n10,10.png\n10,10.png\n20,20.png\n", {10, 20}, {"cam0/data.csv:3: duplicate timestamp 10"}},
        {"several problems", "#h\nx\n10,10.png\n5,5.png\n10,a.png\n", {10},
            {"cam0/data.csv:2:", "cam0/data.csv:4:", "cam0/data.csv:5: duplicate"}},
        {"truncated last line", "#h\n10,10.png\n20,", {10}, {"cam0/data.csv:3: empty filename"}},
    };
    for (const Case& c : cases) {
        SUBCASE(c.name)
        {
            const IndexFile f = parse_index(c.text, "cam0/data.csv");
            REQUIRE(f.entries.size() == c.t_ns.size());
            for (std::size_t i = 0; i < c.t_ns.size(); ++i) {
                CHECK(f.entries[i].t_ns == c.t_ns[i]);
                CHECK(f.entries[i].line > 0);
            }
            REQUIRE(f.problems.size() == c.problems.size());
            for (std::size_t i = 0; i < c.problems.size(); ++i) {
                CHECK(f.problems[i].file == "cam0/data.csv");
                INFO(f.problems[i].to_string());
                CHECK(f.problems[i].to_string().rfind(c.problems[i], 0) == 0);
            }
        }
    }
    SUBCASE("stop at first")
    {
        const IndexFile f = parse_index("#h\n10,10.png\nx\n20,20.png\ny\n", "i.csv", ParsePolicy::StopAtFirst);
        CHECK(f.entries.size() == 1);
        REQUIRE(f.problems.size() == 1);
        CHECK(f.problems[0].line == 3);
    }
    SUBCASE("entry lines are 1-based file lines")
    {
        const IndexFile f = parse_index("#h\n\n10,10.png\n", "i.csv");
        REQUIRE(f.entries.size() == 1);
        CHECK(f.entries[0].line == 3);
    }
    SUBCASE("format round trip")
    {
        const std::string text = std::string(kIndexHeader) + "\n" + format_index_line(5, image_name(5)) +
            format_index_line(1700000000000000000, image_name(1700000000000000000));
        const IndexFile f = parse_index(text, "i.csv");
        CHECK(f.problems.empty());
        REQUIRE(f.entries.size() == 2);
        CHECK(f.entries[1].filename == "1700000000000000000.png");
    }
}

TEST_CASE("parse_odometry")
{
    struct Case {
        const char* name;
        std::string text;
        std::vector<OdometrySample> samples;
        std::vector<std::string> problems;
    };
    const Case cases[] = {
        {"good", "#timestamp [ns],v [m/s],omega [rad/s]\n1,0.5,-0.1\n2, 1e-3 , 2\r\n", {{1, 0.5, -0.1}, {2, 1e-3, 2}},
            {}},
        {"bad number", "#h\n1,0.5,x\n2,0.1,0.2\n", {{2, 0.1, 0.2}}, {"odometry.csv:2: non-numeric yaw rate 'x'"}},
        {"nan", "#h\n1,nan,0\n", {}, {"odometry.csv:2: non-numeric speed"}},
        {"inf", "#h\n1,0,inf\n", {}, {"odometry.csv:2: non-numeric yaw rate"}},
        {"two fields", "#h\n1,0.5\n", {}, {"odometry.csv:2: expected 3 comma-separated fields, found 2"}},
        {"backwards", "#h\n5,0,0\n4,0,0\n", {{5, 0, 0}}, {"odometry.csv:3: timestamp not increasing"}},
        {"duplicate", "#h\n5,0,0\n5,1,0\n", {{5, 0, 0}}, {"odometry.csv:3: duplicate timestamp"}},
        {"plus sign", "#h\n5,+1.5,-0\n", {{5, 1.5, 0}}, {}},
    };
    for (const Case& c : cases) {
        SUBCASE(c.name)
        {
            const OdometryFile f = parse_odometry(c.text, "odometry.csv");
            REQUIRE(f.samples.size() == c.samples.size());
            CHECK(f.lines.size() == f.samples.size());
            for (std::size_t i = 0; i < c.samples.size(); ++i) {
                CHECK(f.samples[i].t_ns == c.samples[i].t_ns);
                CHECK(f.samples[i].v_mps == doctest::Approx(c.samples[i].v_mps));
                CHECK(f.samples[i].omega_radps == doctest::Approx(c.samples[i].omega_radps));
            }
            REQUIRE(f.problems.size() == c.problems.size());
            for (std::size_t i = 0; i < c.problems.size(); ++i) {
                INFO(f.problems[i].to_string());
                CHECK(f.problems[i].to_string().rfind(c.problems[i], 0) == 0);
            }
        }
    }
    SUBCASE("format round trip")
    {
        const OdometrySample s {1700000000000000000, 0.123456789, -1.5};
        const OdometryFile f = parse_odometry(std::string(kOdometryHeader) + "\n" + format_odometry_line(s), "o");
        REQUIRE(f.samples.size() == 1);
        CHECK(f.samples[0].t_ns == s.t_ns);
        CHECK(f.samples[0].v_mps == doctest::Approx(s.v_mps).epsilon(1e-9));
        CHECK(f.samples[0].omega_radps == s.omega_radps);
    }
}

TEST_CASE("parse_gpio")
{
    struct Case {
        const char* name;
        std::string text;
        std::vector<GpioEvent> events;
        std::vector<std::string> problems;
    };
    const Case cases[] = {
        {"good with # header", "#t_ns,line,value\n10,17,1\n10,22,0\n20,17,0\n", {{10, 17, 1}, {10, 22, 0}, {20, 17, 0}},
            {}},
        {"plain header", "t_ns,line,value\r\n10,17,1\r\n", {{10, 17, 1}}, {}},
        {"value not 0/1", "#h\n10,17,2\n", {}, {"gpio.csv:2: value '2' is not 0 or 1"}},
        {"negative line", "#h\n10,-1,1\n", {}, {"gpio.csv:2: line offset '-1' out of range"}},
        {"non-numeric line", "#h\n10,a,1\n", {}, {"gpio.csv:2: non-numeric line 'a'"}},
        {"backwards", "#h\n10,1,1\n9,1,0\n", {{10, 1, 1}}, {"gpio.csv:3: timestamp not increasing"}},
        {"four fields", "#h\n10,1,1,1\n", {}, {"gpio.csv:2: expected 3"}},
    };
    for (const Case& c : cases) {
        SUBCASE(c.name)
        {
            const GpioFile f = parse_gpio(c.text, "gpio.csv");
            REQUIRE(f.events.size() == c.events.size());
            for (std::size_t i = 0; i < c.events.size(); ++i) {
                CHECK(f.events[i].t_ns == c.events[i].t_ns);
                CHECK(f.events[i].line == c.events[i].line);
                CHECK(f.events[i].value == c.events[i].value);
            }
            REQUIRE(f.problems.size() == c.problems.size());
            for (std::size_t i = 0; i < c.problems.size(); ++i) {
                INFO(f.problems[i].to_string());
                CHECK(f.problems[i].to_string().rfind(c.problems[i], 0) == 0);
            }
        }
    }
    SUBCASE("format round trip")
    {
        const GpioEvent e {1700000000000000000, 17, 1};
        const GpioFile f = parse_gpio(std::string(kGpioHeader) + "\n" + format_gpio_line(e), "g");
        REQUIRE(f.events.size() == 1);
        CHECK(f.events[0].t_ns == e.t_ns);
        CHECK(f.events[0].line == 17);
        CHECK(f.events[0].value == 1);
    }
}

// The cam0 sensor.yaml of EuRoC's MH_01_easy, verbatim (no %YAML header, comments, a trailing comment
// after a flow sequence).
constexpr const char* kEurocSensorYaml = R"(# General sensor definitions.
sensor_type: camera
comment: VI-Sensor cam0 (MT9M034)

# Sensor extrinsics wrt. the body-frame.
T_BS:
  cols: 4
  rows: 4
  data: [0.0148655429818, -0.999880929698, 0.00414029679422, -0.0216401454975,
         0.999557249008, 0.0149672133247, 0.025715529948, -0.064676986768,
        -0.0257744366974, 0.00375618835797, 0.999660727178, 0.00981073058949,
         0.0, 0.0, 0.0, 1.0]

# Camera specific definitions.
rate_hz: 20
resolution: [752, 480]
camera_model: pinhole
intrinsics: [458.654, 457.296, 367.215, 248.375] #fu, fv, cu, cv
distortion_model: radial-tangential
distortion_coefficients: [-0.28340811, 0.07395907, 0.00019359, 1.76187114e-05]
)";

TEST_CASE("sensor.yaml")
{
    SUBCASE("real EuRoC file")
    {
        SensorInfo s;
        std::string why;
        REQUIRE_MESSAGE(parse_sensor_yaml(kEurocSensorYaml, "cam0/sensor.yaml", &s, &why), why);
        CHECK(s.comment == "VI-Sensor cam0 (MT9M034)");
        CHECK(s.width == 752);
        CHECK(s.height == 480);
        CHECK(s.rate_hz == 20.0);
        CHECK(s.calibration.known);
        CHECK(s.calibration.fx == doctest::Approx(458.654));
        CHECK(s.calibration.fy == doctest::Approx(457.296));
        CHECK(s.calibration.cx == doctest::Approx(367.215));
        CHECK(s.calibration.cy == doctest::Approx(248.375));
        CHECK(s.calibration.distortion[0] == doctest::Approx(-0.28340811));
        CHECK(s.calibration.distortion[3] == doctest::Approx(1.76187114e-05));
        CHECK(s.calibration.T_BS[1] == doctest::Approx(-0.999880929698));
        CHECK(s.calibration.T_BS[11] == doctest::Approx(0.00981073058949));
        CHECK(s.calibration.T_BS[15] == 1.0);
    }
    SUBCASE("with a %YAML header")
    {
        SensorInfo s;
        std::string why;
        CHECK(parse_sensor_yaml(std::string("%YAML:1.0\n") + kEurocSensorYaml, "s.yaml", &s, &why));
        CHECK(s.width == 752);
    }
    SUBCASE("round trip")
    {
        SensorInfo in;
        in.comment = "left: test # camera";
        in.width = 640;
        in.height = 480;
        in.rate_hz = 29.97;
        in.calibration.known = true;
        in.calibration.fx = 501.25;
        in.calibration.fy = 499.5;
        in.calibration.cx = 319.5;
        in.calibration.cy = 241.0;
        in.calibration.distortion[0] = -0.1;
        in.calibration.distortion[3] = 1e-5;
        in.calibration.T_BS[3] = 0.1;
        in.calibration.T_BS[7] = -0.025;
        const std::string text = format_sensor_yaml(in);
        CHECK(text.find("%YAML") == std::string::npos);
        SensorInfo out;
        std::string why;
        REQUIRE_MESSAGE(parse_sensor_yaml(text, "s.yaml", &out, &why), why);
        CHECK(out.width == 640);
        CHECK(out.height == 480);
        CHECK(out.rate_hz == doctest::Approx(29.97));
        CHECK(out.calibration.known);
        CHECK(out.calibration.fx == in.calibration.fx);
        CHECK(out.calibration.fy == in.calibration.fy);
        CHECK(out.calibration.cx == in.calibration.cx);
        CHECK(out.calibration.cy == in.calibration.cy);
        for (int i = 0; i < 4; ++i) {
            CHECK(out.calibration.distortion[i] == doctest::Approx(in.calibration.distortion[i]));
        }
        for (int i = 0; i < 16; ++i) {
            CHECK(out.calibration.T_BS[i] == doctest::Approx(in.calibration.T_BS[i]));
        }
        CHECK(out.comment == "left test camera");
    }
    SUBCASE("bad files name the file and the fault")
    {
        struct Case {
            const char* name;
            std::string text;
            const char* why;
        };
        const Case cases[] = {
            {"not YAML", "{{{{ [[[", "s.yaml: "},
            {"not a camera", "sensor_type: imu\n", "sensor_type is not 'camera'"},
            {"short intrinsics", "intrinsics: [1, 2, 3]\n", "intrinsics: expected a list of 4 numbers"},
            {"text intrinsics", "intrinsics: [a, b, c, d]\n", "intrinsics: item 0 is not a number"},
            {"bad T_BS", "T_BS:\n  cols: 3\n  rows: 4\n  data: [1]\n", "T_BS: expected a 4x4 matrix"},
            {"fisheye", "camera_model: omni\n", "camera_model"},
            {"equidistant", "distortion_model: equidistant\n", "distortion_model"},
            {"resolution", "resolution: [-1, 5]\n", "resolution: out of range"},
            {"NUL", std::string("rate_hz: 2\0\n", 12), "NUL"},
            {"line without a key", "sensor_type: camera\nrate_hz 20\n", "line 2: expected \"key: value\""},
            {"unclosed list", "intrinsics: [1, 2,\n 3, 4\nrate_hz: 2\n", "line 1: intrinsics: the list has no closing ']'"},
            {"text after a list", "resolution: [1, 2] 3\n", "line 1: resolution: text after the closing ']'"},
            {"nested list", "intrinsics: [[1, 2], 3, 4]\n", "nested lists"},
            {"block list", "intrinsics:\n  - 1\n", "line 2: block lists"},
            {"duplicate key", "rate_hz: 2\nrate_hz: 3\n", "line 2: duplicate key \"rate_hz\""},
            {"stray indentation", "  rate_hz: 2\n", "line 1: unexpected indentation"},
            {"tab indentation", "T_BS:\n\tcols: 4\n", "line 2: tab in the indentation"},
            {"unterminated quote", "comment: \"left\n", "comment: unterminated quoted string"},
            {"T_BS without data", "T_BS:\n  cols: 4\n  rows: 4\n", "T_BS.data: expected a list of 16 numbers"},
            {"T_BS as a scalar", "T_BS: 4\n", "T_BS: expected a mapping"},
            {"rate as text", "rate_hz: fast\n", "rate_hz: expected a number"},
            {"infinite focal length", "intrinsics: [inf, 1, 2, 3]\n", "intrinsics: item 0 is not finite"},
            {"empty document", "# only a comment\n", "not a YAML mapping"},
        };
        for (const Case& c : cases) {
            SUBCASE(c.name)
            {
                SensorInfo s;
                std::string why;
                CHECK_FALSE(parse_sensor_yaml(c.text, "s.yaml", &s, &why));
                INFO(why);
                CHECK(why.rfind("s.yaml: ", 0) == 0);
                CHECK(why.find(c.why) != std::string::npos);
            }
        }
    }
    SUBCASE("quoted scalars and comments")
    {
        SensorInfo s;
        std::string why;
        REQUIRE(parse_sensor_yaml("---\nsensor_type: 'camera' # type\ncomment: \"left # 1\"\nrate_hz: +20\n...\n",
            "s.yaml", &s, &why));
        CHECK(s.comment == "left # 1");
        CHECK(s.rate_hz == 20.0);
    }
    SUBCASE("missing keys keep defaults")
    {
        SensorInfo s;
        std::string why;
        REQUIRE(parse_sensor_yaml("sensor_type: camera\n", "s.yaml", &s, &why));
        CHECK_FALSE(s.calibration.known);
        CHECK(s.width == 0);
        CHECK(s.calibration.T_BS[0] == 1.0);
    }
}
