#include "rotation_set.h"

#include "calib/klt_tracks.h"

#include <sys/stat.h>

#include <opencv2/core.hpp>
#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>

#include <cmath>
#include <cstdio>
#include <limits>

namespace ocellus::calib::synth {

struct Rect3 {
    Eigen::Vector3d o; // corner
    Eigen::Vector3d u; // along the texture's columns, full width
    Eigen::Vector3d v; // along its rows, full height
    cv::Mat tex; // CV_32F
};

struct Scene {
    std::vector<Rect3> rects;
};

namespace {

constexpr const char* kTextureDir = "/usr/share/doc/opencv-doc/examples/data/";
constexpr int kFaceTexturePx = 1024;
constexpr double kPanelTextureScale = 1.2; // texels per image pixel at the panel's depth
constexpr double kDegToRad = M_PI / 180.0;
constexpr int kMarginPx = 4;
constexpr int kPanels = 3;
constexpr double kMaxRadius2 = 1.44; // normalised radius 1.2, beyond the image diagonal's 0.84 at k1 = -0.12

bool load_texture(const std::string& name, cv::Size size, cv::Mat* out, std::string* why)
{
    const cv::Mat img = cv::imread(texture_dir() + name, cv::IMREAD_GRAYSCALE);
    if (img.empty()) {
        *why = "cannot read texture " + texture_dir() + name;
        return false;
    }
    cv::Mat r;
    cv::resize(img, r, size, 0, 0, size.area() < img.size().area() ? cv::INTER_AREA : cv::INTER_CUBIC);
    r.convertTo(*out, CV_32F);
    return true;
}

bool make_scene(const SynthParams& p, Scene* s, std::string* why)
{
    const double D = p.far_depth_m;
    const cv::Size face(kFaceTexturePx, kFaceTexturePx);
    struct FaceDef {
        const char* tex;
        Eigen::Vector3d o, u, v;
    };
    const FaceDef faces[] = {
        {"graf1.png", {-D, -D, D}, {2 * D, 0, 0}, {0, 2 * D, 0}}, // front
        {"leuvenA.jpg", {D, -D, D}, {0, 0, -2 * D}, {0, 2 * D, 0}}, // right
        {"home.jpg", {-D, -D, -D}, {0, 0, 2 * D}, {0, 2 * D, 0}}, // left
        {"starry_night.jpg", {-D, -D, -D}, {2 * D, 0, 0}, {0, 0, 2 * D}}, // top
        {"aero1.jpg", {-D, D, D}, {2 * D, 0, 0}, {0, 0, -2 * D}}, // bottom
        {"fruits.jpg", {D, -D, -D}, {-2 * D, 0, 0}, {0, 2 * D, 0}}, // back
    };
    s->rects.clear();
    if (p.near_panels) {
        struct PanelDef {
            const char* tex;
            Eigen::Vector3d centre;
            double w, h;
        };
        const PanelDef panels[] = {
            {"baboon.jpg", {-0.35, 0.05, 1.0}, 0.40, 0.30},
            {"building.jpg", {0.40, -0.12, 1.4}, 0.50, 0.375},
            {"box_in_scene.png", {0.02, 0.30, 0.7}, 0.28, 0.21},
        };
        for (const PanelDef& pd : panels) {
            Rect3 r;
            r.o = pd.centre - Eigen::Vector3d(pd.w / 2, pd.h / 2, 0);
            r.u = {pd.w, 0, 0};
            r.v = {0, pd.h, 0};
            const double px_w = kPanelTextureScale * p.K_true.fx_px * pd.w / pd.centre.z();
            const cv::Size sz(static_cast<int>(px_w), static_cast<int>(px_w * pd.h / pd.w));
            if (!load_texture(pd.tex, sz, &r.tex, why)) {
                return false;
            }
            s->rects.push_back(r);
        }
    }
    for (const FaceDef& f : faces) {
        Rect3 r {f.o, f.u, f.v, {}};
        if (!load_texture(f.tex, face, &r.tex, why)) {
            return false;
        }
        s->rects.push_back(r);
    }
    return true;
}

// Nearest hit of the ray C + t d (t > 0): rectangle index and texture coordinates; -1 when none.
int intersect(const Scene& s, const Eigen::Vector3d& C, const Eigen::Vector3d& d, double* t_out, double* tu, double* tv)
{
    int best = -1;
    double best_t = std::numeric_limits<double>::infinity();
    for (std::size_t k = 0; k < s.rects.size(); ++k) {
        const Rect3& r = s.rects[k];
        const Eigen::Vector3d n = r.u.cross(r.v);
        const double dn = d.dot(n);
        if (std::abs(dn) < 1e-12) {
            continue;
        }
        const double t = (r.o - C).dot(n) / dn;
        if (!(t > 1e-9) || t >= best_t) {
            continue;
        }
        const Eigen::Vector3d q = C + t * d - r.o;
        const double a = q.dot(r.u) / r.u.squaredNorm();
        const double b = q.dot(r.v) / r.v.squaredNorm();
        if (a < 0 || a > 1 || b < 0 || b > 1) {
            continue;
        }
        best = static_cast<int>(k);
        best_t = t;
        *tu = a;
        *tv = b;
    }
    *t_out = best_t;
    return best;
}

float bilinear(const cv::Mat& tex, double x, double y)
{
    x = std::clamp(x, 0.0, tex.cols - 1.001);
    y = std::clamp(y, 0.0, tex.rows - 1.001);
    const int x0 = static_cast<int>(x);
    const int y0 = static_cast<int>(y);
    const auto ax = static_cast<float>(x - x0);
    const auto ay = static_cast<float>(y - y0);
    const float* r0 = tex.ptr<float>(y0);
    const float* r1 = tex.ptr<float>(y0 + 1);
    return (1 - ay) * ((1 - ax) * r0[x0] + ax * r0[x0 + 1]) + ay * ((1 - ax) * r1[x0] + ax * r1[x0 + 1]);
}

Eigen::Vector3d centre_of(const SynthParams& p, const Eigen::Quaterniond& q)
{
    return q.toRotationMatrix() * Eigen::Vector3d(0, 0, p.axis_offset_m);
}

RotationSet empty_set(const SynthParams& p)
{
    RotationSet set;
    set.image_width = p.width;
    set.image_height = p.height;
    set.q_world_from_camera = make_rotation_schedule(p.schedule);
    set.images = static_cast<int>(set.q_world_from_camera.size());
    return set;
}

} // namespace

std::string texture_dir()
{
    struct stat st { };
    const std::string probe = std::string(kTextureDir) + "graf1.png";
    return stat(probe.c_str(), &st) == 0 ? kTextureDir : "";
}

ViewRenderer::ViewRenderer() = default;
ViewRenderer::~ViewRenderer() = default;

bool ViewRenderer::configure(const SynthParams& p, std::string* why)
{
    if (texture_dir().empty()) {
        *why = "opencv-doc textures are not installed (" + std::string(kTextureDir) + ")";
        return false;
    }
    if (!p.K_true.valid(why)) {
        return false;
    }
    p_ = p;
    scene_ = std::make_unique<Scene>();
    if (!make_scene(p, scene_.get(), why)) {
        return false;
    }
    rays_.resize(static_cast<std::size_t>(p.width) * static_cast<std::size_t>(p.height));
    for (int v = 0; v < p.height; ++v) {
        for (int u = 0; u < p.width; ++u) {
            const cv::Point2d n = normalise_undistort(p.K_true, {static_cast<double>(u), static_cast<double>(v)});
            rays_[static_cast<std::size_t>(v * p.width + u)] = {n.x, n.y, 1.0};
        }
    }
    img_.create(p.height, p.width, CV_32F);
    noise_.create(p.height, p.width, CV_32F);
    return true;
}

void ViewRenderer::render(const Eigen::Matrix3d& R, const Eigen::Vector3d& C, std::uint64_t noise_seed, cv::Mat* grey)
{
    for (int v = 0; v < p_.height; ++v) {
        auto* row = img_.ptr<float>(v);
        for (int u = 0; u < p_.width; ++u) {
            const Eigen::Vector3d d = R * rays_[static_cast<std::size_t>(v * p_.width + u)];
            double t = 0;
            double a = 0;
            double b = 0;
            const int k = intersect(*scene_, C, d, &t, &a, &b);
            const cv::Mat& tex = scene_->rects[static_cast<std::size_t>(std::max(k, 0))].tex;
            row[u] = k < 0 ? 0.0f : bilinear(tex, a * (tex.cols - 1), b * (tex.rows - 1));
        }
    }
    cv::RNG rng(noise_seed);
    rng.fill(noise_, cv::RNG::NORMAL, 0.0, p_.image_noise_grey);
    cv::Mat(img_ + noise_).convertTo(*grey, CV_8U);
}

bool render_rotation_set(const SynthParams& p, SynthSet* out, std::string* why)
{
    if (!p.schedule.valid(why)) {
        return false;
    }
    ViewRenderer renderer;
    if (!renderer.configure(p, why)) {
        return false;
    }
    out->set = empty_set(p);
    out->images.clear();
    out->names.clear();
    KltTracker klt;
    if (!klt.configure(KltParams {}, p.width, p.height, why)) {
        return false;
    }
    for (int i = 0; i < out->set.images; ++i) {
        const Eigen::Quaterniond& q = out->set.q_world_from_camera[static_cast<std::size_t>(i)];
        cv::Mat grey;
        renderer.render(q.toRotationMatrix(), centre_of(p, q), p.seed * 1000 + static_cast<std::uint64_t>(i), &grey);
        if (!klt.add_image(grey, why)) {
            return false;
        }
        char name[32];
        std::snprintf(name, sizeof name, "view_%02d.png", i);
        out->names.emplace_back(name);
        out->images.push_back(grey);
    }
    out->set.tracks = klt.tracks();
    cv::RNG rng(p.seed * 7 + 3);
    for (PointTrack& t : out->set.tracks) {
        for (TrackObservation& o : t.obs) {
            o.px.x += rng.gaussian(p.feature_noise_px);
            o.px.y += rng.gaussian(p.feature_noise_px);
        }
    }
    return true;
}

RotationSet project_rotation_set(const SynthParams& p, int points)
{
    RotationSet set = empty_set(p);
    // Geometry only: the scene without textures.
    Scene scene;
    const double D = p.far_depth_m;
    const Eigen::Vector3d faces[][3] = {{{-D, -D, D}, {2 * D, 0, 0}, {0, 2 * D, 0}},
        {{D, -D, D}, {0, 0, -2 * D}, {0, 2 * D, 0}}, {{-D, -D, -D}, {0, 0, 2 * D}, {0, 2 * D, 0}},
        {{-D, -D, -D}, {2 * D, 0, 0}, {0, 0, 2 * D}}, {{-D, D, D}, {2 * D, 0, 0}, {0, 0, -2 * D}}};
    if (p.near_panels) {
        scene.rects.push_back({{-0.55, -0.10, 1.0}, {0.40, 0, 0}, {0, 0.30, 0}, {}});
        scene.rects.push_back({{0.15, -0.3075, 1.4}, {0.50, 0, 0}, {0, 0.375, 0}, {}});
        scene.rects.push_back({{-0.12, 0.195, 0.7}, {0.28, 0, 0}, {0, 0.21, 0}, {}});
    }
    for (const auto& f : faces) {
        scene.rects.push_back({f[0], f[1], f[2], {}});
    }
    cv::RNG rng(p.seed);
    const double yaw_max = (p.schedule.pan_max_deg + 30) * kDegToRad;
    const double pitch_max = (p.schedule.tilt_max_deg + 24) * kDegToRad;
    for (int n = 0; n < points; ++n) {
        // Half the points on the near panels (textured objects give many corners), half anywhere.
        double a = 0;
        double b = 0;
        Eigen::Vector3d P;
        if (p.near_panels && n % 2 == 1) {
            const Rect3& r = scene.rects[static_cast<std::size_t>(rng.uniform(0, kPanels))];
            P = r.o + rng.uniform(0.0, 1.0) * r.u + rng.uniform(0.0, 1.0) * r.v;
        } else {
            const double yaw = rng.uniform(-yaw_max, yaw_max);
            const double pitch = rng.uniform(-pitch_max, pitch_max);
            const Eigen::Vector3d d(std::sin(yaw) * std::cos(pitch), std::sin(pitch), std::cos(yaw) * std::cos(pitch));
            double t = 0;
            if (intersect(scene, Eigen::Vector3d::Zero(), d, &t, &a, &b) < 0) {
                continue;
            }
            P = t * d;
        }
        PointTrack tr;
        for (int i = 0; i < set.images; ++i) {
            const Eigen::Quaterniond& q = set.q_world_from_camera[static_cast<std::size_t>(i)];
            const Eigen::Vector3d C = centre_of(p, q);
            const Eigen::Vector3d pc = q.toRotationMatrix().transpose() * (P - C);
            if (pc.z() <= 0.1) {
                continue;
            }
            double tv = 0;
            intersect(scene, C, (P - C).normalized(), &tv, &a, &b);
            if (tv < (P - C).norm() - 1e-6) {
                continue; // occluded
            }
            const double xn = pc.x() / pc.z();
            const double yn = pc.y() / pc.z();
            if (xn * xn + yn * yn > kMaxRadius2) {
                continue; // beyond the image, where the radial model folds back
            }
            const cv::Point2d px = distort_project(p.K_true, {xn, yn});
            if (px.x < kMarginPx || px.y < kMarginPx || px.x > p.width - 1 - kMarginPx ||
                px.y > p.height - 1 - kMarginPx) {
                continue;
            }
            tr.obs.push_back({i, {px.x + rng.gaussian(p.feature_noise_px), px.y + rng.gaussian(p.feature_noise_px)}});
        }
        if (tr.obs.size() >= 2) {
            set.tracks.push_back(tr);
        }
    }
    return set;
}

bool write_rotation_set(const std::string& dir, const SynthParams& p, const SynthSet& s, std::string* why)
{
    std::vector<RotationEntry> entries;
    for (std::size_t i = 0; i < s.images.size(); ++i) {
        const std::string path = dir + "/" + s.names[i];
        if (!cv::imwrite(path, s.images[i])) {
            *why = path + ": cannot write";
            return false;
        }
        entries.push_back({s.names[i], s.set.q_world_from_camera[i]});
    }
    if (!write_rotations(dir + "/rotations.txt", entries, why)) {
        return false;
    }
    return write_calibration_yaml(dir + "/K_true.yml", to_calibration(p.K_true, p.width, p.height, 0.0), why);
}

} // namespace ocellus::calib::synth
