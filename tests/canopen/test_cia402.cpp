// CiA 402 pure parts: statusword decoding, the client's controlword path, the device-side
// transitions and unit conversion.
#include "canopen/cia402.h"

#include <doctest/doctest.h>

#include <cmath>
#include <string>

using namespace ocellus::canopen;

TEST_CASE("decode_statusword")
{
    const std::pair<uint16_t, DriveState> cases[] = {
        {0x0000, DriveState::NotReadyToSwitchOn},
        {0x0040, DriveState::SwitchOnDisabled},
        {0x0250, DriveState::SwitchOnDisabled},
        {0x0021, DriveState::ReadyToSwitchOn},
        {0x0231, DriveState::ReadyToSwitchOn},
        {0x0023, DriveState::SwitchedOn},
        {0x0027, DriveState::OperationEnabled},
        {0x1637, DriveState::OperationEnabled},
        {0x0007, DriveState::QuickStopActive},
        {0x000F, DriveState::FaultReactionActive},
        {0x0008, DriveState::Fault},
        {0x2218, DriveState::Fault},
    };
    for (const auto& c : cases) {
        const uint16_t word = c.first;
        const DriveState state = c.second;
        CAPTURE(word);
        CHECK(decode_statusword(word) == state);
        if ((word & 0xFF80) == 0 && (word & 0x10) == 0) {
            CHECK(decode_statusword(state_bits(state)) == state);
        }
    }
}

TEST_CASE("client and device walk the state machine together")
{
    struct Case {
        const char* name;
        DriveState from;
        bool enable;
        std::vector<DriveState> path;
    };
    const Case cases[] = {
        {"enable from switch on disabled", DriveState::SwitchOnDisabled, true,
            {DriveState::ReadyToSwitchOn, DriveState::SwitchedOn, DriveState::OperationEnabled}},
        {"enable from quick stop", DriveState::QuickStopActive, true,
            {DriveState::SwitchOnDisabled, DriveState::ReadyToSwitchOn, DriveState::SwitchedOn,
                DriveState::OperationEnabled}},
        {"enable from fault", DriveState::Fault, true,
            {DriveState::SwitchOnDisabled, DriveState::ReadyToSwitchOn, DriveState::SwitchedOn,
                DriveState::OperationEnabled}},
        {"disable from operation enabled", DriveState::OperationEnabled, false, {DriveState::SwitchOnDisabled}},
    };
    for (const Case& c : cases) {
        SUBCASE(c.name)
        {
            DriveState s = c.from;
            uint16_t previous = 0;
            std::vector<DriveState> path;
            for (int i = 0; i < 10; ++i) {
                bool done = false;
                const uint16_t word = next_controlword(s, c.enable, previous, &done);
                if (done) {
                    break;
                }
                const DriveState next = apply_controlword(s, word, previous);
                previous = word;
                if (next != s) {
                    path.push_back(next);
                }
                s = next;
            }
            CHECK(path == c.path);
        }
    }
}

TEST_CASE("device transitions")
{
    struct Case { // NOLINT(clang-analyzer-optin.performance.Padding): table order reads better
        DriveState from;
        uint16_t controlword;
        uint16_t previous;
        DriveState to;
    };
    const Case cases[] = {
        {DriveState::OperationEnabled, cw::kQuickStop, cw::kEnableOperation, DriveState::QuickStopActive}, // 11
        {DriveState::OperationEnabled, cw::kDisableOperation, cw::kEnableOperation, DriveState::SwitchedOn}, // 5
        {DriveState::OperationEnabled, cw::kShutdown, cw::kEnableOperation, DriveState::ReadyToSwitchOn}, // 8
        {DriveState::OperationEnabled, cw::kDisableVoltage, cw::kEnableOperation, DriveState::SwitchOnDisabled}, // 9
        {DriveState::OperationEnabled, cw::kEnableOperation | cw::kNewSetPoint, cw::kEnableOperation,
            DriveState::OperationEnabled},
        {DriveState::QuickStopActive, cw::kQuickStop, cw::kQuickStop, DriveState::QuickStopActive},
        {DriveState::QuickStopActive, cw::kEnableOperation, cw::kQuickStop, DriveState::OperationEnabled}, // 16
        {DriveState::QuickStopActive, cw::kDisableVoltage, cw::kQuickStop, DriveState::SwitchOnDisabled}, // 12
        {DriveState::SwitchedOn, cw::kQuickStop, cw::kSwitchOn, DriveState::SwitchOnDisabled}, // 10
        {DriveState::ReadyToSwitchOn, cw::kQuickStop, cw::kShutdown, DriveState::SwitchOnDisabled}, // 7
        {DriveState::SwitchOnDisabled, cw::kSwitchOn, 0, DriveState::SwitchOnDisabled}, // must shut down first
        {DriveState::Fault, cw::kFaultReset, 0, DriveState::SwitchOnDisabled}, // 15, rising edge
        {DriveState::Fault, cw::kFaultReset, cw::kFaultReset, DriveState::Fault}, // no edge
        {DriveState::Fault, cw::kEnableOperation, 0, DriveState::Fault},
        {DriveState::NotReadyToSwitchOn, cw::kShutdown, 0, DriveState::NotReadyToSwitchOn},
    };
    for (const Case& c : cases) {
        CAPTURE(to_string(c.from));
        CAPTURE(c.controlword);
        CHECK(apply_controlword(c.from, c.controlword, c.previous) == c.to);
    }
}

TEST_CASE("unit conversion")
{
    UnitScale rad;
    rad.counts_per_unit = 4096.0 / (2 * M_PI);
    CHECK(rad.to_counts(M_PI) == 2048);
    CHECK(rad.to_counts(-M_PI / 2) == -1024);
    CHECK(rad.to_units(4096) == doctest::Approx(2 * M_PI));
    UnitScale metre;
    metre.counts_per_unit = 100000; // 10 um per count on a linear axis
    CHECK(metre.to_counts(0.25) == 25000);
    CHECK(metre.to_counts(1e9) == INT32_MAX);
    CHECK(metre.to_counts(-1e9) == INT32_MIN);
    std::string why;
    CHECK(metre.valid(&why));
    UnitScale bad;
    bad.counts_per_unit = 0;
    CHECK_FALSE(bad.valid(&why));
    CHECK(why.find("counts_per_unit") != std::string::npos);

    DriveOptions o;
    CHECK(o.valid(&why));
    o.node = 0;
    CHECK_FALSE(o.valid(&why));
    CHECK(why.find("node") != std::string::npos);
    o = DriveOptions {};
    o.heartbeat_period_ms = 200; // above the 100 ms consumer timeout
    CHECK_FALSE(o.valid(&why));
    CHECK(why.find("heartbeat") != std::string::npos);
}
