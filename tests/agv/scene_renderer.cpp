// Ray-cast synthetic stereo floor scenes; see scene_renderer.h.

#include "scene_renderer.h"

#include "agv/landmarks.h"

#include <algorithm>
#include <cmath>
#include <limits>

namespace ocellus::agv::sim {

namespace {

constexpr double kInf = std::numeric_limits<double>::infinity();
constexpr double kEps = 1e-9;
constexpr double kLandmarkPlaneTolerance_m = 0.005;
constexpr double kVisibleDisparityTolerance = 0.03;
constexpr int kPaintTexture = 6; // grey levels of texture left on paint, for the matcher

uint32_t hash3(int32_t x, int32_t y, int32_t z, uint32_t seed)
{
    uint32_t h = seed * 0x9E3779B9U;
    h ^= static_cast<uint32_t>(x) * 0x85EBCA6BU;
    h = (h << 13) | (h >> 19);
    h ^= static_cast<uint32_t>(y) * 0xC2B2AE35U;
    h = (h << 17) | (h >> 15);
    h ^= static_cast<uint32_t>(z) * 0x27D4EB2FU;
    h ^= h >> 16;
    h *= 0x7FEB352DU;
    h ^= h >> 15;
    h *= 0x846CA68BU;
    h ^= h >> 16;
    return h;
}

// Trilinear value noise in [-1, 1].
double value_noise(const cv::Vec3d& p, double cell_m, uint32_t seed)
{
    const double x = p[0] / cell_m;
    const double y = p[1] / cell_m;
    const double z = p[2] / cell_m;
    const double fx = std::floor(x);
    const double fy = std::floor(y);
    const double fz = std::floor(z);
    const auto ix = static_cast<int32_t>(fx);
    const auto iy = static_cast<int32_t>(fy);
    const auto iz = static_cast<int32_t>(fz);
    const double tx = x - fx;
    const double ty = y - fy;
    const double tz = z - fz;
    auto v = [&](int dx, int dy, int dz) {
        return static_cast<double>(hash3(ix + dx, iy + dy, iz + dz, seed) & 0xFFFFU) / 32767.5 - 1.0;
    };
    const double c00 = v(0, 0, 0) * (1 - tx) + v(1, 0, 0) * tx;
    const double c10 = v(0, 1, 0) * (1 - tx) + v(1, 1, 0) * tx;
    const double c01 = v(0, 0, 1) * (1 - tx) + v(1, 0, 1) * tx;
    const double c11 = v(0, 1, 1) * (1 - tx) + v(1, 1, 1) * tx;
    const double c0 = c00 * (1 - ty) + c10 * ty;
    const double c1 = c01 * (1 - ty) + c11 * ty;
    return c0 * (1 - tz) + c1 * tz;
}

double texture(const cv::Vec3d& p, uint32_t seed)
{
    return 0.5 * value_noise(p, 0.08, seed) + 0.35 * value_noise(p, 0.025, seed + 1)
        + 0.15 * value_noise(p, 0.01, seed + 2);
}

struct Axes {
    cv::Vec3d right;
    cv::Vec3d down;
    cv::Vec3d normal;
};

Axes landmark_axes(const MapLandmark& lm)
{
    const cv::Vec3d n(std::cos(lm.facing_yaw_rad), std::sin(lm.facing_yaw_rad), 0.0);
    Axes a;
    a.normal = lm.on_floor ? cv::Vec3d(0, 0, 1) : n;
    a.right = cv::Vec3d(-n[1], n[0], 0.0);
    a.down = lm.on_floor ? n : cv::Vec3d(0, 0, -1);
    return a;
}

int paint_at(const Scene& scene, const cv::Vec3d& q, bool floor_surface)
{
    const LandmarkDesign& d = scene.map.design;
    for (const MapLandmark& lm : scene.map.landmarks) {
        if (lm.on_floor != floor_surface) {
            continue;
        }
        const Axes a = landmark_axes(lm);
        const cv::Vec3d r = q - lm.position_m;
        if (!floor_surface && std::abs(r.dot(a.normal)) > kLandmarkPlaneTolerance_m) {
            continue;
        }
        const double s = (r.dot(a.right) + 0.5 * d.width_m) / d.width_m;
        const int paint = landmark_paint(d, lm.id, s, r.dot(a.down));
        if (paint >= 0) {
            return paint == 0 ? scene.landmark_dark : scene.landmark_bright;
        }
    }
    if (floor_surface) {
        for (const MapLine& l : scene.map.lines) {
            const double x0 = std::min(l.a_m[0], l.b_m[0]);
            const double x1 = std::max(l.a_m[0], l.b_m[0]);
            const double y0 = std::min(l.a_m[1], l.b_m[1]);
            const double y1 = std::max(l.a_m[1], l.b_m[1]);
            const double h = 0.5 * l.width_m;
            if (q[0] >= x0 - h && q[0] <= x1 + h && q[1] >= y0 - h && q[1] <= y1 + h) {
                return scene.line_level;
            }
        }
    }
    return -1;
}

struct Hit {
    double t = kInf;
    int id = kIdNone;
};

Hit trace(const Scene& scene, const cv::Vec3d& o, const cv::Vec3d& d)
{
    Hit h;
    if (d[2] < -kEps) {
        const double t = -o[2] / d[2];
        if (t > 0.0) {
            h = {t, kIdFloor};
        }
    }
    if (scene.walls) {
        double t = kInf;
        if (d[0] > kEps) {
            t = std::min(t, (scene.max_x_m - o[0]) / d[0]);
        } else if (d[0] < -kEps) {
            t = std::min(t, (scene.min_x_m - o[0]) / d[0]);
        }
        if (d[1] > kEps) {
            t = std::min(t, (scene.max_y_m - o[1]) / d[1]);
        } else if (d[1] < -kEps) {
            t = std::min(t, (scene.min_y_m - o[1]) / d[1]);
        }
        const double z = o[2] + t * d[2];
        if (t > 0.0 && t < h.t && z >= 0.0 && z <= scene.wall_height_m) {
            h = {t, kIdWall};
        }
    }
    for (std::size_t i = 0; i < scene.boxes.size(); ++i) {
        const SceneBox& b = scene.boxes[i];
        const double c = std::cos(b.yaw_rad);
        const double s = std::sin(b.yaw_rad);
        const double ox = o[0] - b.centre_m[0];
        const double oy = o[1] - b.centre_m[1];
        const double lo[3] = {c * ox + s * oy, -s * ox + c * oy, o[2]};
        const double ld[3] = {c * d[0] + s * d[1], -s * d[0] + c * d[1], d[2]};
        const double mn[3] = {-0.5 * b.size_m[0], -0.5 * b.size_m[1], 0.0};
        const double mx[3] = {0.5 * b.size_m[0], 0.5 * b.size_m[1], b.size_m[2]};
        double t0 = 0.0;
        double t1 = h.t;
        bool miss = false;
        for (int k = 0; k < 3 && !miss; ++k) {
            if (std::abs(ld[k]) < kEps) {
                miss = lo[k] < mn[k] || lo[k] > mx[k];
                continue;
            }
            double a = (mn[k] - lo[k]) / ld[k];
            double e = (mx[k] - lo[k]) / ld[k];
            if (a > e) {
                std::swap(a, e);
            }
            t0 = std::max(t0, a);
            t1 = std::min(t1, e);
            miss = t0 > t1;
        }
        if (!miss && t0 > 0.0 && t0 < h.t) {
            h = {t0, kIdFirstBox + static_cast<int>(i)};
        }
    }
    return h;
}

uint8_t shade(const Scene& scene, const cv::Vec3d& q, int id)
{
    double base = 0.0;
    int paint = -1;
    uint32_t seed = scene.seed;
    if (id == kIdFloor) {
        paint = paint_at(scene, q, true);
        base = scene.floor_brightness;
    } else if (id == kIdWall) {
        paint = paint_at(scene, q, false);
        base = scene.wall_brightness;
        seed += 101;
    } else if (id >= kIdFirstBox) {
        base = scene.boxes[static_cast<std::size_t>(id - kIdFirstBox)].brightness;
        seed += 211 + static_cast<uint32_t>(id);
    } else {
        return 0;
    }
    const double tex = texture(q, seed);
    const double v = paint >= 0 ? paint + kPaintTexture * tex : base + scene.texture_amplitude * tex;
    return static_cast<uint8_t>(std::clamp(std::lround(v), 0L, 255L));
}

} // namespace

MapLandmark wall_landmark(int id, double x_m, double y_m, double centre_height_m, double facing_yaw_rad)
{
    MapLandmark lm;
    lm.id = id;
    lm.position_m = cv::Vec3d(x_m, y_m, centre_height_m);
    lm.on_floor = false;
    lm.facing_yaw_rad = facing_yaw_rad;
    return lm;
}

MapLandmark floor_landmark(int id, double x_m, double y_m, double facing_yaw_rad)
{
    MapLandmark lm;
    lm.id = id;
    lm.position_m = cv::Vec3d(x_m, y_m, 0.0);
    lm.on_floor = true;
    lm.facing_yaw_rad = facing_yaw_rad;
    return lm;
}

void render(const Scene& scene, const StereoCamera& cam, const Pose2D& pose, bool with_right, RenderedPair* out)
{
    const int W = cam.width_px;
    const int H = cam.height_px;
    out->left.create(H, W, CV_8UC1);
    out->disparity_px.create(H, W, CV_32FC1);
    out->disparity_q4.create(H, W, CV_16SC1);
    out->valid.create(H, W, CV_8UC1);
    out->object_id.create(H, W, CV_32SC1);
    if (with_right) {
        out->right.create(H, W, CV_8UC1);
    } else {
        out->right.release();
    }
    const cv::Matx33d R_vehicle_from_cam = cam.R_cam_from_vehicle().t();
    const double c = std::cos(pose.yaw_rad);
    const double s = std::sin(pose.yaw_rad);
    const cv::Matx33d R_map_from_vehicle(c, -s, 0, s, c, 0, 0, 0, 1);
    const cv::Matx33d R = R_map_from_vehicle * R_vehicle_from_cam;
    const cv::Vec3d o_left(pose.x_m, pose.y_m, cam.height_m);
    const cv::Vec3d x_axis = R * cv::Vec3d(1, 0, 0);
    const cv::Vec3d o_right = o_left + cam.baseline_m * x_axis;
    const double fb = cam.f_px * cam.baseline_m;
    for (int v = 0; v < H; ++v) {
        uint8_t* L = out->left.ptr<uint8_t>(v);
        uint8_t* Rr = with_right ? out->right.ptr<uint8_t>(v) : nullptr;
        float* D = out->disparity_px.ptr<float>(v);
        int16_t* D16 = out->disparity_q4.ptr<int16_t>(v);
        uint8_t* ok = out->valid.ptr<uint8_t>(v);
        int32_t* id = out->object_id.ptr<int32_t>(v);
        for (int u = 0; u < W; ++u) {
            const cv::Vec3d d = R * cv::Vec3d((u - cam.cx_px) / cam.f_px, (v - cam.cy_px) / cam.f_px, 1.0);
            const Hit h = trace(scene, o_left, d);
            id[u] = h.id;
            if (h.id == kIdNone) {
                L[u] = 0;
                D[u] = 0.0F;
                D16[u] = -16;
                ok[u] = 0;
            } else {
                L[u] = shade(scene, o_left + h.t * d, h.id);
                const double disp = fb / h.t; // t is the camera depth: d has unit z in the camera frame
                D[u] = static_cast<float>(disp);
                D16[u] = static_cast<int16_t>(std::min(32767L, std::lround(disp * 16.0)));
                ok[u] = 1;
            }
            if (Rr) {
                const Hit hr = trace(scene, o_right, d);
                Rr[u] = hr.id == kIdNone ? 0 : shade(scene, o_right + hr.t * d, hr.id);
            }
        }
    }
}

bool landmark_visible(const Scene& scene, const StereoCamera& cam, const Pose2D& pose, const MapLandmark& lm,
    const RenderedPair& rendered, cv::Point2d* pixel)
{
    auto project = [&](const cv::Vec3d& p_map, cv::Point2d* px, double* depth) {
        const cv::Vec2d pv = pose.to_vehicle({p_map[0], p_map[1]});
        const cv::Vec3d pc = cam.vehicle_to_cam({pv[0], pv[1], p_map[2]});
        if (pc[2] <= 0.05) {
            return false;
        }
        *px = {cam.f_px * pc[0] / pc[2] + cam.cx_px, cam.f_px * pc[1] / pc[2] + cam.cy_px};
        *depth = pc[2];
        return px->x >= 0 && px->y >= 0 && px->x < cam.width_px && px->y < cam.height_px;
    };
    const LandmarkDesign& d = scene.map.design;
    const Axes a = landmark_axes(lm);
    // Facing the camera at all?
    const cv::Vec3d to_cam = cv::Vec3d(pose.x_m, pose.y_m, cam.height_m) - lm.position_m;
    if (to_cam.dot(a.normal) <= 0.0) {
        return false;
    }
    const double top = -0.5 * d.pattern_height_m;
    const double bottom = 0.5 * d.pattern_height_m + d.code_height_m;
    for (double sx : {-0.5, 0.5}) {
        for (double ty : {top, bottom}) {
            cv::Point2d px;
            double z = 0.0;
            if (!project(lm.position_m + sx * d.width_m * a.right + ty * a.down, &px, &z)) {
                return false;
            }
        }
    }
    cv::Point2d px;
    double z = 0.0;
    if (!project(lm.position_m, &px, &z)) {
        return false;
    }
    const float disp = rendered.disparity_px.at<float>(static_cast<int>(px.y), static_cast<int>(px.x));
    if (std::abs(disp - cam.disparity_px(z)) > kVisibleDisparityTolerance * cam.disparity_px(z)) {
        return false;
    }
    if (pixel) {
        *pixel = px;
    }
    return true;
}

} // namespace ocellus::agv::sim
