// Synthetic crossing-people sequences; see synth_sequence.h.

#include "synth_sequence.h"

#include <opencv2/imgproc.hpp>

#include <algorithm>
#include <cmath>
#include <numeric>
#include <random>

namespace ocellus::mot::synth {

namespace {

constexpr double kHeadFraction = 0.15;
constexpr double kShirtFraction = 0.45; // of the height below the head
constexpr double kTwoPi = 6.283185307179586;

double pan_at(const SynthParams& p, int f)
{
    const double t = f - 1;
    return p.pan_px_per_frame * t + p.pan_amplitude_px * std::sin(kTwoPi * t / p.pan_period_frames);
}

// Lateral position with reflections at the walls (a triangle wave), or plain constant velocity.
double lateral_at(const Walker& w, int t)
{
    const double x = w.x0_dm + w.vx_dm * t;
    if (!(w.x_max_dm > w.x_min_dm)) {
        return x;
    }
    const double span = w.x_max_dm - w.x_min_dm;
    double r = std::fmod(x - w.x_min_dm, 2 * span);
    if (r < 0) {
        r += 2 * span;
    }
    return w.x_min_dm + (r <= span ? r : 2 * span - r);
}

} // namespace

SynthParams crossing_pair()
{
    SynthParams p;
    Walker a;
    a.x0_dm = -25;
    a.z0_dm = 60;
    a.vx_dm = 0.8;
    a.shirt_bgr = {40, 40, 220}; // red over blue
    a.trousers_bgr = {200, 80, 30};
    Walker b;
    b.x0_dm = 25;
    b.z0_dm = 66;
    b.vx_dm = -0.8;
    b.shirt_bgr = {40, 200, 40}; // green over yellow
    b.trousers_bgr = {30, 210, 230};
    p.walkers = {a, b};
    return p;
}

SynthParams crowd_scene()
{
    SynthParams p;
    p.frames = 150;
    p.clutter_rects = 8;
    p.det_false_per_frame = 0.05;
    auto walker = [](double x0, double z0, double vx, double vz, cv::Vec3b shirt, cv::Vec3b trousers) {
        Walker w;
        w.x0_dm = x0;
        w.z0_dm = z0;
        w.vx_dm = vx;
        w.vz_dm = vz;
        w.shirt_bgr = shirt;
        w.trousers_bgr = trousers;
        return w;
    };
    p.walkers = {walker(-28, 58, 0.4, 0.0, {40, 40, 220}, {200, 80, 30}),
        walker(28, 64, -0.4, 0.0, {40, 200, 40}, {30, 210, 230}),
        walker(-20, 75, 0.25, -0.05, {200, 60, 200}, {60, 60, 60}),
        walker(10, 55, -0.25, 0.08, {230, 200, 40}, {40, 100, 160})};
    return p;
}

SynthParams panning_scene(int variant)
{
    SynthParams p;
    p.frames = 300;
    p.clutter_rects = 12;
    p.det_false_per_frame = 0.05;
    p.seed = 100 + static_cast<uint64_t>(variant);
    auto walker = [](double x0, double z0, double vx, double vz, cv::Vec3b shirt, cv::Vec3b trousers) {
        Walker w;
        w.x0_dm = x0;
        w.z0_dm = z0;
        w.vx_dm = vx;
        w.vz_dm = vz;
        w.shirt_bgr = shirt;
        w.trousers_bgr = trousers;
        w.x_min_dm = -20;
        w.x_max_dm = 20;
        return w;
    };
    const cv::Vec3b red {40, 40, 220}, blue {200, 80, 30}, green {40, 200, 40}, yellow {30, 210, 230},
        magenta {200, 60, 200}, grey {60, 60, 60}, cyan {230, 200, 40}, brown {40, 100, 160}, white {235, 235, 235},
        orange {20, 130, 240};
    switch (variant) {
    case 0: // slow sinusoidal pan, four walkers
        p.pan_amplitude_px = 30;
        p.pan_period_frames = 240;
        p.walkers = {walker(-14, 58, 0.35, 0, red, blue), walker(14, 64, -0.35, 0, green, yellow),
            walker(-10, 75, 0.22, 0, magenta, grey), walker(8, 52, -0.25, 0, cyan, brown)};
        break;
    case 1: // linear drift plus a faster sinusoid, five walkers
        p.pan_px_per_frame = 0.1;
        p.pan_amplitude_px = 20;
        p.pan_period_frames = 120;
        p.walkers = {walker(-12, 60, 0.3, 0, red, blue), walker(12, 66, -0.3, 0, green, yellow),
            walker(0, 78, 0.2, 0, magenta, grey), walker(-5, 54, -0.28, 0, cyan, brown),
            walker(12, 70, 0.25, 0, white, grey)};
        break;
    case 2: // fast pan (up to 2.4 px per frame), four walkers
        p.pan_amplitude_px = 45;
        p.pan_period_frames = 120;
        p.walkers = {walker(-14, 56, 0.4, 0, red, blue), walker(14, 62, -0.4, 0, green, yellow),
            walker(-6, 72, 0.25, 0, orange, grey), walker(6, 66, -0.3, 0, cyan, brown)};
        break;
    default: // crowded: six walkers, two of them also walking in depth
        p.pan_amplitude_px = 40;
        p.pan_period_frames = 200;
        p.walkers = {walker(-14, 58, 0.3, 0, red, blue), walker(14, 64, -0.3, 0, green, yellow),
            walker(-12, 76, 0.2, -0.03, magenta, grey), walker(10, 54, -0.25, 0.04, cyan, brown),
            walker(0, 68, 0.35, 0, white, grey), walker(-4, 82, -0.2, 0, orange, blue)};
        break;
    }
    return p;
}

SynthSequence make_sequence(const SynthParams& p)
{
    SynthSequence s;
    std::mt19937_64 rng(p.seed);
    std::normal_distribution<double> noise(0.0, 1.0);
    std::uniform_real_distribution<double> uni(0.0, 1.0);
    // image (u, v, 1) ~ H (X, Z, 1): u = f X / Z + cx, v = f h / Z + horizon.
    const double cx = 0.5 * p.width;
    const cv::Matx33d H_image_from_ground(
        p.focal_px, cx, 0, 0, p.horizon_v_px, p.focal_px * p.camera_height_dm, 0, 1, 0);
    s.H_ground_from_image = H_image_from_ground.inv();

    // Background: a wide noise panorama so a panning camera sees texture move.
    double pan_min = 0;
    double pan_max = 0;
    for (int f = 1; f <= p.frames; ++f) {
        pan_min = std::min(pan_min, pan_at(p, f));
        pan_max = std::max(pan_max, pan_at(p, f));
    }
    const int pano_w = p.width + static_cast<int>(std::ceil(pan_max - pan_min)) + 1;
    cv::Mat pano(p.height, pano_w, CV_8UC3);
    for (int y = 0; y < p.height; ++y) {
        for (int x = 0; x < pano_w; ++x) {
            const int base = y < p.horizon_v_px ? 150 : 95;
            const int n = static_cast<int>(12 * noise(rng));
            pano.at<cv::Vec3b>(y, x) = cv::Vec3b(cv::saturate_cast<uint8_t>(base + n + 10),
                cv::saturate_cast<uint8_t>(base + n), cv::saturate_cast<uint8_t>(base + n - 5));
        }
    }
    for (int i = 0; i < p.clutter_rects; ++i) {
        const int w = 10 + static_cast<int>(uni(rng) * 30);
        const int h = 10 + static_cast<int>(uni(rng) * 40);
        const int x = static_cast<int>(uni(rng) * (pano_w - w));
        const int y = static_cast<int>(uni(rng) * (p.height - h));
        const cv::Scalar c(uni(rng) * 255, uni(rng) * 255, uni(rng) * 255);
        cv::rectangle(pano, cv::Rect(x, y, w, h), c, cv::FILLED);
    }
    cv::Mat owner(p.height, p.width, CV_16UC1);
    std::vector<int> order(p.walkers.size());
    for (int f = 1; f <= p.frames; ++f) {
        const double pan = pan_at(p, f);
        const double x_off = pan - pan_min; // the frame's left edge in the panorama
        cv::Mat frame;
        if (x_off == std::floor(x_off)) {
            frame = pano(cv::Rect(static_cast<int>(x_off), 0, p.width, p.height)).clone();
        } else {
            const cv::Matx23d shift(1, 0, -x_off, 0, 1, 0);
            cv::warpAffine(pano, frame, shift, cv::Size(p.width, p.height), cv::INTER_LINEAR, cv::BORDER_REFLECT);
        }
        s.pan_px.push_back(pan);
        owner.setTo(0);
        std::iota(order.begin(), order.end(), 0);
        const int t = f - 1;
        std::sort(order.begin(), order.end(), [&](int i, int j) {
            return p.walkers[i].z0_dm + p.walkers[i].vz_dm * t > p.walkers[j].z0_dm + p.walkers[j].vz_dm * t;
        });
        std::vector<cv::Rect2d> boxes(p.walkers.size());
        std::vector<int> area(p.walkers.size(), 0);
        for (int k : order) {
            const Walker& w = p.walkers[k];
            if (f < w.first_frame || f > w.last_frame) {
                continue;
            }
            const double X = lateral_at(w, t);
            const double Z = w.z0_dm + w.vz_dm * t;
            const cv::Vec3d foot = H_image_from_ground * cv::Vec3d(X, Z, 1);
            const double u = foot[0] / foot[2] - pan;
            const double v = foot[1] / foot[2];
            const double hp = p.focal_px * p.person_height_dm / Z;
            const double wp = p.focal_px * p.person_width_dm / Z;
            boxes[k] = cv::Rect2d(u - 0.5 * wp, v - hp, wp, hp);
            const int x0 = std::max(0, static_cast<int>(std::floor(u - 0.5 * wp)));
            const int x1 = std::min(p.width - 1, static_cast<int>(std::ceil(u + 0.5 * wp)));
            const int y0 = std::max(0, static_cast<int>(std::floor(v - hp)));
            const int y1 = std::min(p.height - 1, static_cast<int>(std::floor(v)));
            for (int y = y0; y <= y1; ++y) {
                const double ry = (y - (v - hp)) / hp; // 0 at the top of the head, 1 at the feet
                // Width profile: a round head, shoulders, slightly narrower legs.
                double half = 0.5 * wp;
                cv::Vec3b c;
                if (ry < kHeadFraction) {
                    half *= 0.35;
                    c = cv::Vec3b(120, 150, 200);
                } else if (ry < kHeadFraction + kShirtFraction * (1 - kHeadFraction)) {
                    c = w.shirt_bgr;
                } else {
                    half *= 0.8;
                    c = w.trousers_bgr;
                }
                for (int x = x0; x <= x1; ++x) {
                    if (std::abs(x - u) > half) {
                        continue;
                    }
                    // Stripe texture: +-12 levels every 3 rows, so the sprite is not flat.
                    const int tex = ((y / 3) & 1) ? 12 : -12;
                    frame.at<cv::Vec3b>(y, x) = cv::Vec3b(cv::saturate_cast<uint8_t>(c[0] + tex),
                        cv::saturate_cast<uint8_t>(c[1] + tex), cv::saturate_cast<uint8_t>(c[2] + tex));
                    owner.at<uint16_t>(y, x) = static_cast<uint16_t>(k + 1);
                    ++area[k];
                }
            }
        }
        std::vector<Detection> dets;
        for (std::size_t k = 0; k < p.walkers.size(); ++k) {
            const Walker& w = p.walkers[k];
            if (f < w.first_frame || f > w.last_frame || area[k] == 0) {
                continue;
            }
            int visible = 0;
            const cv::Rect inside =
                cv::Rect(static_cast<int>(std::floor(boxes[k].x)) - 1, static_cast<int>(std::floor(boxes[k].y)) - 1,
                    static_cast<int>(std::ceil(boxes[k].width)) + 3, static_cast<int>(std::ceil(boxes[k].height)) + 3) &
                cv::Rect(0, 0, p.width, p.height);
            for (int y = inside.y; y < inside.y + inside.height; ++y) {
                const uint16_t* row = owner.ptr<uint16_t>(y);
                for (int x = inside.x; x < inside.x + inside.width; ++x) {
                    visible += row[x] == k + 1;
                }
            }
            const double vis = static_cast<double>(visible) / area[k];
            const cv::Rect2d& b = boxes[k];
            MotBox g;
            g.frame = f;
            g.id = static_cast<int>(k) + 1;
            g.left_px = b.x;
            g.top_px = b.y;
            g.width_px = b.width;
            g.height_px = b.height;
            g.confidence = 1;
            s.gt.push_back(g);
            const bool missed = uni(rng) < p.det_miss_rate;
            if (vis >= p.min_visibility && !missed) {
                Detection d;
                d.left_px = b.x + p.det_jitter_px * noise(rng);
                d.top_px = b.y + p.det_jitter_px * noise(rng);
                d.width_px = b.width * (1 + 0.03 * noise(rng));
                d.height_px = b.height * (1 + 0.03 * noise(rng));
                dets.push_back(d);
            }
        }
        if (uni(rng) < p.det_false_per_frame) {
            Detection d;
            d.width_px = 20;
            d.height_px = 50;
            d.left_px = uni(rng) * (p.width - d.width_px);
            d.top_px = p.horizon_v_px + uni(rng) * (p.height - p.horizon_v_px - d.height_px);
            d.score = 0.5;
            dets.push_back(d);
        }
        s.frames.push_back(frame);
        s.detections.push_back(std::move(dets));
    }
    return s;
}

} // namespace ocellus::mot::synth
