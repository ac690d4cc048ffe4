#pragma once
// Synthetic multi-person sequences with exact ground truth, for the tracker's tests and evaluation.
// People are textured sprites (a shirt over trousers in distinct colours, a head, a faint stripe
// texture) walking at constant velocity on a ground plane seen by a perspective camera whose
// image-from-ground map is a homography (ground units: decimetres). Nearer people are drawn over farther
// ones, so crossing paths occlude. The background is seeded noise with optional static clutter
// rectangles; the camera may pan (a horizontal image shift, linear and/or sinusoidal in time and
// sub-pixel, rendered by bilinear resampling of a background panorama, which the homography does not
// know about). Walkers may turn back at lateral walls, so that they cross again and again. Ground truth is MOTChallenge gt.txt rows (frame, id, box, consider 1, class 1,
// visibility); detections are the ground-truth boxes jittered, with seeded misses (always missed
// below min_visibility), and seeded false positives.

#include "mot/metrics.h"
#include "mot/tracker.h"

#include <opencv2/core/mat.hpp>
#include <opencv2/core/matx.hpp>

#include <cstdint>
#include <vector>

namespace ocellus::mot::synth {

struct Walker {
    double x0_dm = 0; // ground position at frame 1 (lateral, depth)
    double z0_dm = 0;
    double vx_dm = 0; // per frame
    double vz_dm = 0;
    cv::Vec3b shirt_bgr;
    cv::Vec3b trousers_bgr;
    int first_frame = 1;
    int last_frame = 1 << 30;
    double x_min_dm = 0; // with x_max_dm > x_min_dm the walker turns back at these lateral walls
    double x_max_dm = 0;
};

struct SynthParams {
    int width = 320;
    int height = 240;
    int frames = 60;
    double focal_px = 300;
    double camera_height_dm = 20;
    double horizon_v_px = 60;
    double person_height_dm = 17;
    double person_width_dm = 5;
    double pan_px_per_frame = 0; // camera pan (not in the homography)
    double pan_amplitude_px = 0; // plus a sinusoidal pan A sin(2 pi (f - 1) / period)
    double pan_period_frames = 200;
    int clutter_rects = 0;
    double det_jitter_px = 2.0;
    double det_miss_rate = 0.05;
    double det_false_per_frame = 0.0;
    double min_visibility = 0.4; // detections of people less visible than this are missed
    uint64_t seed = 7;
    std::vector<Walker> walkers;
};

struct SynthSequence {
    std::vector<cv::Mat> frames; // Bgr8
    std::vector<MotBox> gt; // ids 1.. in walker order
    std::vector<std::vector<Detection>> detections; // per frame (index 0 = frame 1)
    cv::Matx33d H_ground_from_image; // for the camera at frame 1
    std::vector<double> pan_px; // per frame: the camera's horizontal offset from frame 1 (image moves by -pan)
};

SynthSequence make_sequence(const SynthParams& p);

// Two people crossing in front of each other (the nearer one occludes), distinct colours.
SynthParams crossing_pair();

// Four people on crossing and overtaking paths at different depths, 150 frames, background clutter.
SynthParams crowd_scene();

// The camera-motion evaluation: kPanningScenes sequences of 300 frames, 320x240, four to six walkers turning
// back at walls (so they cross and occlude repeatedly), clutter, false detections, and a panning camera
// (variant 0..3: slow, linear plus sinusoidal, fast, crowded).
constexpr int kPanningScenes = 4;
SynthParams panning_scene(int variant);

} // namespace ocellus::mot::synth
