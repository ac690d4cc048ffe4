// Projector-camera calibration by Gray-code structured light (calib/projector_calib.h) on the rendered
// scene of projector_scene.h: pattern count and decoding, the corners' projector coordinates against the
// truth, the full calibration against the known K_proj and X, the refusals, and the result file read
// back by the sar mode's reader.
#include "calib/projector_calib.h"
#include "calib/projector_scene.h"
#include "modes/sar.h"
#include "temp_folder.h"

#include <doctest/doctest.h>

#include <opencv2/calib3d.hpp>
#include <opencv2/imgproc.hpp>

#include <algorithm>
#include <cmath>
#include <filesystem>
#include <numbers>

using namespace ocellus::calib;
namespace fs = std::filesystem;
using ocellus::test::TempFolder;

namespace {

constexpr double kRadToDeg = 180.0 / std::numbers::pi;

ProjectorCalibParams scene_params(const synth::ProjectorScene& s)
{
    ProjectorCalibParams p;
    p.projector_size = s.projector_size;
    p.board.inner_corners = s.inner_corners;
    p.board.square_size_m = s.square_m;
    return p;
}

// The scene's poses rendered and reduced to corners once for the whole file (the rendering is the slow
// part under the sanitizers); the captures of pose 0 are kept for the refusals.
struct RenderedScene {
    std::vector<cv::Mat> patterns;
    std::vector<cv::Mat> pose0;
    std::vector<PoseCorners> corners;
};

const RenderedScene& rendered()
{
    static const RenderedScene scene = [] {
        const synth::ProjectorScene s = synth::default_projector_scene();
        RenderedScene out;
        std::string why;
        REQUIRE(make_projector_patterns(s.projector_size, &out.patterns, &why));
        for (int i = 0; i < static_cast<int>(s.poses.size()); ++i) {
            std::vector<cv::Mat> images = synth::render_pose(s, i, out.patterns);
            PoseCorners c;
            const bool ok = find_pose_corners("pose_" + std::to_string(i), images, scene_params(s), &c, &why);
            REQUIRE_MESSAGE(ok, why);
            out.corners.push_back(c);
            if (i == 0) {
                out.pose0 = std::move(images);
            }
        }
        return out;
    }();
    return scene;
}

const std::vector<PoseCorners>& scene_corners()
{
    return rendered().corners;
}

double median(std::vector<double> v)
{
    std::sort(v.begin(), v.end());
    return v[v.size() / 2];
}


} // namespace

TEST_CASE("the Gray-code sequence: white, black, then two images per column and row bit")
{
    struct Case {
        cv::Size projector;
        int count;
    };
    const Case kCases[] = {{{640, 400}, 2 + 2 * (10 + 9)}, {{1024, 768}, 2 + 2 * (10 + 10)}, {{100, 60}, 2 + 2 * (7 + 6)}};
    for (const Case& c : kCases) {
        CAPTURE(c.projector);
        CHECK(projector_pattern_count(c.projector) == c.count);
        std::vector<cv::Mat> patterns;
        std::string why;
        REQUIRE(make_projector_patterns(c.projector, &patterns, &why));
        REQUIRE(static_cast<int>(patterns.size()) == c.count);
        CHECK(cv::countNonZero(patterns[kWhitePattern] != 255) == 0);
        CHECK(cv::countNonZero(patterns[kBlackPattern]) == 0);
        for (const cv::Mat& p : patterns) {
            CHECK(p.size() == c.projector);
            CHECK(p.type() == CV_8UC1);
        }
    }
    std::vector<cv::Mat> patterns;
    std::string why;
    CHECK_FALSE(make_projector_patterns({1, 400}, &patterns, &why));
    CHECK_MESSAGE(why.find("projector size 1x400") != std::string::npos, why);
}

TEST_CASE("decoding the patterns themselves gives every projector pixel its own column and row")
{
    const cv::Size projector(100, 60);
    std::vector<cv::Mat> patterns;
    std::string why;
    REQUIRE(make_projector_patterns(projector, &patterns, &why));
    ProjectorCalibParams p;
    p.projector_size = projector;
    // A grey patch seen identically under a pattern and its inverse: no code there.
    const cv::Rect patch(10, 20, 5, 4);
    patterns[kFirstGrayPattern + 2](patch).setTo(128); // bit 1 of the columns and its inverse
    patterns[kFirstGrayPattern + 3](patch).setTo(128);
    DecodedPose d;
    REQUIRE_MESSAGE(decode_gray_code(patterns, p, &d, &why), why);
    CHECK(d.decoded == projector.area() - patch.area());
    int wrong = 0;
    for (int y = 0; y < projector.height; ++y) {
        for (int x = 0; x < projector.width; ++x) {
            const cv::Vec2i q = d.proj_px.at<cv::Vec2i>(y, x);
            const cv::Vec2i want = patch.contains({x, y}) ? cv::Vec2i(-1, -1) : cv::Vec2i(x, y);
            wrong += q != want ? 1 : 0;
        }
    }
    CHECK(wrong == 0);
}

TEST_CASE("the corners' projector coordinates by local homographies are sub-pixel against the truth")
{
    const synth::ProjectorScene s = synth::default_projector_scene();
    const std::vector<PoseCorners>& poses = scene_corners();
    std::vector<double> err_proj;
    std::vector<double> err_cam;
    std::size_t kept = 0;
    for (std::size_t i = 0; i < poses.size(); ++i) {
        const PoseCorners& c = poses[i];
        kept += c.kept.size();
        for (std::size_t k = 0; k < c.kept.size(); ++k) {
            const cv::Point3d b = synth::board_corner(s, c.kept[k]);
            const cv::Point2d cam = synth::project_to_camera(s, static_cast<int>(i), b);
            const cv::Point2d proj = synth::project_to_projector(s, static_cast<int>(i), b);
            err_cam.push_back(cv::norm(cv::Point2d(c.camera_px[k]) - cam));
            err_proj.push_back(cv::norm(cv::Point2d(c.projector_px[k]) - proj));
        }
    }
    const double max_proj = *std::max_element(err_proj.begin(), err_proj.end());
    MESSAGE("corners kept " << kept << " of " << poses.size() * 54U << "; camera median " << median(err_cam)
                            << " px; projector median " << median(err_proj) << " px, max " << max_proj << " px");
    CHECK(kept == poses.size() * 54U); // the board is lit at every pose: no corner dropped
    CHECK(median(err_cam) < 0.2); // the board order matches the truth's
    CHECK(median(err_proj) < 0.3);
    CHECK(max_proj < 1.0);
}

TEST_CASE("the full calibration recovers K_proj and X; the file is read back, also by the sar mode")
{
    const synth::ProjectorScene s = synth::default_projector_scene();
    const std::vector<PoseCorners>& poses = scene_corners();
    const ProjectorCalibParams params = scene_params(s);
    ProjectorCalibration c;
    std::string why;
    REQUIRE_MESSAGE(calibrate_projector(poses, params, nullptr, &c, &why), why);
    const cv::Matx33d& K = c.projector_matrix;
    const double fx_err = std::abs(K(0, 0) / s.K_proj(0, 0) - 1);
    const double fy_err = std::abs(K(1, 1) / s.K_proj(1, 1) - 1);
    const double pp_err = std::hypot(K(0, 2) - s.K_proj(0, 2), K(1, 2) - s.K_proj(1, 2));
    const cv::Matx33d R = c.T_proj_from_cam.get_minor<3, 3>(0, 0);
    const cv::Vec3d t(c.T_proj_from_cam(0, 3), c.T_proj_from_cam(1, 3), c.T_proj_from_cam(2, 3));
    const double t_err_mm = cv::norm(t - s.t_proj_from_cam) * 1000;
    cv::Vec3d rvec;
    cv::Rodrigues(R * s.R_proj_from_cam.t(), rvec);
    const double r_err_deg = cv::norm(rvec) * kRadToDeg;
    const double cam_f_err = std::abs(c.camera.camera_matrix(0, 0) / s.K_cam(0, 0) - 1);
    MESSAGE("projector fx " << K(0, 0) << " fy " << K(1, 1) << " cx " << K(0, 2) << " cy " << K(1, 2)
                            << ": focal error " << 100 * std::max(fx_err, fy_err) << " %, principal point "
                            << pp_err << " px; X translation " << t_err_mm << " mm, rotation " << r_err_deg
                            << " deg; camera focal error " << 100 * cam_f_err << " %; rms camera "
                            << c.camera.rms_px << " projector " << c.projector_rms_px << " stereo "
                            << c.stereo_rms_px << " px");
    CHECK(fx_err < 0.01);
    CHECK(fy_err < 0.01);
    CHECK(pp_err < 4.0);
    CHECK(t_err_mm < 4.0);
    CHECK(r_err_deg < 0.2);
    CHECK(cam_f_err < 0.01);
    CHECK(c.projector_rms_px < 0.5);
    CHECK(c.stereo_rms_px < 0.5);
    CHECK(c.poses.size() == poses.size());
    CHECK(c.corners_per_pose.size() == poses.size());

    SUBCASE("a given camera calibration is used as it is")
    {
        CameraCalibration known;
        known.camera_matrix = s.K_cam;
        known.distortion = {0, 0, 0, 0, 0};
        known.image_width = s.camera_size.width;
        known.image_height = s.camera_size.height;
        ProjectorCalibration g;
        REQUIRE_MESSAGE(calibrate_projector(poses, params, &known, &g, &why), why);
        CHECK(g.camera_given);
        CHECK(g.camera.camera_matrix(0, 0) == s.K_cam(0, 0));
        const cv::Vec3d tg(g.T_proj_from_cam(0, 3), g.T_proj_from_cam(1, 3), g.T_proj_from_cam(2, 3));
        CHECK(cv::norm(tg - s.t_proj_from_cam) * 1000 < 4.0);
        known.image_width = 320;
        CHECK_FALSE(calibrate_projector(poses, params, &known, &g, &why));
        CHECK_MESSAGE(why.find("camera calibration is for 320x480 images, the captures are 640x480") !=
                std::string::npos,
            why);
    }
    SUBCASE("the file")
    {
        TempFolder dir("ocellus_test_projector_calib");
        const std::string file = (dir.path / "projector.yaml").string();
        REQUIRE_MESSAGE(write_projector_calibration_yaml(file, c, &why), why);
        ProjectorCalibration back;
        REQUIRE_MESSAGE(read_projector_calibration_yaml(file, &back, &why), why);
        CHECK(back.projector_width == 640);
        CHECK(back.projector_height == 400);
        CHECK(cv::norm(back.projector_matrix - c.projector_matrix, cv::NORM_INF) < 1e-9);
        CHECK(cv::norm(back.T_proj_from_cam - c.T_proj_from_cam, cv::NORM_INF) < 1e-12);
        CHECK(back.camera.camera_matrix(1, 1) == doctest::Approx(c.camera.camera_matrix(1, 1)));
        CHECK(back.poses == c.poses);
        CHECK(back.corners_per_pose == c.corners_per_pose);
        CHECK(back.stereo_rms_px == doctest::Approx(c.stereo_rms_px));

        ocellus::SarGeometry g;
        REQUIRE_MESSAGE(ocellus::read_projector_calibration(file, &g, &why), why);
        CHECK(g.projector_width == 640);
        CHECK(g.projector_height == 400);
        CHECK(g.K_proj(0, 0) == doctest::Approx(K(0, 0)));
        CHECK(g.T_proj_from_cam.t[0] == doctest::Approx(c.T_proj_from_cam(0, 3)));
        CHECK(cv::norm(g.T_proj_from_cam.R - R, cv::NORM_INF) < 1e-12);
    }
}

TEST_CASE("what the calibration refuses, naming the pose or the image")
{
    const synth::ProjectorScene s = synth::default_projector_scene();
    const ProjectorCalibParams params = scene_params(s);
    const std::vector<cv::Mat>& patterns = rendered().patterns;
    std::string why;
    PoseCorners c;

    SUBCASE("a pose without the board")
    {
        synth::ProjectorScene away = s;
        away.poses[0].t_cam_from_board += cv::Vec3d(3.0, 0, 0); // out of the camera's view
        CHECK_FALSE(find_pose_corners("pose_07", synth::render_pose(away, 0, patterns), params, &c, &why));
        CHECK_MESSAGE(why == "pose_07: the chessboard (9x6 inner corners) was not found in the white image", why);
    }
    SUBCASE("a pose the projector does not light")
    {
        synth::ProjectorScene dark = s;
        dark.gain_grey = 20; // white - black below black_threshold everywhere
        CHECK_FALSE(find_pose_corners("pose_02", synth::render_pose(dark, 0, patterns), params, &c, &why));
        CHECK_MESSAGE(why.find("pose_02: 0 of 54 corners have projector coordinates (33 needed") == 0, why);
    }
    SUBCASE("a missing pattern image")
    {
        std::vector<cv::Mat> images = rendered().pose0;
        images.pop_back();
        CHECK_FALSE(find_pose_corners("pose_01", images, params, &c, &why));
        CHECK_MESSAGE(why == "pose_01: a 640x400 projector needs 40 images (white, black, Gray code), got 39", why);
    }
    SUBCASE("an image of another size")
    {
        std::vector<cv::Mat> images = rendered().pose0;
        cv::resize(images[7], images[7], cv::Size(320, 240));
        CHECK_FALSE(find_pose_corners("pose_04", images, params, &c, &why));
        CHECK_MESSAGE(why == "pose_04: image 7 is 320x240, image 0 is 640x480", why);
    }
    SUBCASE("poses of different camera sizes")
    {
        std::vector<PoseCorners> poses = scene_corners();
        poses[2].image_size = cv::Size(800, 600);
        ProjectorCalibration out;
        CHECK_FALSE(calibrate_projector(poses, params, nullptr, &out, &why));
        CHECK_MESSAGE(why == "pose_2: the images are 800x600, those of pose_0 640x480", why);
    }
    SUBCASE("too few poses")
    {
        const std::vector<PoseCorners> two(scene_corners().begin(), scene_corners().begin() + 2);
        ProjectorCalibration out;
        CHECK_FALSE(calibrate_projector(two, params, nullptr, &out, &why));
        CHECK_MESSAGE(why == "2 poses, the calibration needs at least 3 (the board at different angles)", why);
    }
}
