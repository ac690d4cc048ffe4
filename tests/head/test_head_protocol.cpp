// The head's ASCII command protocol: a table of valid requests and of malformed ones with the error
// code each must give, units, and the reply format.
#include "head/protocol.h"

#include <doctest/doctest.h>

#include <cmath>
#include <numbers>
#include <string>

using namespace ocellus::head;

TEST_CASE("valid requests parse")
{
    Request r;
    SUBCASE("MOVE with several joints")
    {
        const ParseResult p = parse_request("17 MOVE neck_pan 10.5 neck_tilt -3 baseline 200\n", &r);
        REQUIRE(p.ok());
        CHECK(r.seq == 17);
        CHECK(r.verb == Verb::Move);
        REQUIRE(r.move_count == 3);
        CHECK(r.moves[0].axis == Axis::NeckPan);
        CHECK(r.moves[0].value == 10.5);
        CHECK(r.moves[2].axis == Axis::Baseline);
        CHECK(to_joint_units(Axis::NeckPan, 180.0) == doctest::Approx(std::numbers::pi));
        CHECK(to_joint_units(Axis::Baseline, 200.0) == doctest::Approx(0.2));
        CHECK(to_joint_units(Axis::LeftZoom, 0.5) == 0.5);
        CHECK(to_protocol_units(Axis::NeckTilt, std::numbers::pi / 2) == doctest::Approx(90));
    }
    SUBCASE("the other verbs")
    {
        REQUIRE(parse_request("0 HOME", &r).ok());
        CHECK((r.verb == Verb::Home && !r.has_axis));
        REQUIRE(parse_request("1 HOME left_pan", &r).ok());
        CHECK((r.has_axis && r.axis == Axis::LeftPan));
        REQUIRE(parse_request("4294967295 STOP\r\n", &r).ok());
        CHECK(r.seq == 4294967295u);
        REQUIRE(parse_request("3 MOVEV right_pan -20", &r).ok());
        CHECK((r.verb == Verb::MoveVelocity && r.move_count == 1 && r.moves[0].value == -20));
        REQUIRE(parse_request("4\tGAZE  320 240", &r).ok());
        CHECK((r.verb == Verb::Gaze && r.x == 320 && r.y == 240));
        REQUIRE(parse_request("5 FIXATE 1.5 0.2 0.3", &r).ok());
        CHECK((r.verb == Verb::Fixate && r.z == 0.3));
        REQUIRE(parse_request("6 STATUS", &r).ok());
        REQUIRE(parse_request("7 RESET", &r).ok());
    }
}

TEST_CASE("malformed requests are rejected with the code naming the problem")
{
    struct Case {
        std::string text;
        ProtocolError error;
        bool has_seq;
    };
    const Case cases[] = {
        {"", ProtocolError::Empty, false},
        {"   \n", ProtocolError::Empty, false},
        {std::string(513, '1'), ProtocolError::TooLong, false},
        {std::string("1 STOP\0", 7), ProtocolError::BadCharacter, false},
        {"1 STOP \x80", ProtocolError::BadCharacter, false},
        {"STOP", ProtocolError::BadSequence, false},
        {"-1 STOP", ProtocolError::BadSequence, false},
        {"4294967296 STOP", ProtocolError::BadSequence, false},
        {"12", ProtocolError::UnknownVerb, true},
        {"12 stop", ProtocolError::UnknownVerb, true},
        {"12 JUMP", ProtocolError::UnknownVerb, true},
        {"12 MOVE", ProtocolError::FieldCount, true},
        {"12 MOVE neck_pan", ProtocolError::FieldCount, true},
        {"12 MOVE neck_yaw 3", ProtocolError::UnknownAxis, true},
        {"12 MOVE neck_pan 3x", ProtocolError::BadNumber, true},
        {"12 MOVE neck_pan nan", ProtocolError::BadNumber, true},
        {"12 MOVE neck_pan inf", ProtocolError::BadNumber, true},
        {"12 MOVE neck_pan 1e999", ProtocolError::BadNumber, true},
        {"12 MOVE neck_pan +3", ProtocolError::BadNumber, true},
        {"12 MOVE neck_pan 1 neck_pan 2", ProtocolError::DuplicateAxis, true},
        {"12 MOVEV neck_pan 1 neck_tilt 2", ProtocolError::FieldCount, true},
        {"12 STOP now", ProtocolError::FieldCount, true},
        {"12 HOME neck_pan neck_tilt", ProtocolError::FieldCount, true},
        {"12 HOME eyes", ProtocolError::UnknownAxis, true},
        {"12 GAZE 1", ProtocolError::FieldCount, true},
        {"12 FIXATE 1 2 z", ProtocolError::BadNumber, true},
        {"12" + std::string(40, ' ') + "MOVE" + std::string(" neck_pan 1").append(std::string(200, ' ')) +
                std::string(100, 'x'),
            ProtocolError::FieldCount, true},
    };
    for (const Case& c : cases) {
        CAPTURE(c.text);
        Request r;
        r.seq = 999;
        const ParseResult p = parse_request(c.text, &r);
        CHECK(p.error == c.error);
        CHECK(p.has_seq == c.has_seq);
        CHECK(r.seq == 999); // untouched on failure
        const std::string reply = format_error(p);
        CHECK(reply.rfind(c.has_seq ? "12 ERR " : "- ERR ", 0) == 0);
        CHECK(reply.find(to_string(c.error)) != std::string::npos);
    }
}

TEST_CASE("replies")
{
    CHECK(format_ok(5) == "5 OK");
    CHECK(format_ok(5, "homed") == "5 OK homed");
    CHECK(format_error(9, "not-homed", "neck_pan") == "9 ERR not-homed neck_pan");
    CHECK(format_ok(1, std::string(5000, 'a')).size() == kMaxReplyBytes);
}

TEST_CASE("format_request gives the canonical datagram that parses back")
{
    const char* cases[] = {"1 HOME", "2 HOME right_tilt", "3 MOVE neck_pan 0.1 left_zoom 0.5", "4 MOVEV baseline -2.5",
        "5 STOP", "6 STATUS", "7 GAZE 1.25 -3", "8 FIXATE 1e-07 2 3e+05", "9 RESET"};
    for (const char* c : cases) {
        CAPTURE(c);
        Request r;
        REQUIRE(parse_request(c, &r).ok());
        CHECK(format_request(r) == c);
    }
    Request r;
    REQUIRE(parse_request("10   MOVE\tneck_tilt   -0.30000000000000004\n", &r).ok());
    CHECK(format_request(r) == "10 MOVE neck_tilt -0.30000000000000004");
}
