#include "gpio/sim_gpio.h"
#ifdef OCELLUS_HAVE_GPIOD
#include "gpio/gpiod_lines.h"
#endif

#include <doctest/doctest.h>

#include <cerrno>
#include <poll.h>
#include <string>
#include <thread>
#include <vector>

using namespace ocellus;

namespace {

constexpr int64_t kMs = 1'000'000;

LineConfig input(std::string name, std::string line, bool active_low = false, int64_t debounce_ns = 0)
{
    LineConfig c;
    c.name = std::move(name);
    c.line = std::move(line);
    c.direction = LineDirection::Input;
    c.active_low = active_low;
    c.debounce_ns = debounce_ns;
    return c;
}

LineConfig output(std::string name, std::string line, bool safe_level, bool active_low = false)
{
    LineConfig c;
    c.name = std::move(name);
    c.line = std::move(line);
    c.direction = LineDirection::Output;
    c.safe_level = safe_level;
    c.active_low = active_low;
    return c;
}

// The board of the appliance: chip 0 with named lines, a second chip addressed by offset.
std::vector<SimChip> board()
{
    return {
        {"gpiochip0", "9061000.pl061",
            {"ESTOP", "HOME_X", "LIMIT_X", "BUTTON", "PROJ_EN", "STROBE", "LED", "DRIVE_EN"}},
        {"gpiochip1", "expander", std::vector<std::string>(16)},
    };
}

GpioOptions appliance()
{
    GpioOptions o;
    o.chip = "gpiochip0";
    o.lines = {
        input("estop", "ESTOP", true),
        input("home_x", "HOME_X", false, 2 * kMs),
        input("button", "BUTTON", true, 5 * kMs),
        output("projector_enable", "PROJ_EN", false),
        output("drive_enable", "DRIVE_EN", false, true),
        output("led", "3", false),
    };
    o.lines.back().chip = "gpiochip1"; // the LED by chip and offset
    return o;
}

struct Written {
    std::string name;
    bool physical;
};

} // namespace

TEST_CASE("sim gpio: lines by name and by chip and offset; outputs start at their safe level")
{
    std::vector<Written> pins;
    SimGpioOptions sim;
    sim.chips = board();
    sim.on_output = [&](const std::string& name, bool level, int64_t) { pins.push_back({name, level}); };
    std::unique_ptr<SimGpioLines> gpio;
    std::string why;
    REQUIRE_MESSAGE(open_sim_gpio(appliance(), sim, gpio, &why) == 0, why);
    CHECK(gpio->state() == GpioState::Configured);
    CHECK(gpio->line_count() == 6);
    CHECK(gpio->find("led") == 5);
    CHECK(gpio->find("nope") == -ENOENT);

    // drive_enable is active-low with a safe level of "disabled": its pin idles high.
    const int drive = gpio->find("drive_enable");
    CHECK(gpio->physical_level(drive) == true);
    CHECK(gpio->physical_level(gpio->find("projector_enable")) == false);

    SUBCASE("set and read back, active-low inverted at the pin")
    {
        CHECK(gpio->set(drive, true) == 0);
        CHECK(gpio->physical_level(drive) == false);
        bool active = false;
        CHECK(gpio->get(drive, active) == 0);
        CHECK(active);
        CHECK(gpio->set(gpio->find("led"), true) == 0);
        CHECK(gpio->physical_level(gpio->find("led")) == true);
        CHECK(gpio->counters().writes == 2);
    }
    SUBCASE("outputs return to their safe level on close and on destruction")
    {
        REQUIRE(gpio->set(drive, true) == 0);
        REQUIRE(gpio->set(gpio->find("projector_enable"), true) == 0);
        pins.clear();
        gpio.reset();
        // Everything written after the lines went away is the safe state.
        bool saw_drive = false;
        bool saw_projector = false;
        for (const Written& w : pins) {
            if (w.name == "drive_enable") {
                CHECK(w.physical == true); // inactive, active-low
                saw_drive = true;
            }
            if (w.name == "projector_enable") {
                CHECK(w.physical == false);
                saw_projector = true;
            }
        }
        CHECK(saw_drive);
        CHECK(saw_projector);
    }
    SUBCASE("state checks")
    {
        CHECK(gpio->set(gpio->find("estop"), true) == -EPERM);
        CHECK(gpio->last_error().find("estop") != std::string::npos);
        CHECK(gpio->set(99, true) == -EINVAL);
        GpioEvent ev;
        CHECK(gpio->wait(ev, -1) == -EINVAL);
        gpio->close();
        CHECK(gpio->state() == GpioState::Closed);
        CHECK(gpio->set(drive, true) == -EBADFD);
        CHECK(gpio->wait(ev, 0) == -EBADFD);
        CHECK(gpio->fd() == -1);
        gpio->close(); // idempotent
    }
    SUBCASE("a failing write is counted and reported")
    {
        gpio->fail_writes(true);
        CHECK(gpio->set(drive, true) == -EIO);
        CHECK(gpio->counters().errors == 1);
        CHECK(gpio->counters().writes == 0);
    }
}

TEST_CASE("sim gpio: bad configurations give errors that name what is wrong")
{
    struct Case {
        const char* name;
        GpioOptions options;
        int err;
        const char* mentions;
    };
    auto with = [](std::vector<LineConfig> lines, std::string chip = "gpiochip0") {
        GpioOptions o;
        o.chip = std::move(chip);
        o.lines = std::move(lines);
        return o;
    };
    LineConfig on_bad_chip = input("estop", "0");
    on_bad_chip.chip = "gpiochip7";
    const std::vector<Case> cases = {
        {"unknown line name", with({input("estop", "E_STOP")}), -ENOENT, "E_STOP"},
        {"unknown chip", with({input("estop", "ESTOP")}, "gpiochip9"), -ENODEV, "gpiochip9"},
        {"unknown chip of one line", with({on_bad_chip}), -ENODEV, "gpiochip7"},
        {"offset out of range", with({input("estop", "8")}), -EINVAL, "out of range"},
        {"a pin requested twice", with({input("estop", "ESTOP"), input("other", "0")}), -EBUSY, "twice"},
        {"empty name", with({input("", "ESTOP")}), -EINVAL, "name is empty"},
        {"a name used twice", with({input("estop", "ESTOP"), input("estop", "HOME_X")}), -EINVAL, "twice"},
        {"no line spec", with({input("estop", "")}), -EINVAL, "no kernel line"},
        {"negative debounce", with({input("estop", "ESTOP", false, -1)}), -EINVAL, "debounce"},
    };
    for (const Case& c : cases) {
        SUBCASE(c.name)
        {
            SimGpioOptions sim;
            sim.chips = board();
            std::unique_ptr<SimGpioLines> gpio;
            std::string why;
            CHECK(open_sim_gpio(c.options, sim, gpio, &why) == c.err);
            CHECK_MESSAGE(why.find(c.mentions) != std::string::npos, why);
            CHECK(gpio == nullptr);
        }
    }
}

TEST_CASE("sim gpio: scripted edges give debounced, timestamped events")
{
    SimGpioOptions sim;
    sim.chips = board();
    std::unique_ptr<SimGpioLines> gpio;
    std::string why;
    REQUIRE_MESSAGE(open_sim_gpio(appliance(), sim, gpio, &why) == 0, why);
    const int estop = gpio->find("estop");
    const int home = gpio->find("home_x");
    const int button = gpio->find("button");
    bool active = true;
    REQUIRE(gpio->get(estop, active) == 0);
    CHECK_FALSE(active); // idle: pulled high, active-low

    REQUIRE(gpio->script({
                // e-stop pressed (active-low: pin goes low) at 10 ms, no debounce
                {10 * kMs, "estop", false},
                // home switch closes with bounces: 20 ms, 20.3 ms, 20.5 ms; stable from 20.5 ms
                {20 * kMs, "home_x", true},
                {20 * kMs + 300'000, "home_x", false},
                {20 * kMs + 500'000, "home_x", true},
                // button glitch of 1 ms, shorter than its 5 ms debounce
                {40 * kMs, "button", false},
                {41 * kMs, "button", true},
                // e-stop released
                {60 * kMs, "estop", true},
            }) == 0);

    struct Expected {
        int line;
        bool active;
        int64_t t_ns;
    };
    const std::vector<Expected> expected = {
        {estop, true, 10 * kMs},
        {home, true, 20 * kMs + 500'000},
        {estop, false, 60 * kMs},
    };
    for (const Expected& e : expected) {
        GpioEvent ev;
        REQUIRE(gpio->wait(ev, 100) == 0);
        CHECK(ev.line == e.line);
        CHECK(ev.active == e.active);
        CHECK(ev.t_ns == e.t_ns);
    }
    GpioEvent ev;
    CHECK(gpio->wait(ev, 100) == -EAGAIN);
    CHECK(gpio->now_ns() >= 160 * kMs);
    REQUIRE(gpio->get(home, active) == 0);
    CHECK(active);
    REQUIRE(gpio->get(button, active) == 0);
    CHECK_FALSE(active);

    const GpioCounters counters = gpio->counters();
    CHECK(counters.edges == 7);
    CHECK(counters.events == 3);
    CHECK(counters.bounces == 4); // two on home_x, the button's two
    CHECK(counters.overruns == 0);

    SUBCASE("unknown script lines are refused")
    {
        CHECK(gpio->script({{0, "nope", true}}) == -ENOENT);
        CHECK(gpio->script({{0, "led", true}}) == -ENOENT); // an output
    }
}

TEST_CASE("sim gpio: edge filter, lost edges and queue overruns are counted")
{
    GpioOptions options;
    LineConfig limit = input("limit_x", "LIMIT_X");
    limit.edges = LineEdges::Rising;
    options.lines = {limit, input("estop", "ESTOP")};
    SimGpioOptions sim;
    sim.chips = board();
    std::unique_ptr<SimGpioLines> gpio;
    std::string why;
    REQUIRE_MESSAGE(open_sim_gpio(options, sim, gpio, &why) == 0, why);

    SUBCASE("only rising edges of the limit switch are delivered")
    {
        REQUIRE(
            gpio->script({{1 * kMs, "limit_x", true}, {2 * kMs, "limit_x", false}, {3 * kMs, "limit_x", true}}) == 0);
        GpioEvent a;
        GpioEvent b;
        GpioEvent c;
        REQUIRE(gpio->wait(a, 10) == 0);
        REQUIRE(gpio->wait(b, 10) == 0);
        CHECK(gpio->wait(c, 10) == -EAGAIN);
        CHECK(a.t_ns == 1 * kMs);
        CHECK(b.t_ns == 3 * kMs);
        CHECK(gpio->counters().filtered == 1);
    }
    SUBCASE("two edges to the same level mean one was lost")
    {
        REQUIRE(gpio->script({{1 * kMs, "estop", true}, {2 * kMs, "estop", true}}) == 0);
        GpioEvent ev;
        REQUIRE(gpio->wait(ev, 10) == 0);
        CHECK(gpio->wait(ev, 10) == -EAGAIN);
        CHECK(gpio->counters().overruns == 1);
    }
    SUBCASE("a queue that overflows keeps the newest events")
    {
        std::vector<SimInput> burst;
        constexpr int kEdges = 300;
        for (int i = 0; i < kEdges; ++i) {
            burst.push_back({1 * kMs, "estop", i % 2 == 0}); // all at once, faster than anyone reads
        }
        REQUIRE(gpio->script(burst) == 0);
        GpioEvent ev;
        REQUIRE(gpio->wait(ev, 10) == 0);
        int delivered = 1;
        while (gpio->wait(ev, 0) == 0) {
            ++delivered;
        }
        CHECK(ev.active == false); // the last edge, to low, is the newest event
        const GpioCounters counters = gpio->counters();
        CHECK(counters.edges == kEdges);
        CHECK(delivered + counters.overruns == kEdges);
        CHECK(counters.overruns > 0);
    }
}

TEST_CASE("sim gpio: the default board names its lines after the configuration")
{
    GpioOptions options;
    options.lines = {input("estop", "ESTOP", true), output("strobe", "5", false), input("home", "HOME"),
        output("led", "LED", false), input("button", "0")};
    options.lines[3].chip = "gpiochip1"; // a line on another chip
    options.lines[4].chip = "gpiochip1";
    std::unique_ptr<SimGpioLines> gpio;
    std::string why;
    REQUIRE_MESSAGE(open_sim_gpio(options, {}, gpio, &why) == 0, why);
    CHECK(gpio->set(gpio->find("strobe"), true) == 0);
    REQUIRE(gpio->script({{1 * kMs, "home", true}}) == 0);
    GpioEvent ev;
    REQUIRE(gpio->wait(ev, 10) == 0);
    CHECK(ev.line == gpio->find("home"));
    CHECK(gpio->set(gpio->find("led"), true) == 0);
}

TEST_CASE("sim gpio in real time: an edge injected from another thread wakes the poll-able fd")
{
    GpioOptions options;
    options.lines = {input("estop", "ESTOP", true)};
    SimGpioOptions sim;
    sim.real_time = true;
    std::unique_ptr<SimGpioLines> gpio;
    std::string why;
    REQUIRE_MESSAGE(open_sim_gpio(options, sim, gpio, &why) == 0, why);
    GpioEvent ev;
    CHECK(gpio->wait(ev, 5) == -EAGAIN);

    const int64_t before = gpio->now_ns();
    std::thread presser([&] { CHECK(gpio->inject("estop", false) == 0); });
    pollfd pfd {gpio->fd(), POLLIN, 0};
    REQUIRE(poll(&pfd, 1, 2000) == 1);
    presser.join();
    REQUIRE(gpio->wait(ev, 0) == 0);
    CHECK(ev.active);
    CHECK(ev.t_ns >= before);
    CHECK(gpio->wait(ev, 0) == -EAGAIN);
}

TEST_CASE("open_gpio_lines picks the backend by name")
{
    GpioOptions options;
    options.lines = {input("estop", "ESTOP", true)};
    std::unique_ptr<GpioLines> gpio;
    std::string why;
    REQUIRE_MESSAGE(open_gpio_lines("sim", options, gpio, &why) == 0, why);
    CHECK(gpio->find("estop") == 0);
    gpio.reset();
    CHECK(open_gpio_lines("sysfs", options, gpio, &why) == -EINVAL);
    CHECK(why.find("sysfs") != std::string::npos);
    options.chip = "ocellus-no-such-chip";
#ifdef OCELLUS_HAVE_GPIOD
    CHECK(open_gpio_lines("libgpiod", options, gpio, &why) == -ENODEV);
#else
    CHECK(open_gpio_lines("libgpiod", options, gpio, &why) == -ENOTSUP);
#endif
    CHECK(gpio == nullptr);
}

#ifdef OCELLUS_HAVE_GPIOD
TEST_CASE("libgpiod backend: a chip that does not exist is a clear error")
{
    GpioOptions options;
    options.chip = "ocellus-no-such-chip";
    options.lines = {input("estop", "ESTOP")};
    std::unique_ptr<GpioLines> gpio;
    std::string why;
    CHECK(open_gpiod_lines(options, gpio, &why) == -ENODEV);
    CHECK_MESSAGE(why.find("ocellus-no-such-chip") != std::string::npos, why);
    CHECK_MESSAGE(why.find("estop") != std::string::npos, why);
    CHECK(gpio == nullptr);

    options.lines[0].name = "";
    CHECK(open_gpiod_lines(options, gpio, &why) == -EINVAL);
    CHECK_MESSAGE(why.find("name is empty") != std::string::npos, why);
}
#endif
