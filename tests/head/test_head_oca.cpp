// The optical-centre adjustment on the simulated head (`ocellus calibrate oca`, section 3.3): a camera
// on the left eye renders the synthetic scene of tests/calib/rotation_set.h from the pose the joints
// give, with the lens's true centre of projection on the rotation centre at a lens position the head
// does not know. The adjustment must find it, leave the lens there, and calibrate the eye there; the
// refusals name what is wrong.
#include "calib/calib_io.h"
#include "calib/rotation_set.h"
#include "camera/camera.h"
#include "head/calibrate_rotation.h"
#include "head/kinematics.h"
#include "modes/head.h"
#include "temp_folder.h"

#include <doctest/doctest.h>

#include <cerrno>
#include <cmath>
#include <vector>

using namespace ocellus;
using head::Axis;

namespace {

constexpr double kTrueCentredMm = 23.0; // the lens position with the centre of projection on the axis
constexpr int kWidth = 320;
constexpr int kHeight = 240;

// The camera on the left eye: renders from the joints the calibration last settled at.
class EyeCamera final : public Camera {
public:
    explicit EyeCamera(const head::HeadModel& model) : model_(model), pool_(2, kWidth, kHeight, PixelFormat::Grey8)
    {
        info_.name = "eye camera";
        info_.width = kWidth;
        info_.height = kHeight;
        info_.format = PixelFormat::Grey8;
        p_.width = kWidth;
        p_.height = kHeight;
        p_.K_true = {260.0, 258.0, 162.25, 118.25, -0.12};
    }
    bool configure(std::string* why) { return renderer_.configure(p_, why); }
    const calib::synth::SynthParams& params() const { return p_; }
    // The joints at the next capture.
    void set_joints(const head::JointVector& q) { q_ = q; }
    const CameraInfo& info() const override { return info_; }
    DeviceState state() const override { return DeviceState::Streaming; }
    int start() override { return 0; }
    int next(Capture& out, int /*timeout_ms*/) override
    {
        // The world frame of the scene is the eye's camera at rest (pan and tilt 0), its origin the
        // eye's rotation centre; the true centre of projection sits (oca - true centred) ahead of it.
        head::JointVector rest = q_;
        rest[head::index(Axis::LeftPan)] = 0;
        rest[head::index(Axis::LeftTilt)] = 0;
        head::HeadGeometry g = model_.geometry;
        g.left_oca_centred_m = q_[head::index(Axis::LeftOca)]; // the pose of the rotation centre itself
        const head::CameraPose at_rest = head::forward_kinematics(g, rest).left;
        const head::CameraPose now = head::forward_kinematics(g, q_).left;
        const Eigen::Matrix3d R = at_rest.R_base_from_cam.transpose() * now.R_base_from_cam;
        const double ahead_m = q_[head::index(Axis::LeftOca)] - kTrueCentredMm * 1e-3;
        const Eigen::Vector3d C = at_rest.R_base_from_cam.transpose() *
            (now.t_base_cam_m - at_rest.t_base_cam_m + now.R_base_from_cam.col(2) * ahead_m);
        cv::Mat image;
        renderer_.render(R, C, sequence_ + 1, &image);
        cv::Mat pixels;
        out.frames[0] = pool_.acquire(&pixels, sequence_, static_cast<int64_t>(sequence_) * 1'000'000);
        image.copyTo(pixels);
        out.cameras = 1;
        out.sequence = sequence_++;
        out.t_ns = out.frames[0].t_ns();
        return 0;
    }
    void stop() override { }
    CameraCounters counters() const override { return {}; }
    const std::string& last_error() const override { return error_; }
    uint64_t frames() const { return sequence_; }

private:
    head::HeadModel model_;
    calib::synth::SynthParams p_;
    calib::synth::ViewRenderer renderer_;
    FramePool pool_;
    CameraInfo info_;
    head::JointVector q_ {};
    uint64_t sequence_ = 0;
    std::string error_;
};

// The left eye and its lens only (homing the others costs time and tests nothing here); a lens fast
// enough for a short test (the paper's 1 mm/s would take minutes of head time).
Config oca_config()
{
    Config c;
    c.path = "oca.toml";
    c.general.mode = "head";
    c.camera.backend = "replay";
    c.head.joints = "neck_swing:off; right_pan:off; right_tilt:off; baseline:off; right_oca:off; left_zoom:off; "
                    "left_focus:off; left_iris:off; right_zoom:off; right_focus:off; right_iris:off; "
                    "left_oca:0,80,40,400,1000";
    c.head.calib_pan_deg = 10;
    c.head.calib_tilt_deg = 10;
    c.head.calib_pan_views = 3;
    c.head.calib_tilt_views = 3;
    c.head.left_oca_mm = 10; // where the lens is believed centred: 13 mm off
    return c;
}

head::HeadModel model_of(const Config& c)
{
    HeadDrivesOptions o;
    std::string why;
    REQUIRE_MESSAGE(head_drives_options(c, &o, &why), why);
    return o.motion.model;
}

double pct(double est, double truth)
{
    return 100.0 * std::abs(est - truth) / truth;
}

} // namespace

TEST_CASE("the optical-centre adjustment finds the lens position of a pure rotation and calibrates there")
{
    if (calib::synth::texture_dir().empty()) {
        MESSAGE("skipped: opencv-doc textures are not installed");
        return;
    }
    const Config config = oca_config();
    EyeCamera camera(model_of(config));
    std::string why;
    REQUIRE_MESSAGE(camera.configure(&why), why);
    test::TempFolder dir("ocellus_test_head_oca");
    RotationCalibrationRequest request;
    request.yaml_path = (dir.path / "left.yml").string();
    double last_lens_m = -1;
    request.before_capture = [&](const head::JointVector& q) {
        camera.set_joints(q);
        last_lens_m = q[head::index(Axis::LeftOca)];
    };

    // As configured, the rotation calibration sees the 13 mm offset and writes nothing.
    RotationCalibrationReport rot;
    REQUIRE_MESSAGE(calibrate_head_rotation(config, camera, request, &rot, &why), why);
    CHECK(rot.session.parallax.flag);
    CHECK_FALSE(rot.written);
    CHECK(std::abs(last_lens_m - 0.010) < 1e-5); // homing left the lens at head.left_oca_mm

    OcaCalibrationReport r;
    REQUIRE_MESSAGE(calibrate_head_oca(config, camera, request, &r, &why), why);
    for (const calib::OcaSample& m : r.search.samples) {
        MESSAGE("lens " << m.position_mm << " mm: score " << m.score_px2 << " +- " << m.score_se_px2 << " z " << m.z);
    }
    const calib::Intrinsics& k = r.at_result.session.calib.K;
    const calib::Intrinsics& t = camera.params().K_true;
    MESSAGE("lens centred at " << r.lens_mm << " mm (true " << kTrueCentredMm << ") after " << r.search.samples.size()
                               << " sweeps, head time " << r.at_result.settle_s << " s; at the result parallax z "
                               << r.at_result.session.parallax.z << ", fx " << pct(k.fx_px, t.fx_px) << " %, fy "
                               << pct(k.fy_px, t.fy_px) << " %, cx " << k.cx_px - t.cx_px << " px, cy "
                               << k.cy_px - t.cy_px << " px");
    CHECK(std::string(r.key) == "head.left_oca_mm");
    CHECK(r.start_mm == 10.0);
    CHECK(r.search.converged);
    CHECK(std::abs(r.lens_mm - kTrueCentredMm) < 1.5);
    CHECK(r.search.samples.front().flag); // the start shows the offset
    CHECK_FALSE(r.at_result.session.parallax.flag);
    CHECK(std::abs(last_lens_m * 1e3 - r.lens_mm) < 1e-3); // the check's views were taken with the lens there
    CHECK(camera.frames() == (r.search.samples.size() + 2) * 9); // the first rotation calibration, then the sweeps
    // The calibration at the result meets the goals (at half the resolution, so half the pixels).
    CHECK(pct(k.fx_px, t.fx_px) < 0.5);
    CHECK(pct(k.fy_px, t.fy_px) < 0.5);
    CHECK(std::abs(k.cx_px - t.cx_px) < 1.0);
    CHECK(std::abs(k.cy_px - t.cy_px) < 1.0);
    REQUIRE(r.at_result.written);
    calib::CameraCalibration written;
    REQUIRE_MESSAGE(calib::read_calibration_yaml(request.yaml_path, &written, &why), why);
    CHECK(written.image_width == kWidth);
    CHECK(std::abs(calib::to_intrinsics(written).fx_px - k.fx_px) < 1e-6);

    // With the result in the config the rotation calibration passes the parallax check.
    Config centred = config;
    centred.head.left_oca_mm = r.lens_mm;
    REQUIRE_MESSAGE(calibrate_head_rotation(centred, camera, request, &rot, &why), why);
    CHECK_FALSE(rot.session.parallax.flag);
    CHECK(rot.written);
}

TEST_CASE("the optical-centre adjustment refuses what it cannot do, naming it")
{
    Config config = oca_config();
    EyeCamera camera(model_of(config));
    RotationCalibrationRequest request;
    OcaCalibrationReport r;
    std::string why;
    SUBCASE("no lens joint")
    {
        config.head.joints += "; left_oca:off";
        CHECK_FALSE(calibrate_head_oca(config, camera, request, &r, &why));
        CHECK(why ==
            "oca.toml: head.joints: the optical-centre adjustment moves the left eye's lens, and this head "
            "has no left_oca joint");
    }
    SUBCASE("the right eye's lens is switched off")
    {
        request.eye = RotationEye::Right;
        CHECK_FALSE(calibrate_head_oca(config, camera, request, &r, &why));
        CHECK(why.find("turns the right eye, and this head has no right_pan joint") != std::string::npos);
    }
    SUBCASE("the believed centre outside the joint's range")
    {
        config.head.left_oca_mm = 90;
        CHECK_FALSE(calibrate_head_oca(config, camera, request, &r, &why));
        CHECK(why.find("head.left_oca_mm = 90.000000 is outside the left_oca joint's range [0.000000, 80.000000] mm") !=
            std::string::npos);
    }
    SUBCASE("a probe step wider than half the lens range")
    {
        config.head.oca_probe_mm = 50;
        CHECK_FALSE(calibrate_head_oca(config, camera, request, &r, &why));
        CHECK(why.find("head.oca_probe_mm") != std::string::npos);
        CHECK(why.find("at most half the lens range") != std::string::npos);
    }
    SUBCASE("no head")
    {
        config.general.mode = "monitor";
        CHECK_FALSE(calibrate_head_oca(config, camera, request, &r, &why));
        CHECK(why.find("no head is configured (the optical-centre adjustment needs general.mode = \"head\")") !=
            std::string::npos);
    }
    CHECK(camera.frames() == 0);
}

namespace {

// Frames with scripted timestamps, as a live camera delivers what waited in its queue.
class StampedCamera final : public Camera {
public:
    StampedCamera(std::vector<int64_t> stamps, double rate_hz) :
        stamps_(std::move(stamps)), pool_(2, 8, 8, PixelFormat::Grey8)
    {
        info_.name = "/dev/video9";
        info_.width = 8;
        info_.height = 8;
        info_.rate_hz = rate_hz;
    }
    const CameraInfo& info() const override { return info_; }
    DeviceState state() const override { return DeviceState::Streaming; }
    int start() override { return 0; }
    int next(Capture& out, int /*timeout_ms*/) override
    {
        if (taken_ >= stamps_.size()) {
            error_ = "VIDIOC_DQBUF: No such device";
            return -ENODEV;
        }
        cv::Mat pixels;
        out.frames[0] = pool_.acquire(&pixels, taken_, stamps_[taken_]);
        pixels.setTo(0);
        out.cameras = 1;
        out.sequence = taken_;
        out.t_ns = stamps_[taken_++];
        return 0;
    }
    void stop() override { }
    CameraCounters counters() const override { return {}; }
    const std::string& last_error() const override { return error_; }
    std::size_t taken() const { return taken_; }

private:
    std::vector<int64_t> stamps_;
    FramePool pool_;
    CameraInfo info_;
    std::size_t taken_ = 0;
    std::string error_;
};

constexpr int64_t kSettled = 5'000'000'000;
constexpr int64_t kMs = 1'000'000;

} // namespace

TEST_CASE("a live camera gives the first frame exposed a frame period after the head settled")
{
    std::string why;
    SUBCASE("nominal rate: a frame period is 1 / rate")
    {
        StampedCamera camera({kSettled - 100 * kMs, kSettled - 60 * kMs, kSettled - 20 * kMs, kSettled + 10 * kMs,
                                 kSettled + 43 * kMs, kSettled + 76 * kMs},
            30.0);
        Capture c; // after the camera: its frames go back before the camera goes
        REQUIRE_MESSAGE(take_settled_capture(camera, kSettled, 100, &c, &why) == 0, why);
        CHECK(c.t_ns == kSettled + 43 * kMs); // +10 ms was (partly) exposed during the move
        CHECK(camera.taken() == 5);
    }
    SUBCASE("no nominal rate: the interval between the frames seen, 100 ms before there is one")
    {
        StampedCamera camera({kSettled + 60 * kMs, kSettled + 110 * kMs, kSettled + 160 * kMs}, 0.0);
        Capture c;
        REQUIRE_MESSAGE(take_settled_capture(camera, kSettled, 100, &c, &why) == 0, why);
        CHECK(c.t_ns == kSettled + 110 * kMs); // 60 ms < 100 ms, then 110 ms >= 50 ms
    }
    SUBCASE("timestamps on another clock: refused after about 2 s of frames, naming them")
    {
        std::vector<int64_t> stamps;
        for (int i = 0; i < 100; ++i) {
            stamps.push_back(i * 33 * kMs);
        }
        StampedCamera camera(stamps, 30.0);
        Capture c;
        CHECK(take_settled_capture(camera, kSettled, 100, &c, &why) == -1);
        CHECK(camera.taken() == 64); // 2 s at 30 Hz, and 4 for the queue
        CHECK(why ==
            "camera /dev/video9: no frame exposed after the head settled in 64 frames (timestamps 0 .. 2079000000 ns, "
            "settled at 5000000000 ns on CLOCK_MONOTONIC): the camera must stamp its frames on CLOCK_MONOTONIC");
    }
    SUBCASE("a camera error is named")
    {
        StampedCamera camera({kSettled - 10 * kMs}, 30.0);
        Capture c;
        CHECK(take_settled_capture(camera, kSettled, 100, &c, &why) == -1);
        CHECK(why == "camera /dev/video9: VIDIOC_DQBUF: No such device");
    }
}
