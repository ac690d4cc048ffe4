// Gaze control on an idealised head: saccade to a far target, then smooth pursuit of a target moving at
// constant angular rate, with and without the latency compensation; vergence from disparity.
#include "head/gaze.h"

#include <doctest/doctest.h>

#include <cmath>
#include <deque>

using namespace ocellus::head;

namespace {

struct Result {
    double rms_error_rad = 0.0; // pan error over the last second
    uint64_t saccades = 0;
};

// Frames at 30 Hz; each is processed latency_s after capture; the pan axis follows velocity commands
// exactly and a saccade is a 100 ms constant-velocity move.
Result simulate(bool compensate, double rate_radps, double start_rad, double latency_s)
{
    GazeParams p;
    p.compensate_latency = compensate;
    p.command_latency_s = 0.0;
    GazeController gc;
    std::string why;
    REQUIRE_MESSAGE(gc.configure(p, &why), why);
    const double dt = 0.001;
    const int frame_ms = 33;
    const int latency_ms = static_cast<int>(std::lround(latency_s * 1000));
    double pan = 0.0, pan_velocity = 0.0;
    int saccade_left_ms = 0;
    std::deque<GazeObservation> pending;
    double sum2 = 0;
    int n = 0;
    const int total_ms = 4000;
    for (int ms = 0; ms < total_ms; ++ms) {
        const double t = ms * dt;
        const double target = start_rad + rate_radps * t;
        if (ms % frame_ms == 0) {
            GazeObservation o;
            o.t_capture_ns = static_cast<int64_t>(ms) * 1'000'000;
            o.target_valid = true;
            o.u_px = p.cx_px - p.fx_px * std::tan(target - pan); // pan turns left, the image moves right
            o.v_px = p.cy_px;
            o.pan_rad = pan;
            pending.push_back(o);
        }
        if (!pending.empty() && ms - pending.front().t_capture_ns / 1'000'000 >= latency_ms) {
            const GazeCommand c = gc.update(pending.front(), static_cast<int64_t>(ms) * 1'000'000, pan, 0.0);
            pending.pop_front();
            if (c.kind == GazeCommand::Kind::Saccade) {
                saccade_left_ms = 100;
                pan_velocity = (c.pan - pan) / 0.1;
            } else if (c.kind == GazeCommand::Kind::Pursuit && saccade_left_ms == 0) {
                pan_velocity = c.pan;
            }
        }
        if (saccade_left_ms > 0 && --saccade_left_ms == 0) {
            pan_velocity = gc.pan_rate();
        }
        pan += pan_velocity * dt;
        if (ms >= total_ms - 1000) {
            sum2 += (target - pan) * (target - pan);
            ++n;
        }
    }
    return {std::sqrt(sum2 / n), gc.counters().saccades};
}

} // namespace

TEST_CASE("a far target starts with a saccade, then pursuit tracks it")
{
    const Result with = simulate(true, 0.5, 0.4, 0.05);
    const Result without = simulate(false, 0.5, 0.4, 0.05);
    MESSAGE("pursuit at 0.5 rad/s, 50 ms latency: rms error " << with.rms_error_rad << " rad compensated, "
                                                              << without.rms_error_rad << " rad not");
    CHECK(with.saccades >= 1);
    CHECK(with.rms_error_rad < 0.002);
    CHECK(without.rms_error_rad > 2 * with.rms_error_rad);
}

TEST_CASE("a slow small offset is pursued without a saccade")
{
    const Result r = simulate(true, 0.05, 0.02, 0.03);
    CHECK(r.saccades == 0);
    CHECK(r.rms_error_rad < 0.001);
}

TEST_CASE("vergence turns the eyes towards each other for a positive disparity")
{
    GazeController gc;
    std::string why;
    REQUIRE(gc.configure({}, &why));
    GazeObservation o;
    o.target_valid = true;
    o.u_px = 320;
    o.v_px = 240;
    o.disparity_px = 20;
    const GazeCommand c = gc.update(o, 0, 0, 0);
    REQUIRE(c.vergence);
    CHECK(c.left_pan_velocity < 0); // left eye turns right
    CHECK(c.right_pan_velocity > 0);
    CHECK(c.right_pan_velocity == doctest::Approx(0.5 * 3.0 * std::atan(20.0 / 500.0)));
    o.disparity_px = NAN;
    CHECK_FALSE(gc.update(o, 1, 0, 0).vergence);
}

TEST_CASE("a lost target holds after lost_frames frames; bad parameters are refused")
{
    GazeParams p;
    p.lost_frames = 3;
    GazeController gc;
    std::string why;
    REQUIRE(gc.configure(p, &why));
    GazeObservation o;
    o.target_valid = false;
    CHECK(gc.update(o, 0, 0, 0).kind == GazeCommand::Kind::None);
    CHECK(gc.update(o, 1, 0, 0).kind == GazeCommand::Kind::None);
    CHECK(gc.update(o, 2, 0, 0).kind == GazeCommand::Kind::Hold);
    CHECK(gc.counters().lost == 3);
    p.fx_px = 0;
    CHECK_FALSE(gc.configure(p, &why));
    CHECK(why.find("focal") != std::string::npos);
}
