#pragma once
// A head on simulated CiA 402 drives over the virtual CAN bus, stepped in simulated time (1 ms per
// step): the four joints of four_joints.h.
#include "actuators/head_drives.h"
#include "four_joints.h"
#include "head/head_model.h"

#include <doctest/doctest.h>

#include <functional>
#include <string>

namespace head_rig {

using namespace ocellus;
using namespace ocellus::head;

inline HeadDrivesOptions four_joints(const char* extra = "")
{
    HeadDrivesOptions o;
    std::string why;
    REQUIRE_MESSAGE(four_joint_options(&o, &why, extra), why);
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
