// Generated planar-object sequences for the SAR tracker; see planar_sequence.h.

#include "planar_sequence.h"

#include <opencv2/calib3d.hpp>
#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <fstream>

namespace ocellus::sar::synth {

namespace {

constexpr double kTwoPi = 6.283185307179586;
constexpr const char* kDataDir = "/usr/share/doc/opencv-doc/examples/data/";
constexpr double kTiltRad = 0.30; // amplitudes at motion = 1
constexpr double kSpinRad = 0.45;
constexpr double kShiftXm = 0.06;
constexpr double kShiftYm = 0.04;
constexpr double kDepthFraction = 0.2;
constexpr double kShakeM = 0.006; // extra oscillation during shake segments (motion blur)
constexpr double kShakePeriodFrames = 12;
constexpr double kExposure = 0.8; // fraction of the frame interval the shutter is open
constexpr double kHandArea = 0.5; // hand area / object area at the mean distance
constexpr double kOverlayAlpha = 0.55;
constexpr int kSweepFrames = 70;
constexpr int kHandTexturePx = 256;
constexpr int kNoiseMarginPx = 64;
constexpr double kGains[] = {0.6, 0.75, 1.0, 1.3, 1.45};

cv::Matx33d rotation(double rx, double ry, double rz)
{
    cv::Matx33d R;
    cv::Rodrigues(cv::Vec3d(rx, ry, rz), R);
    return R;
}

cv::Mat cover(const cv::Mat& img, int w, int h)
{
    const double s = std::max(static_cast<double>(w) / img.cols, static_cast<double>(h) / img.rows);
    cv::Mat r;
    cv::resize(img, r, cv::Size(), s, s, cv::INTER_AREA);
    const int x = (r.cols - w) / 2;
    const int y = (r.rows - h) / 2;
    return r(cv::Rect(x, y, w, h)).clone();
}

cv::Point2f apply(const cv::Matx33d& H, double x, double y)
{
    const cv::Vec3d p = H * cv::Vec3d(x, y, 1);
    return {static_cast<float>(p[0] / p[2]), static_cast<float>(p[1] / p[2])};
}

bool in(const std::vector<std::pair<int, int>>& spans, int i)
{
    return std::any_of(spans.begin(), spans.end(), [i](const auto& s) { return i >= s.first && i < s.second; });
}

} // namespace

std::vector<PlanarSequenceSpec> default_specs(int frames, int width, int height)
{
    const std::string d = kDataDir;
    std::vector<PlanarSequenceSpec> specs(5);
    specs[0].name = "box_building";
    specs[0].object_path = d + "box.png";
    specs[0].background_path = d + "building.jpg";
    specs[0].seed = 11;
    specs[1].name = "graf_home";
    specs[1].object_path = d + "graf1.png";
    specs[1].background_path = d + "home.jpg";
    specs[1].seed = 12;
    specs[2].name = "starry_aero";
    specs[2].object_path = d + "starry_night.jpg";
    specs[2].background_path = d + "aero1.jpg";
    specs[2].seed = 13;
    specs[2].motion = 1.3;
    specs[3].name = "blox_stuff";
    specs[3].object_path = d + "blox.jpg";
    specs[3].background_path = d + "stuff.jpg";
    specs[3].seed = 14;
    specs[4].name = "leuven_fruits";
    specs[4].object_path = d + "leuvenA.jpg";
    specs[4].background_path = d + "fruits.jpg";
    specs[4].seed = 15;
    specs[4].distance_m = 0.85;
    for (PlanarSequenceSpec& s : specs) {
        s.frames = frames;
        s.width = width;
        s.height = height;
        s.focal_px = 600.0 * width / 640.0;
        s.object_max_side_px = 320 * width / 640;
    }
    return specs;
}

bool PlanarSequenceRenderer::configure(const PlanarSequenceSpec& spec, std::string* why)
{
    if (spec.width < 64 || spec.height < 48 || spec.frames < 1 || spec.object_max_side_px < 16 ||
        !(spec.object_width_m > 0) || !(spec.focal_px > 0) || !(spec.distance_m > 0)) {
        *why = "sequence " + spec.name + ": size, frames, object size, focal length and distance must be positive";
        return false;
    }
    const cv::Mat obj = cv::imread(spec.object_path, cv::IMREAD_COLOR);
    if (obj.empty()) {
        *why = "cannot read object texture " + spec.object_path;
        return false;
    }
    const cv::Mat bg = cv::imread(spec.background_path, cv::IMREAD_COLOR);
    if (bg.empty()) {
        *why = "cannot read background " + spec.background_path;
        return false;
    }
    spec_ = spec;
    const double s = static_cast<double>(spec.object_max_side_px) / std::max(obj.cols, obj.rows);
    cv::resize(obj, object_, cv::Size(), s, s, s < 1 ? cv::INTER_AREA : cv::INTER_LINEAR);
    object_mask_ = cv::Mat(object_.size(), CV_32FC1, cv::Scalar(1.0f));
    background_ = cover(bg, spec.width, spec.height);
    world_per_px_ = spec.object_width_m / object_.cols;
    K_ = cv::Matx33d(spec.focal_px, 0, 0.5 * spec.width, 0, spec.focal_px, 0.5 * spec.height, 0, 0, 1);

    cv::RNG rng(spec.seed);
    for (double& p : phase_) {
        p = rng.uniform(0.0, kTwoPi);
    }
    // Lighting: a gain that steps every 40..80 frames.
    gain_.assign(static_cast<std::size_t>(spec.frames), 1.0);
    double g = 1.0;
    int next_step = rng.uniform(30, 60);
    for (int i = 0; i < spec.frames; ++i) {
        if (spec.lighting && i == next_step) {
            g = kGains[rng.uniform(0, 5)];
            next_step = i + rng.uniform(40, 80);
        }
        gain_[static_cast<std::size_t>(i)] = g;
    }
    // Occluder sweeps, overlay spans and shake spans.
    sweeps_.clear();
    overlay_on_.clear();
    shake_.clear();
    for (int start = rng.uniform(10, 30); start + kSweepFrames / 2 < spec.frames;
         start += kSweepFrames + rng.uniform(15, 45)) {
        Sweep w;
        w.first = start;
        w.last = start + kSweepFrames;
        w.from_angle = rng.uniform(0.0, kTwoPi);
        w.dx = rng.uniform(-0.15, 0.15);
        w.dy = rng.uniform(-0.15, 0.15);
        w.spin = rng.uniform(-0.6, 0.6);
        sweeps_.push_back(w);
    }
    for (int start = rng.uniform(0, 20); start < spec.frames; start += rng.uniform(80, 120)) {
        overlay_on_.emplace_back(start, start + rng.uniform(40, 70));
    }
    for (int start = rng.uniform(20, 60); start < spec.frames; start += rng.uniform(70, 110)) {
        shake_.emplace_back(start, start + rng.uniform(15, 30));
    }
    // The hand: skin tone with a low-frequency mottle and a few creases, in its own coordinates.
    cv::Mat mottle(kHandTexturePx / 8, kHandTexturePx / 8, CV_32FC1);
    rng.fill(mottle, cv::RNG::NORMAL, 0.0, 18.0);
    cv::resize(mottle, mottle, cv::Size(kHandTexturePx, kHandTexturePx), 0, 0, cv::INTER_CUBIC);
    cv::Mat skin(kHandTexturePx, kHandTexturePx, CV_8UC3);
    for (int y = 0; y < kHandTexturePx; ++y) {
        for (int x = 0; x < kHandTexturePx; ++x) {
            const float m = mottle.at<float>(y, x);
            skin.at<cv::Vec3b>(y, x) = cv::Vec3b(cv::saturate_cast<uchar>(115 + m), cv::saturate_cast<uchar>(150 + m),
                cv::saturate_cast<uchar>(200 + m));
        }
    }
    for (int k = 0; k < 6; ++k) {
        const cv::Point a(rng.uniform(60, 200), rng.uniform(120, 220));
        const cv::Point b(a.x + rng.uniform(-50, 50), a.y + rng.uniform(-20, 20));
        cv::line(skin, a, b, cv::Scalar(90, 115, 160), 2, cv::LINE_AA);
    }
    hand_texture_ = skin;
    // Palm and four fingers and a thumb, in a 256 x 256 patch centred on the palm.
    cv::Mat mask(kHandTexturePx, kHandTexturePx, CV_8UC1, cv::Scalar(0));
    const cv::Point c(128, 160);
    cv::ellipse(mask, c, cv::Size(46, 56), 0, 0, 360, cv::Scalar(255), cv::FILLED, cv::LINE_AA);
    const double finger_angles[] = {-0.35, -0.12, 0.1, 0.32};
    const int finger_len[] = {70, 86, 82, 66};
    for (int f = 0; f < 4; ++f) {
        const cv::Point base(c.x + static_cast<int>(40 * std::sin(finger_angles[f])), c.y - 40);
        const cv::Point tip(base.x + static_cast<int>(finger_len[f] * std::sin(finger_angles[f])),
            base.y - static_cast<int>(finger_len[f] * std::cos(finger_angles[f])));
        cv::line(mask, base, tip, cv::Scalar(255), 22, cv::LINE_AA);
    }
    cv::line(mask, cv::Point(c.x + 40, c.y + 5), cv::Point(c.x + 95, c.y - 35), cv::Scalar(255), 24, cv::LINE_AA);
    // Forearm out of the patch's bottom edge.
    cv::rectangle(mask, cv::Rect(c.x - 38, c.y + 30, 76, kHandTexturePx - c.y - 30), cv::Scalar(255), cv::FILLED);
    mask.convertTo(hand_mask_, CV_32FC1, 1.0 / 255.0);
    cv::Mat noise(spec.height + kNoiseMarginPx, (spec.width + kNoiseMarginPx) * 3, CV_32FC1);
    rng.fill(noise, cv::RNG::NORMAL, 0.0, spec.noise_sigma);
    noise.convertTo(noise_, CV_8SC1);
    hand_area_px_ = cv::sum(hand_mask_(cv::Rect(0, 0, kHandTexturePx, c.y + 30)))[0];
    return true;
}

void PlanarSequenceRenderer::pose(double i, cv::Matx33d* R, cv::Vec3d* t) const
{
    const double tau = i / std::max(1, spec_.frames);
    const double m = spec_.motion;
    const auto wave = [&](int k, double cycles) { return std::sin(kTwoPi * cycles * tau + phase_[static_cast<std::size_t>(k)]); };
    const double rx = kTiltRad * m * wave(0, 1.7);
    const double ry = kTiltRad * m * wave(1, 1.3);
    const double rz = kSpinRad * m * wave(2, 1.1);
    double tx = kShiftXm * m * wave(3, 2.3) * spec_.distance_m / 0.7;
    double ty = kShiftYm * m * wave(4, 1.9) * spec_.distance_m / 0.7;
    const double tz = spec_.distance_m * (1.0 + kDepthFraction * wave(5, 1.2));
    if (spec_.blur && in(shake_, static_cast<int>(i))) {
        tx += kShakeM * std::sin(kTwoPi * i / kShakePeriodFrames + phase_[6]);
        ty += kShakeM * std::cos(kTwoPi * i / kShakePeriodFrames + phase_[7]);
    }
    // Spin about the object's normal, then tilt.
    *R = rotation(rx, ry, 0) * rotation(0, 0, rz);
    *t = cv::Vec3d(tx, ty, tz);
}

cv::Matx33d PlanarSequenceRenderer::H_img_from_obj(const cv::Matx33d& R, const cv::Vec3d& t) const
{
    const cv::Matx33d Rt(R(0, 0), R(0, 1), t[0], R(1, 0), R(1, 1), t[1], R(2, 0), R(2, 1), t[2]);
    const double w = world_per_px_;
    const cv::Matx33d world_from_obj(w, 0, -0.5 * object_.cols * w, 0, w, -0.5 * object_.rows * w, 0, 0, 1);
    return K_ * Rt * world_from_obj;
}

void PlanarSequenceRenderer::render(int i, cv::Mat& bgr, PlanarFrameTruth* truth)
{
    const cv::Size size(spec_.width, spec_.height);
    cv::Matx33d R;
    cv::Vec3d t;
    pose(i, &R, &t);
    const cv::Matx33d H = H_img_from_obj(R, t);
    truth->R_cam_from_world = R;
    truth->t_cam_from_world_m = t;
    truth->corners_px = {apply(H, 0, 0), apply(H, object_.cols, 0), apply(H, object_.cols, object_.rows),
        apply(H, 0, object_.rows)};
    truth->lighting_step = i > 0 && gain_[static_cast<std::size_t>(i)] != gain_[static_cast<std::size_t>(i - 1)];

    // The object layer, with the projector's light on it.
    cv::Mat obj = object_;
    if (spec_.overlay && in(overlay_on_, i)) {
        overlay_obj_.create(object_.size(), CV_8UC3);
        overlay_obj_.setTo(cv::Scalar::all(0));
        const int w = object_.cols;
        const int h = object_.rows;
        // A drifting ring pattern, a sweeping bar and a label-like block: projected content that moves
        // over the object's texture.
        for (int k = 0; k < 5; ++k) {
            const cv::Point p(static_cast<int>(w * (0.15 + 0.18 * k) + 25 * std::sin(0.07 * i + k)),
                static_cast<int>(h * (0.3 + 0.4 * std::sin(0.05 * i + 1.3 * k) * 0.5 + 0.2)));
            cv::circle(overlay_obj_, p, h / 8, cv::Scalar(60, 200, 255), 6, cv::LINE_AA);
        }
        const int bar = static_cast<int>((i * 4) % (w + 60)) - 30;
        cv::rectangle(overlay_obj_, cv::Rect(bar, 0, 24, h), cv::Scalar(255, 255, 255), cv::FILLED);
        cv::rectangle(overlay_obj_, cv::Rect(w / 10, h * 3 / 4, w / 3, h / 8), cv::Scalar(255, 120, 40), cv::FILLED);
        cv::putText(overlay_obj_, "SAR " + std::to_string(i), cv::Point(w / 2, h / 5), cv::FONT_HERSHEY_SIMPLEX,
            0.8 * w / 320.0, cv::Scalar(255, 255, 255), 2, cv::LINE_AA);
        cv::scaleAdd(overlay_obj_, kOverlayAlpha, object_, layer_); // object + alpha * light
        obj = layer_;
    }
    // Work on the object's bounding box only (grown by the blur length).
    const cv::Rect frame_rect(0, 0, spec_.width, spec_.height);
    int blur_len = 0;
    cv::Point2f blur_dir(1, 0);
    if (spec_.blur) {
        // Motion blur along the object's image motion over the exposure.
        cv::Matx33d R0;
        cv::Matx33d R1;
        cv::Vec3d t0;
        cv::Vec3d t1;
        pose(i - 0.5 * kExposure, &R0, &t0);
        pose(i + 0.5 * kExposure, &R1, &t1);
        const cv::Point2f c0 = apply(H_img_from_obj(R0, t0), 0.5 * object_.cols, 0.5 * object_.rows);
        const cv::Point2f c1 = apply(H_img_from_obj(R1, t1), 0.5 * object_.cols, 0.5 * object_.rows);
        const cv::Point2f d = c1 - c0;
        blur_len = static_cast<int>(std::lround(std::hypot(d.x, d.y)));
        if (blur_len >= 2) {
            blur_dir = d * (1.0f / std::hypot(d.x, d.y));
        }
    }
    background_.copyTo(bgr);
    const cv::Rect obj_roi = (cv::boundingRect(std::vector<cv::Point2f>(truth->corners_px.begin(),
                                   truth->corners_px.end())) +
                                 cv::Size(2 * blur_len + 4, 2 * blur_len + 4) -
                                 cv::Point(blur_len + 2, blur_len + 2)) &
        frame_rect;
    alpha_.create(spec_.height, spec_.width, CV_32FC1);
    alpha_.setTo(cv::Scalar::all(0));
    if (obj_roi.area() > 0) {
        const cv::Matx33d shift(1, 0, -obj_roi.x, 0, 1, -obj_roi.y, 0, 0, 1);
        const cv::Mat Hroi(shift * H);
        cv::Mat a = alpha_(obj_roi);
        cv::warpPerspective(obj, warped_, Hroi, obj_roi.size(), cv::INTER_LINEAR, cv::BORDER_CONSTANT);
        cv::warpPerspective(object_mask_, a, Hroi, obj_roi.size(), cv::INTER_LINEAR, cv::BORDER_CONSTANT);
        if (blur_len >= 2) {
            const int k = blur_len | 1;
            cv::Mat kernel = cv::Mat::zeros(k, k, CV_32FC1);
            const float h = 0.5f * static_cast<float>(blur_len);
            cv::line(kernel, cv::Point2f(k / 2.0f - blur_dir.x * h, k / 2.0f - blur_dir.y * h),
                cv::Point2f(k / 2.0f + blur_dir.x * h, k / 2.0f + blur_dir.y * h), cv::Scalar(1.0), 1, cv::LINE_AA);
            kernel /= cv::sum(kernel)[0];
            cv::filter2D(warped_, warped_, -1, kernel);
            cv::filter2D(a, a, -1, kernel);
        }
        for (int y = 0; y < obj_roi.height; ++y) {
            const float* ar = a.ptr<float>(y);
            const cv::Vec3b* src = warped_.ptr<cv::Vec3b>(y);
            cv::Vec3b* dst = bgr.ptr<cv::Vec3b>(obj_roi.y + y) + obj_roi.x;
            for (int x = 0; x < obj_roi.width; ++x) {
                const float w = ar[x];
                if (w > 0) {
                    for (int c = 0; c < 3; ++c) {
                        dst[x][c] = cv::saturate_cast<uchar>(dst[x][c] + w * (src[x][c] - dst[x][c]));
                    }
                }
            }
        }
    }

    // The hand.
    truth->occluded_fraction = 0;
    for (const Sweep& w : sweeps_) {
        if (!spec_.occluders || i < w.first || i >= w.last) {
            continue;
        }
        const double u = static_cast<double>(i - w.first) / (w.last - w.first); // 0..1
        // In for the first 35 %, rest with a small tremor, out for the last 35 %.
        const double reach = u < 0.35 ? u / 0.35 : (u > 0.65 ? (1.0 - u) / 0.35 : 1.0);
        const cv::Point2f centre = apply(H, 0.5 * object_.cols, 0.5 * object_.rows);
        const double diag = std::hypot(truth->corners_px[2].x - truth->corners_px[0].x,
            truth->corners_px[2].y - truth->corners_px[0].y);
        const double far = 1.3 * diag;
        const double ease = 0.5 - 0.5 * std::cos(reach * kTwoPi / 2);
        const double hx = centre.x + w.dx * diag + std::cos(w.from_angle) * far * (1.0 - ease) + 2.0 * std::sin(0.9 * i);
        const double hy = centre.y + w.dy * diag + std::sin(w.from_angle) * far * (1.0 - ease) + 2.0 * std::cos(1.1 * i);
        // Scale: hand area (palm, fingers) ~ kHandArea of the object's image area.
        const double obj_area = std::abs(cv::contourArea(std::vector<cv::Point2f>(truth->corners_px.begin(),
            truth->corners_px.end())));
        const double scale = std::sqrt(kHandArea * obj_area / hand_area_px_); // forearm not counted
        // Fingers point away from where the hand comes from (towards the object's centre).
        const double angle = w.from_angle - kTwoPi / 4 + w.spin * u;
        const double ca = std::cos(angle) * scale;
        const double sa = std::sin(angle) * scale;
        // Patch (128, 160) -> (hx, hy).
        const double side = kHandTexturePx * scale * 1.5;
        const cv::Rect hand_roi = cv::Rect(static_cast<int>(hx - side), static_cast<int>(hy - side),
                                      static_cast<int>(2 * side), static_cast<int>(2 * side)) &
            frame_rect;
        if (hand_roi.area() <= 0) {
            continue;
        }
        const double ox = hx - hand_roi.x;
        const double oy = hy - hand_roi.y;
        const cv::Matx23d A(ca, -sa, ox - (ca * 128 - sa * 160), sa, ca, oy - (sa * 128 + ca * 160));
        cv::warpAffine(hand_texture_, hand_warp_, cv::Mat(A), hand_roi.size(), cv::INTER_LINEAR, cv::BORDER_CONSTANT);
        cv::warpAffine(hand_mask_, hand_alpha_, cv::Mat(A), hand_roi.size(), cv::INTER_LINEAR, cv::BORDER_CONSTANT);
        double hidden = 0;
        for (int y = 0; y < hand_roi.height; ++y) {
            const float* hr = hand_alpha_.ptr<float>(y);
            const float* orow = alpha_.ptr<float>(hand_roi.y + y) + hand_roi.x;
            const cv::Vec3b* src = hand_warp_.ptr<cv::Vec3b>(y);
            cv::Vec3b* dst = bgr.ptr<cv::Vec3b>(hand_roi.y + y) + hand_roi.x;
            for (int x = 0; x < hand_roi.width; ++x) {
                const float a = hr[x];
                if (a > 0) {
                    hidden += a * orow[x];
                    for (int c = 0; c < 3; ++c) {
                        dst[x][c] = cv::saturate_cast<uchar>(dst[x][c] + a * (src[x][c] - dst[x][c]));
                    }
                }
            }
        }
        const double seen = cv::sum(alpha_(obj_roi))[0];
        truth->occluded_fraction = seen > 0 ? hidden / seen : 0;
    }
    // Lighting and sensor noise (a seeded window of a precomputed noise field).
    const double gain = gain_[static_cast<std::size_t>(i)];
    cv::RNG rng(spec_.seed * 1000003ULL + static_cast<uint64_t>(i));
    const int nx = rng.uniform(0, noise_.cols - spec_.width * 3 + 1);
    const int ny = rng.uniform(0, noise_.rows - spec_.height + 1);
    for (int y = 0; y < spec_.height; ++y) {
        uchar* row = bgr.ptr<uchar>(y);
        const int8_t* n = noise_.ptr<int8_t>(ny + y) + nx;
        for (int x = 0; x < spec_.width * 3; ++x) {
            row[x] = cv::saturate_cast<uchar>(row[x] * gain + n[x]);
        }
    }
}

bool write_pot_folder(const PlanarSequenceSpec& spec, const std::string& dir, std::string* why)
{
    PlanarSequenceRenderer r;
    if (!r.configure(spec, why)) {
        return false;
    }
    std::error_code ec;
    std::filesystem::create_directories(std::filesystem::path(dir) / "img", ec);
    if (ec) {
        *why = "cannot create " + dir + "/img: " + ec.message();
        return false;
    }
    std::ofstream gt(std::filesystem::path(dir) / "groundtruth.txt");
    std::ofstream occ(std::filesystem::path(dir) / "occlusion.txt");
    if (!gt || !occ) {
        *why = "cannot write groundtruth.txt or occlusion.txt in " + dir;
        return false;
    }
    if (!cv::imwrite((std::filesystem::path(dir) / "object.png").string(), r.object())) {
        *why = "cannot write " + dir + "/object.png";
        return false;
    }
    {
        cv::FileStorage fs((std::filesystem::path(dir) / "K.yaml").string(), cv::FileStorage::WRITE);
        if (!fs.isOpened()) {
            *why = "cannot write " + dir + "/K.yaml";
            return false;
        }
        fs << "K" << cv::Mat(r.K());
        fs << "object_width_m" << spec.object_width_m;
    }
    cv::Mat bgr;
    PlanarFrameTruth truth;
    char name[32];
    const std::vector<int> jpeg = {cv::IMWRITE_JPEG_QUALITY, 95};
    for (int i = 0; i < spec.frames; ++i) {
        r.render(i, bgr, &truth);
        std::snprintf(name, sizeof name, "img/%04d.jpg", i + 1);
        if (!cv::imwrite((std::filesystem::path(dir) / name).string(), bgr, jpeg)) {
            *why = "cannot write " + dir + "/" + name;
            return false;
        }
        for (int k = 0; k < 4; ++k) {
            gt << (k ? " " : "") << truth.corners_px[static_cast<std::size_t>(k)].x << ' '
               << truth.corners_px[static_cast<std::size_t>(k)].y;
        }
        gt << '\n';
        occ << truth.occluded_fraction << '\n';
    }
    return static_cast<bool>(gt) && static_cast<bool>(occ);
}

} // namespace ocellus::sar::synth
