// Simulated office for the stereo SLAM; see slam_sim.h.

#include "slam_sim.h"

#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>
#include <toml++/toml.h>

#include <cmath>
#include <fstream>
#include <numbers>
#include <random>
#include <sstream>

namespace ocellus::slam::sim {

namespace {

constexpr const char* kTextures[] = {
    "graf1.png", "building.jpg", "fruits.jpg", "board.jpg", "home.jpg", "baboon.jpg", "box_in_scene.png", "aero3.jpg"};
constexpr int kPyramidLevels = 5;
constexpr double kMinDepthM = 0.3;
constexpr int kBorderPx = 8;
constexpr double kMinFeatureDistancePx = 12.0;
constexpr uint8_t kFloorGrey = 60;
constexpr uint8_t kCeilingGrey = 190;
constexpr double kPhantomVisibleFraction = 0.1; // frames in which a phantom's patch looks uniform
constexpr double kPhantomFarRatio = 0.4; // disparity of the far surface behind a phantom corner

bool fail(std::string* why, const std::string& m)
{
    if (why) {
        *why = m;
    }
    return false;
}

struct WorldPoint {
    Vec3 p;
    int wall = 0;
};

double cross2(const Eigen::Vector2d& a, const Eigen::Vector2d& b)
{
    return a.x() * b.y() - a.y() * b.x();
}

} // namespace

bool SimParams::valid(std::string* why) const
{
    if (width < 64 || height < 48 || !(hfov_deg > 10 && hfov_deg < 170)) {
        return fail(why, "sim: width >= 64, height >= 48, hfov_deg in (10, 170)");
    }
    if (!(baseline_m > 0) || !(camera_height_m > 0) || camera_height_m >= wall_height_m) {
        return fail(why, "sim: baseline_m > 0 and 0 < camera_height_m < wall_height_m");
    }
    if (!(corridor_m > 2 * corner_radius_m) || !(corner_radius_m > 0) || room_x_m <= 2 * corridor_m + 1 ||
        room_y_m <= 2 * corridor_m + 1) {
        return fail(why, "sim: the room must hold the office block, corridor_m > 2 corner_radius_m > 0");
    }
    if (!(speed_mps > 0) || !(rate_hz > 0) || !(loops > 0) || loops > 10) {
        return fail(why, "sim: speed_mps, rate_hz > 0, loops in (0, 10]");
    }
    if (!(odo_sigma_v_mps >= 0) || !(odo_sigma_omega_radps >= 0) || !(sigma_u_px >= 0) || !(sigma_v_px >= 0) ||
        !(sigma_d_px >= 0) || !(patch_sigma_d_px >= 0) || !(image_noise_grey >= 0)) {
        return fail(why, "sim: noise sigmas must be >= 0");
    }
    if (features < 1 || features > 500 || !(points_per_m2 > 0) || !(max_range_m > 1) || !(texture_px_per_m > 1)) {
        return fail(why, "sim: features 1..500, points_per_m2 > 0, max_range_m > 1, texture_px_per_m > 1");
    }
    for (double f : {track_loss, mismatch_fraction, gross_fraction, phantom_fraction}) {
        if (!(f >= 0 && f <= 1)) {
            return fail(why, "sim: track_loss and the *_fraction keys must be in [0, 1]");
        }
    }
    if (!(mismatch_min_px <= mismatch_max_px) || !(gross_min_px <= gross_max_px)) {
        return fail(why, "sim: *_min_px must not exceed *_max_px");
    }
    return true;
}

bool load_sim_params(const std::string& path, SimParams* out, std::string* why)
{
    std::ifstream in(path);
    if (!in) {
        return fail(why, path + ": cannot open");
    }
    std::stringstream ss;
    ss << in.rdbuf();
    toml::table root;
    try {
        root = toml::parse(ss.str(), std::string_view(path));
    } catch (const toml::parse_error& e) {
        return fail(why, path + ":" + std::to_string(e.source().begin.line) + ": " + std::string(e.description()));
    }
    SimParams p;
    struct Num {
        const char* key;
        double* d;
        int* i;
    };
    double seed = p.seed;
    const Num nums[] = {{"seed", &seed, nullptr}, {"width", nullptr, &p.width}, {"height", nullptr, &p.height},
        {"hfov_deg", &p.hfov_deg, nullptr}, {"baseline_m", &p.baseline_m, nullptr},
        {"camera_forward_m", &p.camera_forward_m, nullptr}, {"camera_height_m", &p.camera_height_m, nullptr},
        {"room_x_m", &p.room_x_m, nullptr}, {"room_y_m", &p.room_y_m, nullptr}, {"corridor_m", &p.corridor_m, nullptr},
        {"wall_height_m", &p.wall_height_m, nullptr}, {"texture_px_per_m", &p.texture_px_per_m, nullptr},
        {"speed_mps", &p.speed_mps, nullptr}, {"rate_hz", &p.rate_hz, nullptr}, {"loops", &p.loops, nullptr},
        {"corner_radius_m", &p.corner_radius_m, nullptr}, {"odo_sigma_v_mps", &p.odo_sigma_v_mps, nullptr},
        {"odo_sigma_omega_radps", &p.odo_sigma_omega_radps, nullptr}, {"features", nullptr, &p.features},
        {"points_per_m2", &p.points_per_m2, nullptr}, {"max_range_m", &p.max_range_m, nullptr},
        {"track_loss", &p.track_loss, nullptr}, {"sigma_u_px", &p.sigma_u_px, nullptr},
        {"sigma_v_px", &p.sigma_v_px, nullptr}, {"sigma_d_px", &p.sigma_d_px, nullptr},
        {"patch_sigma_d_px", &p.patch_sigma_d_px, nullptr}, {"mismatch_fraction", &p.mismatch_fraction, nullptr},
        {"mismatch_min_px", &p.mismatch_min_px, nullptr}, {"mismatch_max_px", &p.mismatch_max_px, nullptr},
        {"gross_fraction", &p.gross_fraction, nullptr}, {"gross_min_px", &p.gross_min_px, nullptr},
        {"gross_max_px", &p.gross_max_px, nullptr}, {"phantom_fraction", &p.phantom_fraction, nullptr},
        {"image_noise_grey", &p.image_noise_grey, nullptr}};
    for (const auto& [key, node] : root) {
        const std::string k(key.str());
        const int line = static_cast<int>(node.source().begin.line);
        if (k == "texture_dir") {
            const auto s = node.value<std::string>();
            if (!s) {
                return fail(why, path + ":" + std::to_string(line) + ": texture_dir wants a string");
            }
            p.texture_dir = *s;
            continue;
        }
        bool known = false;
        for (const Num& n : nums) {
            if (k != n.key) {
                continue;
            }
            known = true;
            const auto v = node.value<double>();
            if (!v) {
                return fail(why, path + ":" + std::to_string(line) + ": " + k + " wants a number");
            }
            if (n.d) {
                *n.d = *v;
            } else {
                if (*v != std::floor(*v)) {
                    return fail(why, path + ":" + std::to_string(line) + ": " + k + " wants an integer");
                }
                *n.i = static_cast<int>(*v);
            }
        }
        if (!known) {
            return fail(why, path + ":" + std::to_string(line) + ": unknown key " + k);
        }
    }
    if (!(seed >= 0 && seed < 4294967296.0)) {
        return fail(why, path + ": seed must be a 32-bit unsigned integer");
    }
    p.seed = static_cast<uint32_t>(seed);
    if (!p.valid(why)) {
        *why = path + ": " + *why;
        return false;
    }
    *out = p;
    return true;
}

int64_t SlamSim::t_ns(int k) const
{
    constexpr int64_t kStart = 1'700'000'000'000'000'000;
    return kStart + static_cast<int64_t>(std::llround(k * 1e9 / params_.rate_hz));
}

StereoCamera SlamSim::camera() const
{
    StereoCamera c;
    c.f_px = f_px_;
    c.cx_px = (params_.width - 1) / 2.0;
    c.cy_px = (params_.height - 1) / 2.0;
    c.baseline_m = params_.baseline_m;
    c.t_robot_cam_m = Vec3(params_.camera_forward_m, 0, params_.camera_height_m);
    return c;
}

bool SlamSim::cast(const Eigen::Vector2d& p, const Eigen::Vector2d& dir, int skip_wall, double* t_out, int* wall_out,
    double* s_out) const
{
    double best = std::numeric_limits<double>::infinity();
    int best_wall = -1;
    double best_s = 0;
    for (std::size_t w = 0; w < walls_.size(); ++w) {
        if (static_cast<int>(w) == skip_wall) {
            continue;
        }
        const Eigen::Vector2d e = walls_[w].b - walls_[w].a;
        const double den = cross2(dir, e);
        if (std::abs(den) < 1e-12) {
            continue;
        }
        const Eigen::Vector2d q = walls_[w].a - p;
        const double t = cross2(q, e) / den;
        const double u = cross2(q, dir) / den;
        if (t > 1e-9 && u >= 0 && u <= 1 && t < best) {
            best = t;
            best_wall = static_cast<int>(w);
            best_s = u * e.norm();
        }
    }
    if (best_wall < 0) {
        return false;
    }
    *t_out = best;
    *wall_out = best_wall;
    *s_out = best_s;
    return true;
}

bool SlamSim::build(const SimParams& params, std::string* why)
{
    if (!params.valid(why)) {
        return false;
    }
    params_ = params;
    f_px_ = (params.width / 2.0) / std::tan(params.hfov_deg * std::numbers::pi / 360.0);
    textures_.clear();
    for (const char* name : kTextures) {
        const std::string path = params.texture_dir + "/" + name;
        cv::Mat t = cv::imread(path, cv::IMREAD_GRAYSCALE);
        if (t.empty()) {
            return fail(why, "sim: cannot read texture " + path);
        }
        std::vector<cv::Mat> pyr {t};
        for (int l = 1; l < kPyramidLevels; ++l) {
            cv::Mat d;
            cv::pyrDown(pyr.back(), d);
            pyr.push_back(d);
        }
        textures_.push_back(std::move(pyr));
    }
    const double X = params.room_x_m;
    const double Y = params.room_y_m;
    const double c = params.corridor_m;
    const Eigen::Vector2d outer[4] = {{0, 0}, {X, 0}, {X, Y}, {0, Y}};
    const Eigen::Vector2d inner[4] = {{c, c}, {X - c, c}, {X - c, Y - c}, {c, Y - c}};
    walls_.clear();
    for (int i = 0; i < 4; ++i) {
        walls_.push_back({outer[i], outer[(i + 1) % 4], i % static_cast<int>(textures_.size())});
        walls_.push_back({inner[i], inner[(i + 1) % 4], (4 + i) % static_cast<int>(textures_.size())});
    }
    std::mt19937 rng(params.seed);
    std::uniform_real_distribution<double> uni(0.0, 1.0);
    std::normal_distribution<double> gauss(0.0, 1.0);
    // Points on the walls.
    std::vector<WorldPoint> points;
    for (std::size_t w = 0; w < walls_.size(); ++w) {
        const Eigen::Vector2d e = walls_[w].b - walls_[w].a;
        const int n = static_cast<int>(params.points_per_m2 * e.norm() * params.wall_height_m);
        for (int i = 0; i < n; ++i) {
            const Eigen::Vector2d xy = walls_[w].a + uni(rng) * e;
            points.push_back(
                {Vec3(xy.x(), xy.y(), 0.1 + uni(rng) * (params.wall_height_m - 0.2)), static_cast<int>(w)});
        }
    }
    // The path: the corridor's centre line with rounded corners, anticlockwise.
    const double r = params.corner_radius_m;
    const double lx = X - c - 2 * r;
    const double ly = Y - c - 2 * r;
    struct Segment {
        double length_m;
        double curvature;
    };
    const Segment lap[8] = {{lx, 0}, {std::numbers::pi / 2 * r, 1 / r}, {ly, 0}, {std::numbers::pi / 2 * r, 1 / r},
        {lx, 0}, {std::numbers::pi / 2 * r, 1 / r}, {ly, 0}, {std::numbers::pi / 2 * r, 1 / r}};
    double lap_m = 0;
    for (const Segment& s : lap) {
        lap_m += s.length_m;
    }
    const double step_m = params.speed_mps / params.rate_hz;
    const int steps = static_cast<int>(params.loops * lap_m / step_m);
    truth_.assign(1, Vec3(c / 2 + r, c / 2, 0));
    odometry_.assign(1, OdometrySample {});
    const double dt = dt_s();
    double along = 0;
    for (int k = 1; k <= steps; ++k) {
        double pos = std::fmod(along + step_m / 2, lap_m);
        double kappa = 0;
        for (const Segment& s : lap) {
            if (pos < s.length_m) {
                kappa = s.curvature;
                break;
            }
            pos -= s.length_m;
        }
        const double v = params.speed_mps;
        const double om = v * kappa;
        truth_.push_back(motion(truth_.back(), v, om, dt));
        OdometrySample o;
        o.t_ns = t_ns(k);
        o.v_mps = v + params.odo_sigma_v_mps * gauss(rng);
        o.omega_radps = om + params.odo_sigma_omega_radps * gauss(rng);
        odometry_.push_back(o);
        along += step_m;
    }
    odometry_[0].t_ns = t_ns(0);
    // Feature tracks.
    struct Active {
        int point;
        int64_t id;
        int mismatch_from; // frame from which the disparity is locked onto a wrong match; -1 never
        double mismatch_px;
        bool phantom;
        double phase;
    };
    const StereoCamera cam = camera();
    const double fb = cam.f_px * cam.baseline_m;
    auto project = [&](const Vec3& pose, const WorldPoint& wp, Vec3* uvd) {
        const Eigen::Vector2d fwd(std::cos(pose.z()), std::sin(pose.z()));
        const Eigen::Vector2d right(std::sin(pose.z()), -std::cos(pose.z()));
        const Eigen::Vector2d cpos = pose.head<2>() + params.camera_forward_m * fwd;
        const Eigen::Vector2d rel = wp.p.head<2>() - cpos;
        const double Z = rel.dot(fwd);
        if (Z < kMinDepthM || rel.norm() > params.max_range_m) {
            return false;
        }
        const double u = cam.cx_px + cam.f_px * rel.dot(right) / Z;
        const double v = cam.cy_px + cam.f_px * (params.camera_height_m - wp.p.z()) / Z;
        if (u < kBorderPx || v < kBorderPx || u > params.width - 1 - kBorderPx || v > params.height - 1 - kBorderPx) {
            return false;
        }
        double t = 0;
        int w = 0;
        double s = 0;
        if (cast(cpos, rel, wp.wall, &t, &w, &s) && t < 1.0 - 1e-6) {
            return false; // occluded
        }
        *uvd = Vec3(u, v, fb / Z);
        return true;
    };
    std::vector<Active> active;
    int64_t next_id = 1;
    features_.assign(truth_.size(), {});
    std::vector<Vec3> uvds;
    std::vector<int> candidates;
    for (std::size_t k = 0; k < truth_.size(); ++k) {
        const Vec3& pose = truth_[k];
        std::vector<Active> kept;
        uvds.clear();
        for (const Active& a : active) {
            Vec3 uvd;
            if (project(pose, points[static_cast<std::size_t>(a.point)], &uvd) && uni(rng) >= params.track_loss) {
                kept.push_back(a);
                uvds.push_back(uvd);
            }
        }
        candidates.clear();
        for (std::size_t i = 0; i < points.size(); ++i) {
            candidates.push_back(static_cast<int>(i));
        }
        std::shuffle(candidates.begin(), candidates.end(), rng);
        for (const int i : candidates) {
            if (static_cast<int>(kept.size()) >= params.features) {
                break;
            }
            Vec3 uvd;
            if (!project(pose, points[static_cast<std::size_t>(i)], &uvd)) {
                continue;
            }
            bool clash = false;
            for (std::size_t j = 0; j < kept.size() && !clash; ++j) {
                clash = kept[j].point == i || (uvds[j].head<2>() - uvd.head<2>()).norm() < kMinFeatureDistancePx;
            }
            if (clash) {
                continue;
            }
            Active a {i, next_id++, -1, 0.0, false, 0.0};
            if (uni(rng) < params.phantom_fraction) {
                a.phantom = true;
                a.phase = uni(rng) * 2 * std::numbers::pi;
            } else if (uni(rng) < params.mismatch_fraction) {
                a.mismatch_from = static_cast<int>(k) + static_cast<int>(uni(rng) * 10);
                a.mismatch_px = (uni(rng) < 0.5 ? -1 : 1) *
                    (params.mismatch_min_px + uni(rng) * (params.mismatch_max_px - params.mismatch_min_px));
            }
            kept.push_back(a);
            uvds.push_back(uvd);
        }
        active = kept;
        std::vector<StereoFeature>& out = features_[k];
        for (std::size_t j = 0; j < active.size(); ++j) {
            const Active& a = active[j];
            const Vec3& uvd = uvds[j];
            StereoFeature f;
            f.track_id = a.id;
            f.u_px = static_cast<float>(uvd(0) + params.sigma_u_px * gauss(rng));
            f.v_px = static_cast<float>(uvd(1) + params.sigma_v_px * gauss(rng));
            double d = uvd(2) + params.sigma_d_px * gauss(rng);
            bool discontinuity = false;
            if (a.phantom) {
                d = uvd(2) * (1.0 + 0.3 * std::sin(a.phase + 0.2 * static_cast<double>(k)));
                discontinuity = uni(rng) >= kPhantomVisibleFraction;
            } else if (a.mismatch_from >= 0 && static_cast<int>(k) >= a.mismatch_from) {
                d += a.mismatch_px;
            }
            if (uni(rng) < params.gross_fraction) {
                d += (uni(rng) < 0.5 ? -1 : 1) *
                    (params.gross_min_px + uni(rng) * (params.gross_max_px - params.gross_min_px));
            }
            // The 3x3 patch: nine disparities around d (a discontinuity puts four on the far surface).
            double sum = 0;
            double sum2 = 0;
            bool invalid = false;
            for (int i = 0; i < 9; ++i) {
                const double di =
                    (discontinuity && i < 4 ? d * kPhantomFarRatio : d) + params.patch_sigma_d_px * gauss(rng);
                invalid = invalid || di <= 0;
                const double z = fb / std::max(di, 1e-3);
                sum += z;
                sum2 += z * z;
            }
            const double mean = sum / 9;
            f.d_px = static_cast<float>(d);
            f.depth_std_m = invalid ? std::numeric_limits<float>::infinity()
                                    : static_cast<float>(std::sqrt(std::max(0.0, sum2 / 9 - mean * mean)));
            out.push_back(f);
        }
    }
    return true;
}

void SlamSim::render_view(const Vec3& pose, double lateral_m, const cv::Rect& rect, cv::Mat* out) const
{
    out->create(rect.height, rect.width, CV_8UC1);
    const double cx = (params_.width - 1) / 2.0;
    const double cy = (params_.height - 1) / 2.0;
    const Eigen::Vector2d fwd(std::cos(pose.z()), std::sin(pose.z()));
    const Eigen::Vector2d right(std::sin(pose.z()), -std::cos(pose.z()));
    const Eigen::Vector2d cpos = pose.head<2>() + params_.camera_forward_m * fwd + lateral_m * right;
    const double h = params_.camera_height_m;
    const double H = params_.wall_height_m;
    const double ppm = params_.texture_px_per_m;
    for (int x = 0; x < rect.width; ++x) {
        const double u = rect.x + x;
        const Eigen::Vector2d dir = fwd + ((u - cx) / f_px_) * right;
        double t = 0;
        int w = -1;
        double s = 0;
        const bool hit = cast(cpos, dir, -1, &t, &w, &s);
        // texels per pixel grows with depth t (and obliquity, ignored): pick the pyramid level.
        const int level = hit
            ? std::clamp(static_cast<int>(std::floor(std::log2(std::max(1.0, ppm * t / f_px_)))), 0, kPyramidLevels - 1)
            : 0;
        const cv::Mat* tex = hit ? &textures_[static_cast<std::size_t>(walls_[static_cast<std::size_t>(w)].texture)]
                                             [static_cast<std::size_t>(level)]
                                 : nullptr;
        const double scale = ppm / static_cast<double>(1 << level);
        for (int y = 0; y < rect.height; ++y) {
            const double v = rect.y + y;
            const double z = hit ? h - t * (v - cy) / f_px_ : -1;
            uint8_t g;
            if (!hit || z < 0) {
                g = kFloorGrey;
            } else if (z > H) {
                g = kCeilingGrey;
            } else {
                const double tx = s * scale;
                const double ty = (H - z) * scale;
                const int x0 = static_cast<int>(std::floor(tx));
                const int y0 = static_cast<int>(std::floor(ty));
                const double ax = tx - x0;
                const double ay = ty - y0;
                auto at = [&](int xx, int yy) {
                    xx %= tex->cols;
                    yy %= tex->rows;
                    return static_cast<double>(
                        tex->at<uint8_t>(yy < 0 ? yy + tex->rows : yy, xx < 0 ? xx + tex->cols : xx));
                };
                const double val = (1 - ay) * ((1 - ax) * at(x0, y0) + ax * at(x0 + 1, y0)) +
                    ay * ((1 - ax) * at(x0, y0 + 1) + ax * at(x0 + 1, y0 + 1));
                g = static_cast<uint8_t>(std::clamp(val, 0.0, 255.0));
            }
            out->at<uint8_t>(y, x) = g;
        }
    }
}

double SlamSim::true_depth_m(int k, double u_px, double v_px) const
{
    const Vec3& pose = true_pose(k);
    const Eigen::Vector2d fwd(std::cos(pose.z()), std::sin(pose.z()));
    const Eigen::Vector2d right(std::sin(pose.z()), -std::cos(pose.z()));
    const Eigen::Vector2d cpos = pose.head<2>() + params_.camera_forward_m * fwd;
    const Eigen::Vector2d dir = fwd + ((u_px - (params_.width - 1) / 2.0) / f_px_) * right;
    double t = 0;
    int w = 0;
    double s = 0;
    if (!cast(cpos, dir, -1, &t, &w, &s)) {
        return -1;
    }
    const double z = params_.camera_height_m - t * (v_px - (params_.height - 1) / 2.0) / f_px_;
    return z >= 0 && z <= params_.wall_height_m ? t : -1;
}

void SlamSim::render(int k, cv::Mat* left, cv::Mat* right) const
{
    const cv::Rect full(0, 0, params_.width, params_.height);
    render_view(true_pose(k), 0.0, full, left);
    render_view(true_pose(k), params_.baseline_m, full, right);
    cv::RNG rng(params_.seed * 7919u + static_cast<uint32_t>(k));
    cv::Mat noise(left->size(), CV_16SC1);
    for (cv::Mat* m : {left, right}) {
        rng.fill(noise, cv::RNG::NORMAL, 0, params_.image_noise_grey);
        cv::Mat s;
        m->convertTo(s, CV_16SC1);
        s += noise;
        s.convertTo(*m, CV_8UC1);
    }
}

void SlamSim::render_left(int k, const cv::Rect& rect, cv::Mat* out) const
{
    render_view(true_pose(k), 0.0, rect, out);
}

bool SlamSim::Windows::window(float u_px, float v_px, int size, cv::Mat* out)
{
    const int half = size / 2;
    const int x = static_cast<int>(std::lround(u_px)) - half;
    const int y = static_cast<int>(std::lround(v_px)) - half;
    if (x < 0 || y < 0 || x + size > sim_.params().width || y + size > sim_.params().height) {
        return false;
    }
    sim_.render_left(k_, cv::Rect(x, y, size, size), out);
    return true;
}

} // namespace ocellus::slam::sim
