#pragma once
// The joint model of a multi-degree-of-freedom active vision head, after table 2 and section 2.1 of
// Batista, Dias, Araujo, Almeida, "The ISR Multi-Degrees-of-Freedom Active Vision Robot Head": a neck
// with pan, tilt and swing (lateral tilt), two eyes with independent pan (vergence) and tilt, the
// baseline, an optical-centre adjustment (OCA) along each lens's optical axis, and motorised zoom, focus
// and iris per lens. Each joint carries its range, maximum velocity and acceleration, encoder counts per
// unit, its CANopen node id and its home switch (a GPIO line name, or empty for the drive's own CiA 402
// homing mode). Units: rad for rotary joints, m for linear ones, and a normalised 0..1 motor position
// for the lens joints. isr_head_model() is the paper's head (table 2; the accelerations, which the table
// does not give, are chosen so that a full-range move takes well under a second). parse_joints() reads
// overrides from one config string. Limits: no cyclotorsion joint (the paper's was still being built).
//
// Error convention (algorithms room): valid(std::string* why) and parse functions that return false
// with a reason; nothing throws or exits.

#include <array>
#include <cstddef>
#include <cstdint>
#include <string>
#include <string_view>

namespace ocellus::head {

enum class Axis : uint8_t {
    NeckPan,
    NeckTilt,
    NeckSwing,
    LeftPan,
    LeftTilt,
    RightPan,
    RightTilt,
    Baseline,
    LeftOca,
    RightOca,
    LeftZoom,
    LeftFocus,
    LeftIris,
    RightZoom,
    RightFocus,
    RightIris,
};
inline constexpr std::size_t kAxisCount = 16;
inline constexpr std::size_t index(Axis a)
{
    return static_cast<std::size_t>(a);
}

enum class AxisKind : uint8_t { Rotary, Linear, Lens };

const char* to_string(Axis axis); // "neck_pan", "left_pan", ...
bool parse_axis(std::string_view name, Axis* out);
AxisKind kind(Axis axis);

struct JointSpec {
    bool present = false; // the head has this joint (and a drive for it)
    double min = 0.0; // units (rad, m, or 0..1 for lens joints)
    double max = 0.0;
    double max_velocity = 0.0; // units/s
    double max_acceleration = 0.0; // units/s^2
    double counts_per_unit = 1.0; // encoder counts per rad, per m or per full lens range
    int node = 0; // CANopen node id 1..127
    std::string home_line; // GPIO line of the home switch; "" = the drive's CiA 402 homing mode
    double home_position = 0.0; // the joint's position at the home switch, units
    int home_direction = -1; // -1 or +1: the direction in which the home switch is searched
    bool velocity_commanded = true; // host PID over profile velocity; false: profile position set-points
    bool valid(std::string* why) const;
};

// The non-intersecting axes of section 2.1: the neck pan and swing axes cross at the base origin; the
// neck tilt axis lies tilt_forward_m ahead of and tilt_up_m above that point; the eye rotation centres
// sit at +-baseline/2 to the side of a point eye_forward_m ahead of and eye_up_m above the tilt axis.
struct HeadGeometry {
    double tilt_forward_m = 0.08;
    double tilt_up_m = 0.14;
    double eye_forward_m = 0.0;
    double eye_up_m = 0.0;
    double default_baseline_m = 0.137; // used when the head has no baseline joint
    // The left_oca and right_oca positions at which each camera's centre of projection is on its eye's
    // rotation centre (the optical-centre adjustment measures them); it sits (q - these) ahead of it.
    double left_oca_centred_m = 0.0;
    double right_oca_centred_m = 0.0;
    // left_oca_centred_m for Axis::LeftOca, right_oca_centred_m for Axis::RightOca, NaN for any other.
    double oca_centred_m(Axis oca) const;
    bool valid(std::string* why) const;
};

struct HeadModel {
    std::array<JointSpec, kAxisCount> joints {};
    HeadGeometry geometry;
    const JointSpec& joint(Axis a) const { return joints[index(a)]; }
    JointSpec& joint(Axis a) { return joints[index(a)]; }
    bool valid(std::string* why) const; // every present joint valid, node ids distinct
};

// The ISR head of table 2 (nodes 1..16 in Axis order, CiA 402 homing on every joint).
HeadModel isr_head_model();

// Overrides joints of *model from text "name:min,max,vmax,amax,counts[,node[,home_line[,home_pos]]]; ..."
// with angles in degrees (and deg/s, deg/s^2, counts per degree), lengths in millimetres and lens joints
// in 0..1 (counts per full range). A listed joint becomes present. "name:off" removes a joint. On error
// returns false with the entry and field at fault in *why; *model is then unchanged.
bool parse_joints(std::string_view text, HeadModel* model, std::string* why);

} // namespace ocellus::head
