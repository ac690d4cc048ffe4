#pragma once
// A head on simulated CiA 402 drives over the virtual CAN bus, stepped in simulated time (1 ms per
// step): neck pan, neck tilt and the two eye pans of the ISR head, other joints off.
#include "actuators/head_drives.h"
#include "head/head_model.h"

#include <doctest/doctest.h>

#include <functional>
#include <string>

namespace head_rig {

using namespace ocellus;
using namespace ocellus::head;

inline constexpr const char* kFourJoints = "neck_swing:off; left_tilt:off; right_tilt:off; baseline:off; "
                                           "left_oca:off; right_oca:off; left_zoom:off; left_focus:off; "
                                           "left_iris:off; right_zoom:off; right_focus:off; right_iris:off";

inline HeadDrivesOptions four_joints(const char* extra = "")
{
    HeadDrivesOptions o;
    o.motion.model = isr_head_model();
    std::string why;
    REQUIRE_MESSAGE(parse_joints(kFourJoints, &o.motion.model, &why), why);
    if (extra[0] != '\0') {
        REQUIRE_MESSAGE(parse_joints(extra, &o.motion.model, &why), why);
    }
    o.motion.pid.kp = 40;
    o.motion.pid.ki = 2;
    o.motion.pid.integral_limit = 0.02;
    return o;
}

struct Rig {
    HeadDrives head;
    int64_t t_ns = 1'000'000'000;
    static constexpr int64_t kStepNs = 1'000'000;

    explicit Rig(const HeadDrivesOptions& o)
    {
        std::string why;
        REQUIRE_MESSAGE(head.configure(o, t_ns, &why), why);
    }
    void step()
    {
        t_ns += kStepNs;
        head.step(t_ns);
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
    void run(int ms)
    {
        for (int i = 0; i < ms; ++i) {
            step();
        }
    }
    double seconds() const { return static_cast<double>(t_ns) * 1e-9; }
};

} // namespace head_rig
