#pragma once
// The head most closed-loop tests drive: neck pan, neck tilt and the two eye pans of the ISR head
// (drive homing, no home switches), the other joints off, and the PID gains of the head mode.
#include "actuators/head_drives.h"
#include "head/head_model.h"

#include <string>

namespace head_rig {

inline constexpr const char* kFourJoints = "neck_swing:off; left_tilt:off; right_tilt:off; baseline:off; "
                                           "left_oca:off; right_oca:off; left_zoom:off; left_focus:off; "
                                           "left_iris:off; right_zoom:off; right_focus:off; right_iris:off";

// `extra` (a head.joints table) goes over the four joints. False with the parser's reason.
inline bool four_joint_options(ocellus::HeadDrivesOptions* o, std::string* why, const char* extra = "")
{
    using namespace ocellus::head;
    *o = ocellus::HeadDrivesOptions {};
    o->motion.model = isr_head_model();
    if (!parse_joints(kFourJoints, &o->motion.model, why) ||
        (extra[0] != '\0' && !parse_joints(extra, &o->motion.model, why))) {
        return false;
    }
    o->motion.pid.kp = 40;
    o->motion.pid.ki = 2;
    o->motion.pid.integral_limit = 0.02;
    return true;
}

} // namespace head_rig
