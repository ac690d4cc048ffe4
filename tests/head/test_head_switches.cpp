// Home and limit switches on GPIO (app/head/head_switches.h) feeding HeadDrives on the simulated
// drives: the switch table, homing on a home switch wired to a simulated GPIO line, a limit switch
// that stops a move, and the head mode's config checks.
#include "gpio/sim_gpio.h"
#include "head/head_switches.h"
#include "head_rig.h"
#include "modes/head.h"

#include <doctest/doctest.h>

#include <cmath>

using namespace head_rig;

TEST_CASE("switch lines: home lines from the joints, limit lines from head.limit_lines")
{
    HeadModel m = isr_head_model();
    std::string why;
    REQUIRE(parse_joints("neck_pan:-110,110,360,2000,277.7777778,1,7,0; left_oca:off", &m, &why));
    HeadSwitchMap map;
    REQUIRE_MESSAGE(parse_switch_lines(m, " neck_pan:8,9; neck_tilt:-,10 ", &map, &why), why);
    CHECK(map[index(Axis::NeckPan)].home == "7");
    CHECK(map[index(Axis::NeckPan)].limit_negative == "8");
    CHECK(map[index(Axis::NeckPan)].limit_positive == "9");
    CHECK(map[index(Axis::NeckTilt)].limit_negative.empty());
    CHECK(map[index(Axis::NeckTilt)].limit_positive == "10");

    struct Case {
        const char* text;
        const char* reason;
    };
    for (const Case c : {Case {"neck_pan:8", "expected joint:negative_line,positive_line"},
             Case {"neck_pan:8,9,10", "expected joint"}, Case {"nose:1,2", "unknown joint"},
             Case {"left_oca:1,2", "has no left_oca joint"}, Case {"neck_pan:1,2; neck_pan:3,4", "listed twice"},
             Case {"neck_pan:-,-", "names no line"}}) {
        CAPTURE(c.text);
        CHECK_FALSE(parse_switch_lines(m, c.text, &map, &why));
        CHECK(why.find(c.reason) != std::string::npos);
        CHECK(why.find("head.limit_lines entry") != std::string::npos);
    }
}

namespace {

// A head whose neck pan homes on a GPIO home switch and has GPIO limit switches; the test wires the
// simulated axis's true position to the simulated lines (active low), as the switches would be.
struct SwitchRig {
    HeadDrivesOptions options;
    HeadSwitches switches;
    SimGpioLines* sim = nullptr;
    std::unique_ptr<Rig> rig;
    bool home_active = false;
    bool limit_active = false;
    double limit_at = 0.5; // rad: the positive limit switch closes beyond this

    SwitchRig()
    {
        options = four_joints("neck_pan:-110,110,360,2000,277.7777778,1,20,0");
        options.switches_from_owner = true;
        options.sim_start[index(Axis::NeckPan)] = 0.3; // right of the home switch; the encoder reads 0 there
        HeadSwitchMap map;
        std::string why;
        REQUIRE_MESSAGE(parse_switch_lines(options.motion.model, "neck_pan:21,22", &map, &why), why);
        HeadSwitchesOptions so;
        so.debounce_ns = 0;
        REQUIRE_MESSAGE(switches.configure(map, so, &why), why);
        REQUIRE(switches.configured());
        sim = dynamic_cast<SimGpioLines*>(switches.lines());
        REQUIRE(sim != nullptr);
        rig = std::make_unique<Rig>(options);
    }
    void step()
    {
        const double truth = rig->head.sim_true_position(Axis::NeckPan);
        const bool home = truth <= 0.0;
        const bool limit = truth >= limit_at;
        if (home != home_active) {
            REQUIRE(sim->inject("neck_pan_home", !home) == 0); // active low: closed pulls the line low
            home_active = home;
        }
        if (limit != limit_active) {
            REQUIRE(sim->inject("neck_pan_limit_positive", !limit) == 0);
            limit_active = limit;
        }
        REQUIRE(switches.poll(rig->head) == 0);
        rig->step();
    }
    bool run_until(const std::function<bool()>& done, int max_ms)
    {
        for (int i = 0; i < max_ms; ++i) {
            step();
            if (done()) {
                return true;
            }
        }
        return false;
    }
};

} // namespace

TEST_CASE("homing on a GPIO home switch, then a GPIO limit switch stops the move")
{
    SwitchRig r;
    HeadMotion& m = r.rig->head.motion();
    REQUIRE(r.run_until([&] { return r.rig->head.homed(); }, 20000));
    CHECK(r.switches.levels(Axis::NeckPan).home == (r.rig->head.sim_true_position(Axis::NeckPan) <= 0.0));
    // Homed on the switch: the joint position agrees with the truth to a few encoder counts.
    const double counts = m.model().joint(Axis::NeckPan).counts_per_unit;
    CHECK(std::abs(m.axis(Axis::NeckPan).position() - r.rig->head.sim_true_position(Axis::NeckPan)) * counts < 50);

    // A move to 1 rad runs into the positive limit switch at 0.5 rad and stops there.
    const JointTarget t[] = {{Axis::NeckPan, 1.0}};
    REQUIRE(m.move(t, r.rig->t_ns) == CommandResult::Ok);
    REQUIRE(r.run_until([&] { return m.axis(Axis::NeckPan).limit_hit(); }, 5000));
    CHECK(r.limit_active);
    for (int i = 0; i < 500; ++i) {
        r.step();
    }
    const double stopped = r.rig->head.sim_true_position(Axis::NeckPan);
    // Held where the switch closed (the hold set-point lags the truth by the feedback delay), far short
    // of 1 rad.
    CHECK(std::abs(stopped - r.limit_at) < 0.02);
    // Moving back away from the switch is allowed.
    const JointTarget back[] = {{Axis::NeckPan, 0.2}};
    REQUIRE(m.move(back, r.rig->t_ns) == CommandResult::Ok);
    REQUIRE(r.run_until([&] { return m.axis(Axis::NeckPan).settled(0.001); }, 5000));
    CHECK_FALSE(r.switches.levels(Axis::NeckPan).limit_positive);
}

TEST_CASE("head mode: switch inputs from the config")
{
    CameraInfo cam;
    cam.width = 320;
    cam.height = 240;
    ProcessorContext ctx;
    ctx.deterministic = true;
    struct Case {
        const char* name;
        const char* inputs;
        const char* joints;
        const char* limits;
        const char* reason; // "" = accepted
    };
    const std::string off = kFourJoints;
    for (const Case c : {Case {"gpio lines", "gpio", "neck_pan:-110,110,360,2000,277.7777778,1,20,0", "neck_tilt:21,22", ""},
             Case {"limits need gpio", "sim", "", "neck_pan:1,2", "read from GPIO only"},
             Case {"gpio without lines", "gpio", "", "", "no joint has a home_line"},
             Case {"bad limit entry", "gpio", "", "neck_pan:1", "head.limit_lines entry 1"}}) {
        CAPTURE(c.name);
        Config config;
        config.general.mode = "head";
        config.head.switch_inputs = c.inputs;
        config.head.joints = off + "; " + c.joints;
        config.head.limit_lines = c.limits;
        config.head.home_at_start = false;
        HeadProcessor p;
        std::string why;
        const bool ok = p.configure(config, cam, ctx, &why);
        CHECK_MESSAGE(ok == (c.reason[0] == '\0'), why);
        if (ok) {
            CHECK(p.switches().configured());
        } else {
            CHECK(why.find(c.reason) != std::string::npos);
        }
    }
}
