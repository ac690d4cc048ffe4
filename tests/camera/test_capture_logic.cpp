// Host tests of the parts of live capture that need no device: format negotiation, sequence-gap
// drop counting, the reconnect backoff schedule, the controls list, stereo pairing by timestamp,
// side-by-side splitting and MJPG decoding.
#include "camera/capture_logic.h"
#include "camera/mjpeg_decoder.h"

#include <doctest/doctest.h>
#include <opencv2/imgcodecs.hpp>

#include <vector>

using namespace ocellus;

TEST_CASE("negotiate_format picks the wanted format or the best offered one")
{
    struct Case {
        const char* wanted;
        std::vector<uint32_t> offered;
        uint32_t expected; // 0: refused
        const char* why_contains;
    };
    const uint32_t yuyv = fourcc("YUYV");
    const uint32_t mjpg = fourcc("MJPG");
    const uint32_t grey = fourcc("GREY");
    const uint32_t nv12 = fourcc("NV12");
    const uint32_t uyvy = fourcc("UYVY");
    const Case cases[] = {
        {"YUYV", {mjpg, yuyv}, yuyv, ""},
        {"MJPG", {mjpg, yuyv}, mjpg, ""},
        {"auto", {mjpg, yuyv}, yuyv, ""}, // raw before compressed
        {"auto", {nv12, grey}, grey, ""},
        {"auto", {mjpg}, mjpg, ""},
        {"NV12", {yuyv, mjpg}, 0, "it offers YUYV MJPG"},
        {"auto", {uyvy}, 0, "offers none"},
        {"BGR3", {yuyv}, 0, "not one Ocellus captures"},
        {"GREY", {}, 0, "offers nothing"},
    };
    for (const Case& c : cases) {
        CAPTURE(c.wanted);
        std::string why;
        const auto got = negotiate_format(c.wanted, c.offered, &why);
        if (c.expected == 0) {
            CHECK(!got);
            CHECK(why.find(c.why_contains) != std::string::npos);
        } else {
            REQUIRE(got);
            CHECK(got->fourcc == c.expected);
            CHECK(got->compressed == (c.expected == mjpg));
        }
    }
    CHECK(fourcc_name(fourcc("Y16 ")) == "Y16");
}

TEST_CASE("SequenceTracker counts gaps as drops")
{
    struct Case {
        std::vector<uint32_t> sequence;
        uint64_t drops;
        uint64_t restarts;
    };
    const Case cases[] = {
        {{0, 1, 2, 3}, 0, 0},
        {{0, 2, 3, 7}, 4, 0},
        {{10, 11, 15}, 3, 0}, // the first frame sets the base, no drop before it
        {{5, 6, 0, 1, 3}, 1, 1}, // a restarted count is not a loss
        {{4, 4}, 0, 1},
    };
    for (const Case& c : cases) {
        SequenceTracker t;
        for (uint32_t s : c.sequence) {
            t.update(s);
        }
        CHECK(t.drops() == c.drops);
        CHECK(t.restarts() == c.restarts);
    }
    SequenceTracker t;
    t.update(100);
    t.reset(); // after a reconnect the driver counts from 0 again
    CHECK(t.update(0) == 0);
    CHECK(t.update(2) == 1);
}

TEST_CASE("Backoff doubles up to its cap")
{
    const Backoff b {100, 1000};
    const int expected[] = {100, 200, 400, 800, 1000, 1000};
    for (int i = 0; i < 6; ++i) {
        CHECK(b.delay_ms(i) == expected[i]);
    }
    CHECK(Backoff {0, 10}.delay_ms(0) == 1);
    CHECK(Backoff {3000, 2000}.delay_ms(0) == 2000);
    CHECK(Backoff {100, 5000}.delay_ms(1000) == 5000);
}

TEST_CASE("parse_controls reads names and ids, and names the bad entry")
{
    std::vector<ControlSetting> c;
    std::string why;
    REQUIRE(parse_controls("Exposure Time, Absolute=100", &c, &why) == false); // comma splits entries
    REQUIRE(parse_controls(" exposure_time_absolute = 100 , gain=-4, 0x00980901=0x10, auto_exposure=1 ", &c, &why));
    REQUIRE(c.size() == 4);
    CHECK(c[0].name == "exposure_time_absolute");
    CHECK(c[0].value == 100);
    CHECK(c[1].value == -4);
    CHECK(c[2].id == 0x00980901);
    CHECK(c[2].name.empty());
    CHECK(c[2].value == 16);
    CHECK(c[3].name == "auto_exposure");
    CHECK(parse_controls("", &c, &why));
    CHECK(c.empty());
    struct Bad {
        const char* text;
        const char* why;
    };
    const Bad bad[] = {
        {"gain", "not name=value"},
        {"=3", "has no name"},
        {"gain=high", "not an integer"},
        {"gain=1, exposure=", "exposure"},
        {"0=1", "out of range"},
    };
    for (const Bad& b : bad) {
        CAPTURE(b.text);
        CHECK(!parse_controls(b.text, &c, &why));
        CHECK(why.find(b.why) != std::string::npos);
    }
    CHECK(control_key("Exposure Time, Absolute") == "exposure_time_absolute");
    CHECK(control_key("Percentage of Dropped Buffers") == "percentage_of_dropped_buffers");
    CHECK(control_key("White Balance, Auto & Preset") == "white_balance_auto_preset");
}

TEST_CASE("StereoPairer pairs by timestamp within the skew and counts the unpaired")
{
    constexpr int64_t ms = 1'000'000;
    SUBCASE("aligned streams pair one to one")
    {
        StereoPairer p(4, 2 * ms);
        StereoPairer::Pair pair;
        for (int i = 0; i < 10; ++i) {
            p.push(0, i % 4, i * 33 * ms);
            p.push(1, i % 4, i * 33 * ms + ms);
            REQUIRE(p.pop_pair(&pair));
            CHECK(pair.left == i % 4);
            CHECK(pair.right == i % 4);
            CHECK(pair.skew_ns == ms);
        }
        CHECK(p.paired() == 10);
        CHECK(p.unpaired() == 0);
    }
    SUBCASE("a frame missing on one side drops its partner-less counterpart")
    {
        StereoPairer p(4, 5 * ms);
        // right misses the frame at 33 ms
        p.push(0, 0, 0);
        p.push(0, 1, 33 * ms);
        p.push(0, 2, 66 * ms);
        p.push(1, 0, 1 * ms);
        p.push(1, 2, 67 * ms);
        StereoPairer::Pair pair;
        REQUIRE(p.pop_pair(&pair));
        CHECK((pair.left == 0 && pair.right == 0));
        REQUIRE(p.pop_pair(&pair));
        CHECK((pair.left == 2 && pair.right == 2));
        CHECK(!p.pop_pair(&pair));
        int side = -1;
        CHECK(p.pop_unpaired(&side) == 1);
        CHECK(side == 0);
        CHECK(p.pop_unpaired(&side) == -1);
        CHECK(p.unpaired() == 1);
    }
    SUBCASE("a closer later frame wins over an in-skew earlier one")
    {
        StereoPairer p(4, 20 * ms);
        p.push(0, 0, 0);
        p.push(0, 1, 15 * ms);
        p.push(1, 7, 14 * ms);
        StereoPairer::Pair pair;
        REQUIRE(p.pop_pair(&pair));
        CHECK(pair.left == 1);
        CHECK(pair.right == 7);
        CHECK(p.unpaired() == 1);
    }
    SUBCASE("a full side drops its oldest frame")
    {
        StereoPairer p(2, ms);
        p.push(0, 0, 0);
        p.push(0, 1, 10 * ms);
        p.push(0, 2, 20 * ms);
        int side = -1;
        CHECK(p.pop_unpaired(&side) == 0);
        CHECK(p.unpaired() == 1);
    }
}

TEST_CASE("split_side_by_side makes two views over the same memory")
{
    std::vector<uint8_t> memory(16 * 4 * 2);
    ImageView whole {memory.data(), 32, 16, 4, PixelFormat::Yuyv, 5};
    ImageView l;
    ImageView r;
    REQUIRE(split_side_by_side(whole, &l, &r));
    CHECK(l.width == 8);
    CHECK(r.width == 8);
    CHECK(l.data == memory.data());
    CHECK(r.data == memory.data() + 16);
    CHECK(r.stride_bytes == 32);
    CHECK(r.t_ns == 5);
    whole.width = 15;
    CHECK(!split_side_by_side(whole, &l, &r));
    whole.width = 6; // halves of 3 pixels cannot hold whole YUYV pairs
    CHECK(!split_side_by_side(whole, &l, &r));
}

TEST_CASE("MjpegDecoder decodes into the caller's memory and names corrupt data")
{
    const cv::Mat bgr = cv::imread(OCELLUS_TEST_DATA_OPENCV "/aloeL.jpg", cv::IMREAD_COLOR);
    REQUIRE_MESSAGE(!bgr.empty(), "opencv-doc's aloeL.jpg is missing (toolchains/dev.sh setup installs it)");
    std::vector<uint8_t> jpeg;
    REQUIRE(cv::imencode(".jpg", bgr, jpeg));
    MjpegDecoder decoder;
    std::string why;
    int w = 0;
    int h = 0;
    REQUIRE(decoder.header(jpeg.data(), jpeg.size(), &w, &h, &why) == 0);
    CHECK(w == bgr.cols);
    CHECK(h == bgr.rows);

    cv::Mat out(h, w, CV_8UC3);
    REQUIRE(decoder.decode(
                jpeg.data(), jpeg.size(), PixelFormat::Bgr8, out.data, static_cast<int>(out.step[0]), w, h, &why) == 0);
    cv::Mat diff;
    cv::absdiff(out, bgr, diff);
    CHECK(cv::mean(diff)[0] < 6.0); // a lossy round trip, but the same picture

    cv::Mat grey(h, w, CV_8UC1);
    REQUIRE(decoder.decode(jpeg.data(), jpeg.size(), PixelFormat::Grey8, grey.data, w, w, h, &why) == 0);
    CHECK(cv::mean(grey)[0] > 10.0);

    CHECK(decoder.decode(jpeg.data(), jpeg.size(), PixelFormat::Bgr8, out.data, static_cast<int>(out.step[0]), w + 2, h,
              &why) == -EINVAL);
    CHECK(why.find("expected") != std::string::npos);
    const uint8_t garbage[] = {1, 2, 3, 4, 5, 6};
    CHECK(decoder.decode(garbage, sizeof garbage, PixelFormat::Bgr8, out.data, w * 3, w, h, &why) == -EINVAL);
    CHECK(why.find("not a JPEG") != std::string::npos);
    std::vector<uint8_t> cut(jpeg.begin(), jpeg.begin() + 200); // header only, no scan data
    const uint64_t warnings = decoder.warnings();
    const int cut_rc =
        decoder.decode(cut.data(), cut.size(), PixelFormat::Bgr8, out.data, static_cast<int>(out.step[0]), w, h, &why);
    CHECK((cut_rc == -EINVAL || decoder.warnings() == warnings + 1)); // refused, or decoded and counted
    CHECK(decoder.decode(jpeg.data(), jpeg.size(), PixelFormat::Yuyv, out.data, w * 2, w, h, &why) == -EINVAL);
}
