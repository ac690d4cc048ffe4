#include "make_recordings.h"

#include "camera/frame.h"
#include "panorama_scene.h"
#include "planar_sequence.h"
#include "recording/writer.h"
#include "scene_renderer.h"
#include "slam_sim.h"

#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>

#include <cmath>
#include <cstdio>
#include <fstream>
#include <numbers>

namespace ocellus::testdata {

namespace {

constexpr int64_t kStartNs = 1700000000000000000;
constexpr double kNsPerSecond = 1e9;
constexpr uint64_t kOdometrySeed = 20240601;

constexpr int kMonoFrames = 20; // ~185 KB each: tests/data stays well below 8 MB
constexpr int kMonoWidth = 640;
constexpr int kMonoHeight = 480;
constexpr double kMonoRateHz = 30.0;

constexpr int kStereoPairs = 20;
constexpr int kStereoWidth = 320;
constexpr int kStereoHeight = 240;
constexpr double kStereoRateHz = 20.0;
constexpr double kStereoBaselineM = 0.1;

int64_t frame_t_ns(int i, double rate_hz)
{
    return kStartNs + static_cast<int64_t>(std::llround(i * kNsPerSecond / rate_hz));
}

// The motion of the default recording: the 640x480 window at the centre of the source, rotated,
// scaled, translated and slightly tilted, all smooth in the frame index. Maps source to frame pixels.
cv::Matx33d mono_homography(int i, cv::Size source)
{
    const double phase = 2.0 * std::numbers::pi * i / kMonoFrames;
    const double angle_rad = 0.06 * std::sin(phase);
    const double scale = 1.0 + 0.05 * std::sin(0.5 * phase);
    const double tx = 12.0 * std::sin(phase);
    const double ty = 8.0 * (1.0 - std::cos(phase));
    const double tilt = 2e-5 * std::sin(phase);
    const cv::Point2d c_src(0.5 * (source.width - 1), 0.5 * (source.height - 1));
    const cv::Point2d c_dst(0.5 * (kMonoWidth - 1), 0.5 * (kMonoHeight - 1));
    const cv::Matx33d to_origin(1, 0, -c_src.x, 0, 1, -c_src.y, 0, 0, 1);
    const double ca = std::cos(angle_rad) * scale;
    const double sa = std::sin(angle_rad) * scale;
    const cv::Matx33d rotate(ca, -sa, 0, sa, ca, 0, tilt, 0, 1);
    const cv::Matx33d to_frame(1, 0, c_dst.x + tx, 0, 1, c_dst.y + ty, 0, 0, 1);
    return to_frame * rotate * to_origin;
}

bool write_text(const std::string& path, const std::string& text, std::string* why)
{
    std::ofstream f(path, std::ios::binary);
    f << text;
    f.close();
    if (!f) {
        *why = path + ": cannot write";
        return false;
    }
    return true;
}

bool load_grey(const std::string& path, cv::Mat* out, std::string* why)
{
    *out = cv::imread(path, cv::IMREAD_GRAYSCALE);
    if (out->empty()) {
        *why = path + ": cannot read (is opencv-doc installed?)";
        return false;
    }
    return true;
}

// A writable frame of `pool` stamped t_ns, its pixels in *pixels.
Frame frame_of(FramePool& pool, const cv::Mat& image, uint64_t sequence, int64_t t_ns)
{
    cv::Mat pixels;
    Frame f = pool.acquire(&pixels, sequence, t_ns);
    image.copyTo(pixels);
    return f;
}

// One row of homography.csv: the time and H normalised to h22 = 1.
void append_homography(std::string* csv, int64_t t_ns, const cv::Matx33d& H)
{
    *csv += std::to_string(t_ns);
    for (int k = 0; k < 9; ++k) {
        char buf[32];
        (void)std::snprintf(buf, sizeof buf, ",%.9g", H.val[k] / H.val[8]);
        *csv += buf;
    }
    *csv += '\n';
}

// Frame i of a mono recording.
bool write_mono(RecordingWriter& writer, FramePool& pool, const cv::Mat& image, int i, int64_t t_ns, std::string* why)
{
    Capture capture;
    capture.frames[0] = frame_of(pool, image, static_cast<uint64_t>(i), t_ns);
    capture.cameras = 1;
    capture.sequence = static_cast<uint64_t>(i);
    capture.t_ns = t_ns;
    if (writer.write(capture) != 0) {
        *why = writer.last_error();
        return false;
    }
    return true;
}

bool make_default(const std::string& data, const std::string& dir, std::string* why)
{
    cv::Mat source;
    if (!load_grey(data + "/graf1.png", &source, why)) {
        return false;
    }
    CameraInfo info;
    info.name = "graf1.png under a smooth homography";
    info.width = kMonoWidth;
    info.height = kMonoHeight;
    info.format = PixelFormat::Grey8;
    info.rate_hz = kMonoRateHz;
    info.calibration[0].known = true;
    info.calibration[0].fx = 500.0;
    info.calibration[0].fy = 500.0;
    info.calibration[0].cx = 319.5;
    info.calibration[0].cy = 239.5;
    auto writer = RecordingWriter::create(dir, info, false, why);
    if (!writer) {
        return false;
    }
    FramePool pool(1, kMonoWidth, kMonoHeight, PixelFormat::Grey8);
    std::string homographies = "#timestamp [ns],h00,h01,h02,h10,h11,h12,h20,h21,h22\n";
    cv::Mat frame;
    for (int i = 0; i < kMonoFrames; ++i) {
        const int64_t t_ns = frame_t_ns(i, kMonoRateHz);
        const cv::Matx33d H = mono_homography(i, source.size());
        cv::warpPerspective(source, frame, H, cv::Size(kMonoWidth, kMonoHeight), cv::INTER_LINEAR, cv::BORDER_REFLECT);
        if (!write_mono(*writer, pool, frame, i, t_ns, why)) {
            return false;
        }
        append_homography(&homographies, t_ns, H);
    }

    // Wheel odometry at 30 Hz, 5 ms after each frame: a gentle arc with fixed-seed noise.
    cv::RNG rng(kOdometrySeed);
    constexpr int kOdometryRows = kMonoFrames;
    constexpr int64_t kOdometryDelayNs = 5'000'000;
    for (int k = 0; k < kOdometryRows; ++k) {
        OdometrySample s;
        s.t_ns = frame_t_ns(k, kMonoRateHz) + kOdometryDelayNs;
        const double noise_v = std::round(rng.gaussian(0.01) * 1e4) / 1e4;
        const double noise_w = std::round(rng.gaussian(0.005) * 1e4) / 1e4;
        s.v_mps = 0.5 + 0.1 * std::sin(0.3 * k) + noise_v;
        s.omega_radps = 0.1 * std::cos(0.3 * k) + noise_w;
        s.v_mps = std::round(s.v_mps * 1e6) / 1e6;
        s.omega_radps = std::round(s.omega_radps * 1e6) / 1e6;
        if (writer->write_odometry(s) != 0) {
            *why = writer->last_error();
            return false;
        }
    }
    // A trigger input on line 17 toggling every 5 frames, a button on line 22 pressed once.
    const asl::GpioEvent edges[] = {
        {frame_t_ns(0, kMonoRateHz), 17, 1},
        {frame_t_ns(5, kMonoRateHz), 17, 0},
        {frame_t_ns(10, kMonoRateHz), 17, 1},
        {frame_t_ns(10, kMonoRateHz), 22, 1},
        {frame_t_ns(13, kMonoRateHz), 22, 0},
        {frame_t_ns(15, kMonoRateHz), 17, 0},
    };
    for (const asl::GpioEvent& e : edges) {
        if (writer->write_gpio(e) != 0) {
            *why = writer->last_error();
            return false;
        }
    }
    return write_text(dir + "/homography.csv", homographies, why);
}

cv::Mat stereo_view(const cv::Mat& full)
{
    // Centre crop to 4:3, then scale to 320x240.
    const int crop_w = std::min(full.cols, full.rows * 4 / 3);
    const int crop_h = crop_w * 3 / 4;
    const cv::Rect roi((full.cols - crop_w) / 2, (full.rows - crop_h) / 2, crop_w, crop_h);
    cv::Mat small;
    cv::resize(full(roi), small, cv::Size(kStereoWidth, kStereoHeight), 0, 0, cv::INTER_AREA);
    return small;
}

bool make_stereo(const std::string& data, const std::string& dir, std::string* why)
{
    cv::Mat left_full;
    cv::Mat right_full;
    if (!load_grey(data + "/aloeL.jpg", &left_full, why) || !load_grey(data + "/aloeR.jpg", &right_full, why)) {
        return false;
    }
    const cv::Mat left = stereo_view(left_full);
    const cv::Mat right = stereo_view(right_full);
    CameraInfo info;
    info.name = "aloe stereo pair";
    info.cameras = 2;
    info.width = kStereoWidth;
    info.height = kStereoHeight;
    info.format = PixelFormat::Grey8;
    info.rate_hz = kStereoRateHz;
    for (int c = 0; c < 2; ++c) {
        CameraCalibration& k = info.calibration[c];
        k.known = true;
        k.fx = 300.0;
        k.fy = 300.0;
        k.cx = 159.5;
        k.cy = 119.5;
    }
    info.calibration[1].T_BS[3] = kStereoBaselineM; // right camera 10 cm along body x
    auto writer = RecordingWriter::create(dir, info, false, why);
    if (!writer) {
        return false;
    }
    FramePool pool(2, kStereoWidth, kStereoHeight, PixelFormat::Grey8);
    cv::Mat shifted[2];
    for (int i = 0; i < kStereoPairs; ++i) {
        const int64_t t_ns = frame_t_ns(i, kStereoRateHz);
        const double phase = 2.0 * std::numbers::pi * i / kStereoPairs;
        const cv::Matx23d shift(1, 0, 3.0 * std::sin(phase), 0, 1, 2.0 * std::sin(2.0 * phase));
        cv::warpAffine(left, shifted[0], shift, left.size(), cv::INTER_LINEAR, cv::BORDER_REFLECT);
        cv::warpAffine(right, shifted[1], shift, right.size(), cv::INTER_LINEAR, cv::BORDER_REFLECT);
        Capture capture;
        for (int c = 0; c < 2; ++c) {
            capture.frames[static_cast<std::size_t>(c)] = frame_of(pool, shifted[c], static_cast<uint64_t>(i), t_ns);
        }
        capture.cameras = 2;
        capture.sequence = static_cast<uint64_t>(i);
        capture.t_ns = t_ns;
        if (writer->write(capture) != 0) {
            *why = writer->last_error();
            return false;
        }
    }
    constexpr int kOdometryRows = 10;
    constexpr int64_t kOdometryPeriodNs = 100'000'000; // 10 Hz over the 1 s of the recording
    for (int k = 0; k < kOdometryRows; ++k) {
        OdometrySample s;
        s.t_ns = kStartNs + static_cast<int64_t>(k) * kOdometryPeriodNs;
        s.v_mps = 0.25;
        s.omega_radps = k < kOdometryRows / 2 ? 0.0 : 0.05;
        if (writer->write_odometry(s) != 0) {
            *why = writer->last_error();
            return false;
        }
    }
    return true;
}

// The agv recording: a vehicle in a 6 x 6 m room driving along +x towards a box, painted lines along
// the corridor edges and two wall landmarks ahead. The odometry is the exact motion (no drift), so a
// replay's pose is the rendered one until the corrections start.
constexpr int kAgvPairs = 32;
constexpr int kAgvWidth = 320;
constexpr int kAgvHeight = 240;
constexpr double kAgvRateHz = 16.0;
constexpr double kAgvSpeedMps = 0.75;
constexpr double kAgvStartXm = -1.5;
constexpr double kAgvBoxFrontXm = 0.5; // 2.0 m ahead of the start
constexpr double kAgvFocalPerWidth = 0.8125; // f = 260 px at 320 px wide (about 63 degrees across)
constexpr double kAgvBaselineM = 0.1;
constexpr double kAgvCameraHeightM = 0.5;
constexpr double kAgvCameraTiltRad = 0.2;
constexpr int64_t kAgvOdometryDelayNs = 10'000'000; // odometry 10 ms after each frame

agv::sim::Scene agv_scene()
{
    agv::sim::Scene scene;
    scene.seed = 7;
    agv::sim::SceneBox box;
    box.size_m = cv::Vec3d(0.4, 0.5, 0.4);
    box.centre_m = cv::Vec2d(kAgvBoxFrontXm + 0.5 * box.size_m[0], 0.05);
    box.brightness = 170;
    scene.boxes.push_back(box);
    agv::MapLine left_line;
    left_line.a_m = cv::Vec2d(-2.8, 0.6);
    left_line.b_m = cv::Vec2d(2.8, 0.6);
    agv::MapLine right_line = left_line;
    right_line.a_m[1] = -0.6;
    right_line.b_m[1] = -0.6;
    scene.map.lines = {left_line, right_line};
    scene.map.landmarks = {agv::sim::wall_landmark(3, 3.0, 1.2, 0.9, std::numbers::pi),
        agv::sim::wall_landmark(5, 3.0, -1.3, 0.9, std::numbers::pi)};
    return scene;
}

// The slam recording: one lap of a small simulated office (tests/slam/slam_sim.h) rendered through the
// simulator's ray-cast stereo camera, with the simulator's noisy wheel odometry and its true path.
slam::sim::SimParams slam_world(const std::string& data)
{
    // The robot advances kStep per frame; the corner arcs and the straights are whole numbers of steps, so
    // the simulator's per-step curvature is exact and the true path is the corridor's centre line.
    constexpr double kSpeedMps = 0.5;
    constexpr double kRateHz = 2.0;
    constexpr double kStepM = kSpeedMps / kRateHz;
    constexpr double kCornerSteps = 4;
    constexpr double kStraightXSteps = 11;
    constexpr double kStraightYSteps = 6;
    slam::sim::SimParams p;
    p.seed = 11;
    p.corridor_m = 1.6;
    p.corner_radius_m = kCornerSteps * kStepM / (std::numbers::pi / 2);
    p.room_x_m = p.corridor_m + 2 * p.corner_radius_m + kStraightXSteps * kStepM;
    p.room_y_m = p.corridor_m + 2 * p.corner_radius_m + kStraightYSteps * kStepM;
    p.texture_px_per_m = 50.0;
    p.speed_mps = kSpeedMps;
    p.rate_hz = kRateHz;
    p.loops = 1.1;
    p.odo_sigma_v_mps = 0.03;
    p.odo_sigma_omega_radps = 0.03;
    p.image_noise_grey = 0.0;
    p.texture_dir = data;
    return p;
}

bool make_slam(const std::string& data, const std::string& dir, std::string* why)
{
    slam::sim::SlamSim sim;
    if (!sim.build(slam_world(data), why)) {
        return false;
    }
    const slam::StereoCamera cam = sim.camera();
    CameraInfo info;
    info.name = "simulated office lap";
    info.cameras = 2;
    info.width = sim.params().width;
    info.height = sim.params().height;
    info.format = PixelFormat::Grey8;
    info.rate_hz = sim.params().rate_hz;
    // T_BS: the camera in the robot frame (rear-axle centre, x forward, y left, z up); cam1 one baseline
    // along the camera's x axis (the robot's -y).
    for (int c = 0; c < 2; ++c) {
        CameraCalibration& k = info.calibration[c];
        k.known = true;
        k.fx = cam.f_px;
        k.fy = cam.f_px;
        k.cx = cam.cx_px;
        k.cy = cam.cy_px;
        const slam::Vec3 t = cam.t_robot_cam_m + cam.R_robot_from_cam * slam::Vec3(c * cam.baseline_m, 0, 0);
        for (int r = 0; r < 3; ++r) {
            for (int col = 0; col < 3; ++col) {
                k.T_BS[r * 4 + col] = cam.R_robot_from_cam(r, col);
            }
            k.T_BS[r * 4 + 3] = t(r);
        }
    }
    auto writer = RecordingWriter::create(dir, info, false, why);
    if (!writer) {
        return false;
    }
    FramePool pool(2, info.width, info.height, PixelFormat::Grey8);
    cv::Mat left;
    cv::Mat right;
    std::string gt = "# timestamp[s] tx ty tz qx qy qz qw: the robot's true pose (rear-axle centre)\n";
    for (int k = 0; k < sim.frames(); ++k) {
        const int64_t t_ns = sim.t_ns(k);
        sim.render(k, &left, &right);
        Capture capture;
        capture.frames[0] = frame_of(pool, left, static_cast<uint64_t>(k), t_ns);
        capture.frames[1] = frame_of(pool, right, static_cast<uint64_t>(k), t_ns);
        capture.cameras = 2;
        capture.sequence = static_cast<uint64_t>(k);
        capture.t_ns = t_ns;
        if (writer->write(capture) != 0) {
            *why = writer->last_error();
            return false;
        }
        // The (V, omega) measured from this frame to the next, stamped at this frame.
        if (k + 1 < sim.frames()) {
            OdometrySample o = sim.odometry(k + 1);
            o.t_ns = t_ns;
            o.v_mps = std::round(o.v_mps * 1e6) / 1e6;
            o.omega_radps = std::round(o.omega_radps * 1e6) / 1e6;
            if (writer->write_odometry(o) != 0) {
                *why = writer->last_error();
                return false;
            }
        }
        const slam::Vec3& p = sim.true_pose(k);
        char line[160];
        (void)std::snprintf(line, sizeof line, "%.9f %.6f %.6f 0 0 0 %.9f %.9f\n",
            static_cast<double>(t_ns) / kNsPerSecond, p.x(), p.y(), std::sin(p.z() / 2), std::cos(p.z() / 2));
        gt += line;
    }
    return write_text(dir + "/gt.tum", gt, why);
}


// The sar recording: graf1.png as the planar object over stuff.jpg, the generated SAR sequence's motion
// and hand (tests/sar/planar_sequence) from its frame kSarFirstFrame on, without the projected overlay,
// lighting steps and blur, and with little sensor noise (PNG size). Plus the object image, the POT
// ground truth (corners TL TR BR BL per frame) and the hidden fraction of the object per frame.
constexpr int kSarFrames = 30;
constexpr int kSarFirstFrame = 8; // the hand enters at about frame 12 of the recording
constexpr double kSarRateHz = 30.0;
constexpr double kSarNoiseSigma = 0.5;

bool make_sar(const std::string& data, const std::string& dir, std::string* why)
{
    sar::synth::PlanarSequenceSpec spec = sar::synth::default_specs()[1]; // graf1
    spec.name = "graf_stuff";
    spec.object_path = data + "/graf1.png";
    spec.background_path = data + "/stuff.jpg";
    spec.overlay = false;
    spec.lighting = false;
    spec.blur = false;
    spec.noise_sigma = kSarNoiseSigma;
    sar::synth::PlanarSequenceRenderer renderer;
    if (!renderer.configure(spec, why)) {
        return false;
    }
    CameraInfo info;
    info.name = "graf1.png on a desk, a hand sweeping over it";
    info.width = spec.width;
    info.height = spec.height;
    info.format = PixelFormat::Grey8;
    info.rate_hz = kSarRateHz;
    const cv::Matx33d& K = renderer.K();
    info.calibration[0].known = true;
    info.calibration[0].fx = K(0, 0);
    info.calibration[0].fy = K(1, 1);
    info.calibration[0].cx = K(0, 2);
    info.calibration[0].cy = K(1, 2);
    auto writer = RecordingWriter::create(dir, info, false, why);
    if (!writer) {
        return false;
    }
    FramePool pool(1, spec.width, spec.height, PixelFormat::Grey8);
    std::string truth;
    std::string occlusion;
    cv::Mat bgr;
    cv::Mat grey;
    sar::synth::PlanarFrameTruth t;
    for (int i = 0; i < kSarFrames; ++i) {
        const int64_t t_ns = frame_t_ns(i, kSarRateHz);
        renderer.render(kSarFirstFrame + i, bgr, &t);
        cv::cvtColor(bgr, grey, cv::COLOR_BGR2GRAY);
        if (!write_mono(*writer, pool, grey, i, t_ns, why)) {
            return false;
        }
        char line[160];
        (void)std::snprintf(line, sizeof line, "%.3f %.3f %.3f %.3f %.3f %.3f %.3f %.3f\n", t.corners_px[0].x,
            t.corners_px[0].y, t.corners_px[1].x, t.corners_px[1].y, t.corners_px[2].x, t.corners_px[2].y,
            t.corners_px[3].x, t.corners_px[3].y);
        truth += line;
        (void)std::snprintf(line, sizeof line, "%.4f\n", t.occluded_fraction);
        occlusion += line;
    }
    if (!cv::imwrite(dir + "/object.png", renderer.object())) {
        *why = dir + "/object.png: cannot write";
        return false;
    }
    return write_text(dir + "/groundtruth.txt", truth, why) && write_text(dir + "/occlusion.txt", occlusion, why);
}

// The panorama recording: a pan along a wall of building.jpg, graf1.png and starry_night.jpg
// (tests/sar/panorama_scene), grey, little sensor noise (PNG size), plus the true homography of each
// frame from wall pixels (homography.csv, row-major) and the wall itself (wall.png).
constexpr int kPanoramaFrames = 48;
constexpr int kPanoramaWidth = 320;
constexpr int kPanoramaHeight = 240;
constexpr double kPanoramaRateHz = 15.0;
constexpr double kPanoramaNoiseSigma = 0.5;
constexpr double kPanoramaPanFraction = 0.35; // of the wall: about 8 px per frame

bool make_panorama(const std::string& data, const std::string& dir, std::string* why)
{
    sar::synth::PanSpec spec;
    spec.data_dir = data;
    spec.width = kPanoramaWidth;
    spec.height = kPanoramaHeight;
    spec.frames = kPanoramaFrames;
    spec.wall_height_px = 300;
    spec.pan_fraction = kPanoramaPanFraction;
    spec.noise_sigma = kPanoramaNoiseSigma;
    sar::synth::PanRenderer renderer;
    if (!renderer.configure(spec, why)) {
        return false;
    }
    CameraInfo info;
    info.name = "a pan along a wall of three photographs";
    info.width = spec.width;
    info.height = spec.height;
    info.format = PixelFormat::Grey8;
    info.rate_hz = kPanoramaRateHz;
    auto writer = RecordingWriter::create(dir, info, false, why);
    if (!writer) {
        return false;
    }
    FramePool pool(1, spec.width, spec.height, PixelFormat::Grey8);
    std::string homographies = "#timestamp [ns],h00,h01,h02,h10,h11,h12,h20,h21,h22 (wall.png pixels to frame pixels)\n";
    cv::Mat bgr;
    cv::Mat grey;
    for (int i = 0; i < kPanoramaFrames; ++i) {
        const int64_t t_ns = frame_t_ns(i, kPanoramaRateHz);
        renderer.render(i, bgr);
        cv::cvtColor(bgr, grey, cv::COLOR_BGR2GRAY);
        if (!write_mono(*writer, pool, grey, i, t_ns, why)) {
            return false;
        }
        const cv::Matx33d H = renderer.H_cam_from_wall(i);
        append_homography(&homographies, t_ns, H);
    }
    cv::Mat wall_grey;
    cv::cvtColor(renderer.wall(), wall_grey, cv::COLOR_BGR2GRAY);
    if (!cv::imwrite(dir + "/wall.png", wall_grey)) {
        *why = dir + "/wall.png: cannot write";
        return false;
    }
    return write_text(dir + "/homography.csv", homographies, why);
}

} // namespace

bool make_agv_recording(const std::string& dir, int width, int height, std::string* why)
{
    agv::StereoCamera cam;
    cam.width_px = width;
    cam.height_px = height;
    cam.f_px = kAgvFocalPerWidth * width;
    cam.cx_px = 0.5 * (width - 1);
    cam.cy_px = 0.5 * (height - 1);
    cam.baseline_m = kAgvBaselineM;
    cam.height_m = kAgvCameraHeightM;
    cam.tilt_rad = kAgvCameraTiltRad;

    CameraInfo info;
    info.name = "synthetic AGV approach to a box";
    info.cameras = 2;
    info.width = width;
    info.height = height;
    info.format = PixelFormat::Grey8;
    info.rate_hz = kAgvRateHz;
    // T_BS: the camera in the vehicle frame (x forward, y left, z up). Its columns are the camera axes
    // written in the vehicle frame (the transpose of R_cam_from_vehicle); the right camera sits one
    // baseline along the camera's x axis, which is the vehicle's -y.
    const cv::Matx33d R_vehicle_from_cam = cam.R_cam_from_vehicle().t();
    for (int c = 0; c < 2; ++c) {
        CameraCalibration& k = info.calibration[c];
        k.known = true;
        k.fx = cam.f_px;
        k.fy = cam.f_px;
        k.cx = cam.cx_px;
        k.cy = cam.cy_px;
        for (int r = 0; r < 3; ++r) {
            for (int col = 0; col < 3; ++col) {
                k.T_BS[r * 4 + col] = R_vehicle_from_cam(r, col);
            }
        }
        k.T_BS[3] = 0.0;
        k.T_BS[7] = c == 0 ? 0.0 : -kAgvBaselineM;
        k.T_BS[11] = kAgvCameraHeightM;
    }
    auto writer = RecordingWriter::create(dir, info, false, why);
    if (!writer) {
        return false;
    }
    const agv::sim::Scene scene = agv_scene();
    FramePool pool(2, width, height, PixelFormat::Grey8);
    agv::sim::RenderedPair rendered;
    for (int i = 0; i < kAgvPairs; ++i) {
        const int64_t t_ns = frame_t_ns(i, kAgvRateHz);
        agv::Pose2D pose;
        pose.x_m = kAgvStartXm + kAgvSpeedMps * i / kAgvRateHz;
        agv::sim::render(scene, cam, pose, true, &rendered);
        Capture capture;
        capture.frames[0] = frame_of(pool, rendered.left, static_cast<uint64_t>(i), t_ns);
        capture.frames[1] = frame_of(pool, rendered.right, static_cast<uint64_t>(i), t_ns);
        capture.cameras = 2;
        capture.sequence = static_cast<uint64_t>(i);
        capture.t_ns = t_ns;
        if (writer->write(capture) != 0) {
            *why = writer->last_error();
            return false;
        }
        OdometrySample s;
        s.t_ns = t_ns + kAgvOdometryDelayNs;
        s.v_mps = kAgvSpeedMps;
        s.omega_radps = 0.0;
        if (writer->write_odometry(s) != 0) {
            *why = writer->last_error();
            return false;
        }
    }
    return true;
}

bool make_recordings(const std::string& opencv_data, const std::string& out, std::string* why)
{
    return make_default(opencv_data, out + "/default", why) && make_stereo(opencv_data, out + "/stereo", why) &&
        make_agv_recording(out + "/agv", kAgvWidth, kAgvHeight, why) && make_slam(opencv_data, out + "/slam", why) &&
        make_sar(opencv_data, out + "/sar", why) && make_panorama(opencv_data, out + "/panorama", why);
}

} // namespace ocellus::testdata
