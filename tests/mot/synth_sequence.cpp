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
    const int pano_w = p.width + static_cast<int>(std::ceil(std::abs(p.pan_px_per_frame) * p.frames)) + 1;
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
        const int pan = static_cast<int>(std::lround(std::abs(p.pan_px_per_frame) * (f - 1)));
        const int x_off = p.pan_px_per_frame >= 0 ? pan : (pano_w - p.width) - pan;
        cv::Mat frame = pano(cv::Rect(x_off, 0, p.width, p.height)).clone();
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
            const double X = w.x0_dm + w.vx_dm * t;
            const double Z = w.z0_dm + w.vz_dm * t;
            const cv::Vec3d foot = H_image_from_ground * cv::Vec3d(X, Z, 1);
            const double u = foot[0] / foot[2] - (x_off - (p.pan_px_per_frame >= 0 ? 0 : pano_w - p.width));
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
