#include "calib/projector_scene.h"

#include <opencv2/core.hpp>
#include <opencv2/imgproc.hpp>

#include <cmath>
#include <numbers>

namespace ocellus::calib::synth {

namespace {

constexpr double kDegToRad = std::numbers::pi / 180.0;
constexpr double kBlackAlbedo = 0.2;
constexpr double kWhiteAlbedo = 0.9;
constexpr double kBackgroundAlbedo = 0.05; // lit by the ambient term only
constexpr int kSubsamples = 3; // per side, for the albedo
constexpr float kUnlit = -1e4f; // a projector coordinate outside every image
constexpr double kGrey = 255.0;
constexpr double kProjectorBaselineM = 0.20;
constexpr double kProjectorToeInDeg = 8.0;
constexpr std::uint64_t kPoseSeedStride = 1000;

cv::Matx33d rot_x(double deg)
{
    const double c = std::cos(deg * kDegToRad);
    const double s = std::sin(deg * kDegToRad);
    return {1, 0, 0, 0, c, -s, 0, s, c};
}

cv::Matx33d rot_y(double deg)
{
    const double c = std::cos(deg * kDegToRad);
    const double s = std::sin(deg * kDegToRad);
    return {c, 0, s, 0, 1, 0, -s, 0, c};
}

cv::Matx33d rot_z(double deg)
{
    const double c = std::cos(deg * kDegToRad);
    const double s = std::sin(deg * kDegToRad);
    return {c, -s, 0, s, c, 0, 0, 0, 1};
}

cv::Point2d project(const cv::Matx33d& K, const cv::Vec3d& p)
{
    const cv::Vec3d q = K * p;
    return {q[0] / q[2], q[1] / q[2]};
}

} // namespace

ProjectorScene default_projector_scene()
{
    ProjectorScene s;
    // The projector 20 cm to the camera's right (+x), its axis turned 8 degrees toward the camera's axis.
    const cv::Matx33d R_cam_from_proj = rot_y(-kProjectorToeInDeg);
    const cv::Vec3d centre_proj_in_cam(kProjectorBaselineM, 0, 0);
    s.R_proj_from_cam = R_cam_from_proj.t();
    s.t_proj_from_cam = -(s.R_proj_from_cam * centre_proj_in_cam);
    // The board's centre at `centre`, tilted about x then y (and a small roll), facing the camera.
    struct Tilt {
        double x_deg, y_deg, z_deg;
        cv::Vec3d centre;
    };
    const Tilt tilts[] = {
        {22, 0, 3, {0.05, 0.01, 0.7}},
        {-20, 5, -4, {0.07, -0.01, 0.9}},
        {3, 25, 2, {0.04, 0.0, 0.75}},
        {-5, -22, -3, {0.08, 0.02, 1.0}},
        {15, 15, 6, {0.05, -0.02, 0.62}},
        {-12, -14, -6, {0.07, 0.01, 1.15}},
    };
    const cv::Vec3d half_board(s.square_m * (s.inner_corners.width - 1) / 2,
        s.square_m * (s.inner_corners.height - 1) / 2, 0);
    for (const Tilt& t : tilts) {
        BoardPose p;
        p.R_cam_from_board = rot_y(t.y_deg) * rot_x(t.x_deg) * rot_z(t.z_deg);
        p.t_cam_from_board = t.centre - p.R_cam_from_board * half_board;
        s.poses.push_back(p);
    }
    return s;
}

cv::Point3d board_corner(const ProjectorScene& scene, int index)
{
    const int c = index % scene.inner_corners.width;
    const int r = index / scene.inner_corners.width;
    return {c * scene.square_m, r * scene.square_m, 0};
}

cv::Point2d project_to_camera(const ProjectorScene& scene, int pose, const cv::Point3d& b)
{
    const BoardPose& p = scene.poses[static_cast<std::size_t>(pose)];
    return project(scene.K_cam, p.R_cam_from_board * cv::Vec3d(b) + p.t_cam_from_board);
}

cv::Point2d project_to_projector(const ProjectorScene& scene, int pose, const cv::Point3d& b)
{
    const BoardPose& p = scene.poses[static_cast<std::size_t>(pose)];
    const cv::Vec3d in_cam = p.R_cam_from_board * cv::Vec3d(b) + p.t_cam_from_board;
    return project(scene.K_proj, scene.R_proj_from_cam * in_cam + scene.t_proj_from_cam);
}

PoseRenderer::PoseRenderer(const ProjectorScene& scene, int pose) : scene_(scene), pose_(pose)
{
    // The board plane seen by the camera and the projector: homographies of board coordinates (x, y, 1).
    const BoardPose& p = scene.poses[static_cast<std::size_t>(pose)];
    const cv::Matx33d& R = p.R_cam_from_board;
    const cv::Matx33d cam_from_board =
        scene.K_cam * cv::Matx33d(R(0, 0), R(0, 1), p.t_cam_from_board[0], R(1, 0), R(1, 1), p.t_cam_from_board[1],
                          R(2, 0), R(2, 1), p.t_cam_from_board[2]);
    const cv::Matx33d board_from_cam = cam_from_board.inv();
    const cv::Matx33d Rp = scene.R_proj_from_cam * R;
    const cv::Vec3d tp = scene.R_proj_from_cam * p.t_cam_from_board + scene.t_proj_from_cam;
    const cv::Matx33d proj_from_board =
        scene.K_proj * cv::Matx33d(Rp(0, 0), Rp(0, 1), tp[0], Rp(1, 0), Rp(1, 1), tp[1], Rp(2, 0), Rp(2, 1), tp[2]);
    const double* H = board_from_cam.val; // plain arrays: the loops below run per sub-pixel sample
    const double* P = proj_from_board.val;
    const double x_min = -scene.square_m - scene.margin_m;
    const double x_max = scene.square_m * scene.inner_corners.width + scene.margin_m;
    const double y_min = -scene.square_m - scene.margin_m;
    const double y_max = scene.square_m * scene.inner_corners.height + scene.margin_m;
    // The board point a camera pixel position sees; false off the board (or behind the camera).
    const auto on_board = [&](double u, double v, double* bx, double* by) {
        const double w = H[6] * u + H[7] * v + H[8];
        if (w <= 0) { // the depth is 1 / w
            return false;
        }
        *bx = (H[0] * u + H[1] * v + H[2]) / w;
        *by = (H[3] * u + H[4] * v + H[5]) / w;
        return *bx >= x_min && *bx <= x_max && *by >= y_min && *by <= y_max;
    };
    const cv::Size size = scene.camera_size;
    map_x_.create(size, CV_32F);
    map_y_.create(size, CV_32F);
    albedo_.create(size, CV_32F);
    for (int y = 0; y < size.height; ++y) {
        auto* albedo_row = albedo_.ptr<float>(y);
        auto* map_x_row = map_x_.ptr<float>(y);
        auto* map_y_row = map_y_.ptr<float>(y);
        for (int x = 0; x < size.width; ++x) {
            double albedo = 0;
            double bx = 0;
            double by = 0;
            for (int sy = 0; sy < kSubsamples; ++sy) {
                for (int sx = 0; sx < kSubsamples; ++sx) {
                    const double u = x + (sx + 0.5) / kSubsamples - 0.5;
                    const double v = y + (sy + 0.5) / kSubsamples - 0.5;
                    if (!on_board(u, v, &bx, &by)) {
                        albedo += kBackgroundAlbedo;
                        continue;
                    }
                    const int col = static_cast<int>(std::floor(bx / scene.square_m)) + 1;
                    const int row = static_cast<int>(std::floor(by / scene.square_m)) + 1;
                    const bool inside = col >= 0 && col <= scene.inner_corners.width && row >= 0 &&
                        row <= scene.inner_corners.height;
                    albedo += inside && (col + row) % 2 == 0 ? kBlackAlbedo : kWhiteAlbedo;
                }
            }
            albedo_row[x] = static_cast<float>(albedo / (kSubsamples * kSubsamples));
            map_x_row[x] = kUnlit;
            map_y_row[x] = kUnlit;
            if (on_board(x, y, &bx, &by)) {
                const double pz = P[6] * bx + P[7] * by + P[8]; // the depth in the projector
                if (pz > 0) {
                    map_x_row[x] = static_cast<float>((P[0] * bx + P[1] * by + P[2]) / pz);
                    map_y_row[x] = static_cast<float>((P[3] * bx + P[4] * by + P[5]) / pz);
                }
            }
        }
    }
    cv::convertMaps(map_x_, map_y_, fixed_map_xy_, fixed_map_frac_, CV_16SC2); // remap() is faster on these
}

cv::Mat PoseRenderer::render(const cv::Mat& projected, int image_index) const
{
    cv::Mat projected_f;
    projected.convertTo(projected_f, CV_32F, scene_.gain_grey / kGrey, scene_.ambient_grey);
    cv::Mat light;
    cv::remap(projected_f, light, fixed_map_xy_, fixed_map_frac_, cv::INTER_LINEAR, cv::BORDER_CONSTANT,
        cv::Scalar(scene_.ambient_grey));
    cv::Mat intensity = albedo_.mul(light);
    cv::Mat noise(intensity.size(), CV_32F);
    cv::RNG rng(scene_.seed + static_cast<std::uint64_t>(pose_) * kPoseSeedStride + static_cast<std::uint64_t>(image_index));
    rng.fill(noise, cv::RNG::NORMAL, 0.0, scene_.noise_grey);
    intensity += noise;
    cv::Mat out;
    intensity.convertTo(out, CV_8U);
    return out;
}

std::vector<cv::Mat> render_pose(const ProjectorScene& scene, int pose, const std::vector<cv::Mat>& patterns)
{
    const PoseRenderer renderer(scene, pose);
    std::vector<cv::Mat> out;
    out.reserve(patterns.size());
    for (std::size_t i = 0; i < patterns.size(); ++i) {
        out.push_back(renderer.render(patterns[i], static_cast<int>(i)));
    }
    return out;
}

} // namespace ocellus::calib::synth
