// Frames, filters, the transmit queue and error-frame decoding: the pure parts of drivers/can.
#include "can/can_bus.h"
#include "can/error_frame.h"
#include "can/socketcan_bus.h"
#include "can/tx_queue.h"

#include <doctest/doctest.h>

#include <cerrno>
#include <string>

using namespace ocellus::can;

TEST_CASE("check_frame")
{
    struct Case {
        const char* name = "";
        CanFrame frame;
        int rc = 0;
        const char* why = "";
    };
    CanFrame big_std = make_frame(0x800, {});
    CanFrame ext_ok = make_frame(0x1FFFFFFF, {1});
    ext_ok.extended = true;
    CanFrame ext_big = ext_ok;
    ext_big.id = 0x20000000;
    CanFrame classic9 = make_frame(0x10, {});
    classic9.len = 9;
    CanFrame fd12 = make_frame(0x10, {});
    fd12.fd = true;
    fd12.len = 12;
    CanFrame fd13 = fd12;
    fd13.len = 13;
    CanFrame fd_rtr = fd12;
    fd_rtr.rtr = true;
    CanFrame err = make_bus_off_frame();
    CanFrame brs_classic = make_frame(0x10, {});
    brs_classic.brs = true;
    const Case cases[] = {
        {"standard", make_frame(0x7FF, {1, 2, 3}), 0, ""},
        {"standard id too big", big_std, -EINVAL, "above 0x7FF"},
        {"extended", ext_ok, 0, ""},
        {"extended id too big", ext_big, -EINVAL, "above 0x1FFFFFFF"},
        {"classic length 9", classic9, -EINVAL, "above 8"},
        {"FD length 12", fd12, 0, ""},
        {"FD length 13", fd13, -EINVAL, "CAN FD length"},
        {"FD remote", fd_rtr, -EINVAL, "no remote"},
        {"error frame", err, -EINVAL, "cannot be sent"},
        {"BRS on classic", brs_classic, -EINVAL, "BRS"},
    };
    for (const Case& c : cases) {
        SUBCASE(c.name)
        {
            std::string why;
            CHECK(check_frame(c.frame, &why) == c.rc);
            CHECK(why.find(c.why) != std::string::npos);
        }
    }
}

TEST_CASE("fd_round_len")
{
    const std::pair<std::size_t, uint8_t> cases[] = {
        {0, 0}, {8, 8}, {9, 12}, {12, 12}, {13, 16}, {33, 48}, {49, 64}, {100, 64}};
    for (const auto& [in, out] : cases) {
        CHECK(fd_round_len(in) == out);
    }
}

TEST_CASE("parse_filter and matching")
{
    struct Case { // NOLINT(clang-analyzer-optin.performance.Padding): table order reads better
        const char* text;
        bool ok;
        uint32_t id;
        bool extended;
        bool match;
    };
    const Case cases[] = {
        {"123:7FF", true, 0x123, false, true},
        {"123:7FF", true, 0x124, false, false},
        {"123:7FF", true, 0x123, true, false}, // standard filter ignores extended frames
        {"100:700", true, 0x17F, false, true},
        {"100:700", true, 0x27F, false, false},
        {"123~7FF", true, 0x124, false, true},
        {"123~7FF", true, 0x123, false, false},
        {"12345678:1FFFFFFF", true, 0x12345678, true, true},
        {"12345678:1FFFFFFF", true, 0x678, false, false},
        {"0:0", true, 0x555, false, true},
        {"xyz:7FF", false, 0, false, false},
        {"123", false, 0, false, false},
        {"123:", false, 0, false, false},
        {"3FFFFFFFF:1", false, 0, false, false},
    };
    for (const Case& c : cases) {
        CAPTURE(c.text);
        CAPTURE(c.id);
        CanFilter f;
        std::string why;
        REQUIRE(parse_filter(c.text, &f, &why) == c.ok);
        if (!c.ok) {
            CHECK(why.find(c.text) != std::string::npos);
            continue;
        }
        CanFrame frame = make_frame(c.id, {});
        frame.extended = c.extended;
        CHECK(f.matches(frame) == c.match);
    }
}

TEST_CASE("transmit queue: priority, order, deadline, capacity")
{
    TxQueue q(4);
    CHECK(q.push(make_frame(0x300, {1}), {}) == 0);
    CHECK(q.push(make_frame(0x100, {2}), {}) == 0);
    CHECK(q.push(make_frame(0x300, {3}), {}) == 0); // same priority as the first: after it
    TxOptions urgent;
    urgent.priority = 0;
    urgent.deadline_ns = 1000;
    CHECK(q.push(make_frame(0x700, {4}), urgent) == 0);
    CHECK(q.push(make_frame(0x001, {5}), {}) == -ENOBUFS);
    CHECK(q.size() == 4);

    SUBCASE("order")
    {
        const uint8_t expected[] = {4, 2, 1, 3};
        for (const uint8_t e : expected) {
            REQUIRE(q.front() != nullptr);
            CHECK(q.front()->data[0] == e);
            q.pop_front();
        }
        CHECK(q.front() == nullptr);
    }
    SUBCASE("expired frames are dropped")
    {
        CHECK(q.expire(999) == 0);
        CHECK(q.expire(1001) == 1);
        CHECK(q.front()->data[0] == 2);
        CHECK(q.size() == 3);
    }
}

TEST_CASE("error frames drive the bus state and counters")
{
    struct Step {
        CanFrame frame;
        BusState state = BusState::Active;
        bool bus_off = false;
        bool restarted = false;
    };
    const Step steps[] = {
        {make_ack_error_frame(), BusState::Active, false, false},
        {make_controller_frame(BusState::Warning), BusState::Warning, false, false},
        {make_controller_frame(BusState::Passive), BusState::Passive, false, false},
        {make_bus_off_frame(), BusState::BusOff, true, false},
        {make_controller_frame(BusState::Passive), BusState::BusOff, false, false}, // stays off
        {make_restarted_frame(), BusState::Active, false, true},
        {make_restarted_frame(), BusState::Active, false, false}, // already active: no second restart
    };
    ErrorState state;
    for (const Step& s : steps) {
        const ErrorEvent ev = decode_error_frame(s.frame, state);
        CHECK(state.bus == s.state);
        CHECK(ev.bus_off == s.bus_off);
        CHECK(ev.restarted == s.restarted);
    }
    CHECK(state.counters.error_frames == 7);
    CHECK(state.counters.ack_errors == 1);
    CHECK(state.counters.controller_problems == 3);
    CHECK(state.counters.error_warning == 1);
    CHECK(state.counters.error_passive == 1);
    CHECK(state.counters.bus_off == 1);
    CHECK(state.counters.restarts == 1);
    // A data frame is no error frame.
    CHECK_FALSE(decode_error_frame(make_frame(0x123, {}), state).state_changed);
    CHECK(state.counters.error_frames == 7);
    CHECK(format_counters(state.counters).find("bus_off=1") != std::string::npos);
}

TEST_CASE("SocketCanBus reports a missing interface by name")
{
    SocketCanOptions o;
    o.interface = "nosuchcan7";
    SocketCanBus bus(o);
    const int rc = bus.open();
    // -ENODEV where the kernel has CAN, -EAFNOSUPPORT in a container without it.
    CHECK((rc == -ENODEV || rc == -EAFNOSUPPORT));
    CHECK(bus.last_error().find("nosuchcan7") != std::string::npos);
    CHECK(bus.send(make_frame(1, {})) == -EBADF);
    CanFrame f;
    CHECK(bus.receive(f) == -EBADF);

    SocketCanOptions long_name;
    long_name.interface = "a-name-longer-than-ifnamsiz";
    SocketCanBus bus2(long_name);
    CHECK(bus2.open() == -EINVAL);
}
