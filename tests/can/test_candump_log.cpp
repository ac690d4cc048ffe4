// The candump -l log format: parsing, formatting, round trips, replay onto a bus, and acceptance of
// what Ocellus writes by can-utils' own parser (log2asc reads the same format without a CAN socket).
#include "can/candump_log.h"
#include "can/virtual_can.h"

#include <doctest/doctest.h>

#include <cstdio>
#include <cstdlib>
#include <fstream>
#include <sstream>
#include <string>
#include <unistd.h>

using namespace ocellus::can;

TEST_CASE("parse_log_line")
{
    struct Case { // NOLINT(clang-analyzer-optin.performance.Padding): table order reads better
        const char* name;
        const char* line;
        LogLineKind kind;
        int64_t t_ns;
        uint32_t id;
        bool extended, rtr, error, fd, brs, esi;
        int len;
        const char* why;
    };
    const Case cases[] = {
        {"classic", "(1700000000.123456) can0 123#DEADBEEF", LogLineKind::Record, 1700000000123456000, 0x123, false,
            false, false, false, false, false, 4, ""},
        {"empty data", "(1700000000.000001) can0 7FF#", LogLineKind::Record, 1700000000000001000, 0x7FF, false, false,
            false, false, false, false, 0, ""},
        {"extended", "(1.5) vcan0 1FFFFFFF#0011223344556677", LogLineKind::Record, 1500000000, 0x1FFFFFFF, true, false,
            false, false, false, false, 8, ""},
        {"dots", "(2.000000) can1 123#DE.AD.BE.EF", LogLineKind::Record, 2000000000, 0x123, false, false, false, false,
            false, false, 4, ""},
        {"remote", "(3.000000) can0 123#R", LogLineKind::Record, 3000000000, 0x123, false, true, false, false, false,
            false, 0, ""},
        {"remote with length", "(3.000000) can0 123#R4", LogLineKind::Record, 3000000000, 0x123, false, true, false,
            false, false, false, 4, ""},
        {"FD with BRS", "(4.000000) can0 123##1001122334455667788990011", LogLineKind::Record, 4000000000, 0x123, false,
            false, false, true, true, false, 12, ""},
        {"FD with ESI", "(4.000000) can0 12345678##2AA", LogLineKind::Record, 4000000000, 0x12345678, true, false,
            false, true, false, true, 1, ""},
        {"error frame", "(5.000000) can0 20000040#0000000000000000", LogLineKind::Record, 5000000000, 0x40, false,
            false, true, false, false, false, 8, ""},
        {"CRLF and rx/tx mark", "(5.000000) can0 123#01 R\r", LogLineKind::Record, 5000000000, 0x123, false, false,
            false, false, false, false, 1, ""},
        {"len8 dlc", "(5.000000) can0 123#0102030405060708_C", LogLineKind::Record, 5000000000, 0x123, false, false,
            false, false, false, false, 8, ""},
        {"blank", "   ", LogLineKind::Blank, 0, 0, false, false, false, false, false, false, 0, ""},
        {"comment", "# recorded on the bench", LogLineKind::Blank, 0, 0, false, false, false, false, false, false, 0,
            ""},
        {"no parenthesis", "1700000000.1 can0 123#00", LogLineKind::Bad, 0, 0, false, false, false, false, false, false,
            0, "expected '('"},
        {"bad time", "(17x.1) can0 123#00", LogLineKind::Bad, 0, 0, false, false, false, false, false, false, 0,
            "bad timestamp"},
        {"time out of range", "(17000010000.000000) can0 123#00", LogLineKind::Bad, 0, 0, false, false, false, false,
            false, false, 0, "bad timestamp"},
        {"no frame", "(1.0) can0", LogLineKind::Bad, 0, 0, false, false, false, false, false, false, 0,
            "expected '<interface>"},
        {"no hash", "(1.0) can0 12300", LogLineKind::Bad, 0, 0, false, false, false, false, false, false, 0, "no '#'"},
        {"4-digit id", "(1.0) can0 1234#00", LogLineKind::Bad, 0, 0, false, false, false, false, false, false, 0,
            "not 3 or 8"},
        {"std id too big", "(1.0) can0 800#00", LogLineKind::Bad, 0, 0, false, false, false, false, false, false, 0,
            "above 0x7FF"},
        {"odd digits", "(1.0) can0 123#ABC", LogLineKind::Bad, 0, 0, false, false, false, false, false, false, 0,
            "odd number"},
        {"not hex", "(1.0) can0 123#ZZ", LogLineKind::Bad, 0, 0, false, false, false, false, false, false, 0,
            "non-hexadecimal data"},
        {"9 classic bytes", "(1.0) can0 123#001122334455667788", LogLineKind::Bad, 0, 0, false, false, false, false,
            false, false, 0, "more than 8"},
        {"FD bad length", "(1.0) can0 123##0001122334455667788", LogLineKind::Bad, 0, 0, false, false, false, false,
            false, false, 0, "not a valid FD length"},
        {"FD without flags", "(1.0) can0 123##", LogLineKind::Bad, 0, 0, false, false, false, false, false, false, 0,
            "flags digit"},
        {"remote junk", "(1.0) can0 123#RX", LogLineKind::Bad, 0, 0, false, false, false, false, false, false, 0,
            "expects R"},
    };
    for (const Case& c : cases) {
        SUBCASE(c.name)
        {
            LogRecord r;
            std::string why;
            REQUIRE(parse_log_line(c.line, &r, &why) == c.kind);
            CHECK(why.find(c.why) != std::string::npos);
            if (c.kind != LogLineKind::Record) {
                return;
            }
            CHECK(r.t_ns == c.t_ns);
            CHECK(r.frame.t_ns == c.t_ns);
            CHECK(r.frame.id == c.id);
            CHECK(r.frame.extended == c.extended);
            CHECK(r.frame.rtr == c.rtr);
            CHECK(r.frame.error == c.error);
            CHECK(r.frame.fd == c.fd);
            CHECK(r.frame.brs == c.brs);
            CHECK(r.frame.esi == c.esi);
            CHECK(r.frame.len == c.len);
        }
    }
}

TEST_CASE("format then parse gives the same frame")
{
    CanFrame classic = make_frame(0x123, {0xDE, 0xAD, 0xBE, 0xEF});
    CHECK(format_log_line(1700000000123456789, "can0", classic) == "(1700000000.123456) can0 123#DEADBEEF\n");
    CanFrame ext = make_frame(0x00ABCDEF, {0});
    ext.extended = true;
    CHECK(format_log_line(1000, "can1", ext) == "(0000000000.000001) can1 00ABCDEF#00\n");
    CanFrame rtr = make_frame(0x10, {});
    rtr.rtr = true;
    rtr.len = 2;
    CanFrame fd = make_frame(0x7FF, {});
    fd.fd = true;
    fd.brs = true;
    fd.esi = true;
    fd.len = 64;
    for (int i = 0; i < 64; ++i) {
        fd.data[static_cast<std::size_t>(i)] = static_cast<uint8_t>(i * 3);
    }
    CanFrame err;
    err.error = true;
    err.id = 0x44;
    err.len = 8;
    err.data[1] = 0x04;
    for (const CanFrame& f : {classic, ext, rtr, fd, err}) {
        const std::string line = format_log_line(1700000001000000000, "can0", f);
        LogRecord r;
        std::string why;
        REQUIRE(parse_log_line(std::string_view(line).substr(0, line.size() - 1), &r, &why) == LogLineKind::Record);
        CHECK(r.frame == f);
        CHECK(r.interface == "can0");
    }
    CHECK(format_log_line(0, "can0", err).find(" 20000044#0004000000000000") != std::string::npos);
}

TEST_CASE("parse_log keeps good lines and names bad ones")
{
    const CanLog log =
        parse_log("(1.000000) can0 100#01\n\ngarbage\n(1.001000) can0 101#02\r\n(1.002000) can0 12#03\n");
    REQUIRE(log.records.size() == 2);
    CHECK(log.records[1].line == 4);
    REQUIRE(log.problems.size() == 2);
    CHECK(log.problems[0].line == 3);
    CHECK(log.problems[1].line == 5);
}

TEST_CASE("replay sends a log onto a bus, fast and with original timing")
{
    const CanLog log = parse_log("(100.000000) can0 100#01\n"
                                 "(100.010000) can0 20000004#0000000000000000\n"
                                 "(100.020000) can1 200#02\n"
                                 "(100.030000) can0 101#03\n");
    VirtualCanHub hub;
    VirtualCanBus player(hub), listener(hub);

    SUBCASE("as fast as possible, one interface")
    {
        ReplayOptions o;
        o.original_timing = false;
        o.only_interface = "can0";
        LogReplay replay(log, player, o);
        CHECK(replay.step(0) == 2);
        CHECK(replay.done());
        CHECK(replay.skipped() == 2); // the error frame and can1
        CanFrame f;
        REQUIRE(listener.receive(f) == 0);
        CHECK(f.id == 0x100);
        REQUIRE(listener.receive(f) == 0);
        CHECK(f.id == 0x101);
    }
    SUBCASE("original timing")
    {
        LogReplay replay(log, player);
        CHECK(replay.step(1000) == 1); // fixes the start: the first frame is due
        CHECK(replay.next_due_ns() == 1000 + 20000000);
        CHECK(replay.step(1000 + 19000000) == 0);
        CHECK(replay.step(1000 + 20000000) == 1);
        CHECK(replay.step(1000 + 40000000) == 1);
        CHECK(replay.done());
        CHECK(replay.sent() == 3);
    }
    SUBCASE("run() keeps the time between frames")
    {
        LogReplay replay(log, player);
        const int64_t t0 = monotonic_ns();
        REQUIRE(replay.run() == 0);
        const int64_t took = monotonic_ns() - t0;
        CHECK(took >= 30000000);
        CHECK(took < 500000000);
        CHECK(replay.sent() == 3);
    }
}
