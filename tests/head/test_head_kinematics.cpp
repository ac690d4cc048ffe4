// Head model and kinematics: the ISR joint table, the config string parser, forward kinematics against
// hand-computed poses (including the offset tilt axis of section 2.1) and fixation by the inverse.
#include "head/head_model.h"
#include "head/kinematics.h"

#include <doctest/doctest.h>

#include <cmath>
#include <numbers>

using namespace ocellus::head;

namespace {
constexpr double kDeg = std::numbers::pi / 180.0;

JointVector zeros()
{
    JointVector q {};
    return q;
}

void check_vec(const Eigen::Vector3d& a, const Eigen::Vector3d& b, double tol = 1e-12)
{
    INFO("got " << a.transpose() << " want " << b.transpose());
    CHECK((a - b).norm() < tol);
}
} // namespace

TEST_CASE("the ISR head model is valid and follows table 2")
{
    const HeadModel m = isr_head_model();
    std::string why;
    REQUIRE_MESSAGE(m.valid(&why), why);
    CHECK(m.joint(Axis::NeckPan).max == doctest::Approx(110 * kDeg));
    CHECK(m.joint(Axis::NeckSwing).min == doctest::Approx(-27.5 * kDeg));
    CHECK(m.joint(Axis::LeftTilt).max_velocity == doctest::Approx(330 * kDeg));
    CHECK(m.joint(Axis::Baseline).min == doctest::Approx(0.137));
    CHECK(m.joint(Axis::Baseline).max == doctest::Approx(0.287));
    CHECK(m.joint(Axis::NeckPan).counts_per_unit == doctest::Approx(1.0 / (0.0036 * kDeg)));
    CHECK(m.geometry.tilt_forward_m == 0.08);
    CHECK(m.geometry.tilt_up_m == 0.14);
}

TEST_CASE("parse_joints overrides joints and names what is wrong")
{
    struct Case {
        const char* text;
        bool ok;
        const char* why_has;
    };
    const Case cases[] = {
        {"neck_pan:-90,90,180,1000,277.78,21", true, ""},
        {"neck_pan:-90,90,180,1000,277.78,21,pan_home,-85", true, ""},
        {"baseline:off; left_oca:off", true, ""},
        {"neck_pan:-90,90,180", false, "5 to 8"},
        {"neck_yaw:-90,90,180,1000,277.78", false, "unknown joint \"neck_yaw\""},
        {"neck_pan:90,-90,180,1000,277.78", false, "min < max"},
        {"neck_pan:-90,90,x,1000,277.78", false, "vmax is not a number"},
        {"neck_pan:-90,90,180,1000,277.78,2", false, "node 2 is used twice"},
        {"neck_pan:-90,90,180,1000,277.78,200", false, "1..127"},
        {"neck_pan:-90,90,180,1000,277.78,21,l,95", false, "home position"},
        {"neck_tilt:off", false, "neck_tilt"},
        {"neck_pan -90,90", false, "expected name:"},
    };
    for (const Case& c : cases) {
        CAPTURE(c.text);
        HeadModel m = isr_head_model();
        const HeadModel before = m;
        std::string why;
        CHECK(parse_joints(c.text, &m, &why) == c.ok);
        if (!c.ok) {
            CHECK_MESSAGE(why.find(c.why_has) != std::string::npos, why);
            CHECK(m.joint(Axis::NeckPan).max == before.joint(Axis::NeckPan).max);
        }
    }
    HeadModel m = isr_head_model();
    std::string why;
    REQUIRE(parse_joints("neck_pan:-90,90,180,1000,277.78,21,pan_home,-85", &m, &why));
    CHECK(m.joint(Axis::NeckPan).max == doctest::Approx(90 * kDeg));
    CHECK(m.joint(Axis::NeckPan).max_velocity == doctest::Approx(180 * kDeg));
    CHECK(m.joint(Axis::NeckPan).counts_per_unit == doctest::Approx(277.78 / kDeg));
    CHECK(m.joint(Axis::NeckPan).node == 21);
    CHECK(m.joint(Axis::NeckPan).home_line == "pan_home");
    CHECK(m.joint(Axis::NeckPan).home_position == doctest::Approx(-85 * kDeg));
    REQUIRE(parse_joints("baseline:off", &m, &why));
    CHECK_FALSE(m.joint(Axis::Baseline).present);
}

TEST_CASE("forward kinematics matches hand-computed poses")
{
    HeadGeometry g; // tilt axis 8 cm ahead, 14 cm above; baseline 137 mm
    const double h = 0.137 / 2;
    const Eigen::Vector3d fwd(1, 0, 0), left(0, 1, 0), up(0, 0, 1);

    SUBCASE("zero pose: cameras look forward from the eye centres")
    {
        const HeadPoses p = forward_kinematics(g, zeros());
        check_vec(p.left.t_base_cam_m, {0.08, h, 0.14});
        check_vec(p.right.t_base_cam_m, {0.08, -h, 0.14});
        check_vec(p.left.R_base_from_cam.col(2), fwd); // optical axis
        check_vec(p.left.R_base_from_cam.col(0), -left); // image x to the right
        check_vec(p.left.R_base_from_cam.col(1), -up); // image y down
    }
    SUBCASE("neck pan 90 deg swings the offset tilt axis round")
    {
        JointVector q = zeros();
        q[index(Axis::NeckPan)] = 90 * kDeg;
        const HeadPoses p = forward_kinematics(g, q);
        check_vec(p.left.t_base_cam_m, {-h, 0.08, 0.14});
        check_vec(p.right.t_base_cam_m, {h, 0.08, 0.14});
        check_vec(p.left.R_base_from_cam.col(2), left);
    }
    SUBCASE("neck swing 90 deg (about the forward axis)")
    {
        JointVector q = zeros();
        q[index(Axis::NeckSwing)] = 90 * kDeg;
        const HeadPoses p = forward_kinematics(g, q);
        check_vec(p.left.t_base_cam_m, {0.08, -0.14, h});
        check_vec(p.right.t_base_cam_m, {0.08, -0.14, -h});
        check_vec(p.left.R_base_from_cam.col(2), fwd);
    }
    SUBCASE("neck tilt 90 deg up with eyes ahead of and above the tilt axis")
    {
        HeadGeometry g2 = g;
        g2.eye_forward_m = 0.05;
        g2.eye_up_m = 0.02;
        JointVector q = zeros();
        q[index(Axis::NeckTilt)] = 90 * kDeg;
        const HeadPoses p = forward_kinematics(g2, q);
        check_vec(p.left.t_base_cam_m, {0.08 - 0.02, h, 0.14 + 0.05});
        check_vec(p.left.R_base_from_cam.col(2), up);
    }
    SUBCASE("eye pan 30 deg with the centre of projection 10 mm ahead (OCA)")
    {
        JointVector q = zeros();
        q[index(Axis::LeftPan)] = 30 * kDeg;
        q[index(Axis::LeftOca)] = 0.01;
        q[index(Axis::Baseline)] = 0.2;
        const HeadPoses p = forward_kinematics(g, q);
        const double c = std::cos(30 * kDeg), s = std::sin(30 * kDeg);
        check_vec(p.left.t_base_cam_m, {0.08 + 0.01 * c, 0.1 + 0.01 * s, 0.14});
        check_vec(p.left.R_base_from_cam.col(2), {c, s, 0});
        check_vec(p.right.t_base_cam_m, {0.08, -0.1, 0.14});
    }
    SUBCASE("eye tilt 20 deg up")
    {
        JointVector q = zeros();
        q[index(Axis::RightTilt)] = 20 * kDeg;
        const HeadPoses p = forward_kinematics(g, q);
        check_vec(p.right.R_base_from_cam.col(2), {std::cos(20 * kDeg), 0, std::sin(20 * kDeg)});
    }
}

TEST_CASE("fixate puts the point on both optical axes")
{
    HeadGeometry g;
    SUBCASE("a point straight ahead of the eyes: hand-computed vergence")
    {
        JointVector q;
        std::string why;
        REQUIRE_MESSAGE(fixate(g, zeros(), {1.08, 0.0, 0.14}, &q, &why), why);
        CHECK(q[index(Axis::NeckPan)] == doctest::Approx(0).epsilon(1e-12));
        CHECK(q[index(Axis::NeckTilt)] == doctest::Approx(0).epsilon(1e-12));
        CHECK(q[index(Axis::LeftPan)] == doctest::Approx(std::atan2(-0.0685, 1.0)));
        CHECK(q[index(Axis::RightPan)] == doctest::Approx(std::atan2(0.0685, 1.0)));
    }
    struct Case {
        double swing_deg, oca_m, eye_up_m;
        Eigen::Vector3d p;
    };
    const Case cases[] = {
        {0, 0, 0, {2.0, 0.5, 0.6}},
        {0, 0.012, 0.03, {0.6, -0.3, -0.2}},
        {10, 0, 0, {1.5, 0.2, 0.4}},
        {-20, 0.01, 0.02, {3.0, -1.0, 1.0}},
    };
    for (const Case& c : cases) {
        CAPTURE(c.swing_deg);
        CAPTURE(c.p.transpose());
        HeadGeometry g2 = g;
        g2.eye_up_m = c.eye_up_m;
        JointVector q0 = zeros();
        q0[index(Axis::NeckSwing)] = c.swing_deg * kDeg;
        q0[index(Axis::LeftOca)] = q0[index(Axis::RightOca)] = c.oca_m;
        JointVector q;
        std::string why;
        REQUIRE_MESSAGE(fixate(g2, q0, c.p, &q, &why), why);
        CHECK(q[index(Axis::NeckSwing)] == q0[index(Axis::NeckSwing)]);
        const HeadPoses h = forward_kinematics(g2, q);
        for (const CameraPose* cam : {&h.left, &h.right}) {
            const Eigen::Vector3d pc = to_camera(*cam, c.p);
            CHECK(pc.z() > 0);
            CHECK(std::abs(pc.x() / pc.z()) < 1e-8);
            CHECK(std::abs(pc.y() / pc.z()) < 1e-8);
        }
    }
    SUBCASE("points behind the head or on the tilt axis are refused")
    {
        JointVector q;
        std::string why;
        CHECK_FALSE(fixate(g, zeros(), {0.08, 0.0, 0.14}, &q, &why));
        CHECK(why.find("too close") != std::string::npos);
        CHECK_FALSE(fixate(g, zeros(), {NAN, 0.0, 0.0}, &q, &why));
    }
}
