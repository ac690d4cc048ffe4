// ocellus-bench mot: the multi-target tracker's time per frame (algorithms/mot/tracker.h), detector off
// the frame path (the detections are the generated scene's, given with each frame).
//
//   ocellus-bench mot [--frames N] [--pixel-step S] --json FILE
//       on a generated 768x576 scene of 10 walkers with a panning camera (tests/mot/synth_sequence.h):
//       `ocellus` (10 targets x 100 particles, mean-shift, camera-motion compensation, Highway kernels) and
//       `ocellus_scalar` (the same on the scalar reference path), `ocellus_no_motion_compensation`; then the
//       time per frame against targets (2, 5, 10) x particles (50, 100, 200) on both paths, keyed
//       ocellus@<targets>x<particles> and ocellus_scalar@<targets>x<particles>; and `simd_speedup`, scalar
//       time over SIMD time of the same run. Single thread (cv::setNumThreads(1)), median and mean over
//       the frames after the first 10, which also give the births.

#include "../../tests/mot/synth_sequence.h"
#include "core/latency.h"
#include "mot/colour_model.h"
#include "mot/tracker.h"
#include "tools/json_out.h"

#include <opencv2/core/utility.hpp>

#include <algorithm>
#include <chrono>
#include <cstdio>
#include <cstdlib>
#include <string>
#include <vector>

namespace ocellus {

namespace {

constexpr int kExitUsage = 2;
constexpr int kWidth = 768;
constexpr int kHeight = 576;
constexpr int kWarmupFrames = 10;
constexpr int kTargets[] = {2, 5, 10};
constexpr int kParticles[] = {50, 100, 200};

mot::synth::SynthParams bench_scene(int frames)
{
    mot::synth::SynthParams p;
    p.width = kWidth;
    p.height = kHeight;
    p.frames = frames;
    p.focal_px = 720;
    p.horizon_v_px = 144;
    p.clutter_rects = 30;
    p.pan_amplitude_px = 60;
    p.pan_period_frames = 150;
    p.det_miss_rate = 0.05;
    p.seed = 42;
    const cv::Vec3b colours[10][2] = {{{40, 40, 220}, {200, 80, 30}}, {{40, 200, 40}, {30, 210, 230}},
        {{200, 60, 200}, {60, 60, 60}}, {{230, 200, 40}, {40, 100, 160}}, {{235, 235, 235}, {60, 60, 60}},
        {{20, 130, 240}, {200, 80, 30}}, {{120, 30, 30}, {30, 210, 230}}, {{30, 120, 30}, {200, 60, 200}},
        {{200, 200, 200}, {40, 40, 220}}, {{90, 60, 30}, {230, 200, 40}}};
    for (int i = 0; i < 10; ++i) {
        mot::synth::Walker w;
        w.x0_dm = -16 + 3.5 * i;
        w.z0_dm = 55 + 3 * (i % 5);
        w.vx_dm = (i % 2 ? -1 : 1) * (0.2 + 0.03 * i);
        w.x_min_dm = -18;
        w.x_max_dm = 18;
        w.shirt_bgr = colours[i][0];
        w.trousers_bgr = colours[i][1];
        p.walkers.push_back(w);
    }
    return p;
}

struct Timing {
    double median_ms = 0;
    double mean_ms = 0;
    double mean_tracks = 0;
};

bool time_tracker(const mot::synth::SynthSequence& seq, const mot::TrackerParams& p, Timing* out, std::string* why)
{
    mot::MultiTargetTracker tracker;
    if (!tracker.configure(p, why)) {
        return false;
    }
    std::vector<double> ms;
    ms.reserve(seq.frames.size());
    double tracks = 0;
    for (std::size_t f = 0; f < seq.frames.size(); ++f) {
        const cv::Mat& img = seq.frames[f];
        ImageView v;
        v.data = img.data;
        v.stride_bytes = static_cast<int>(img.step);
        v.width = img.cols;
        v.height = img.rows;
        v.format = PixelFormat::Bgr8;
        // At most max_targets detections, so that the targets alive are the ones asked for.
        const std::vector<mot::Detection>& d = seq.detections[f];
        const int n = std::min(static_cast<int>(d.size()), p.max_targets);
        const auto t0 = std::chrono::steady_clock::now();
        if (!tracker.process(v, d.data(), n, why)) {
            return false;
        }
        const double dt = ms_since(t0);
        if (static_cast<int>(f) >= kWarmupFrames) {
            ms.push_back(dt);
            tracks += tracker.track_count();
        }
    }
    if (ms.empty()) {
        *why = "too few frames";
        return false;
    }
    double sum = 0;
    for (double x : ms) {
        sum += x;
    }
    out->mean_ms = sum / static_cast<double>(ms.size());
    out->mean_tracks = tracks / static_cast<double>(ms.size());
    std::nth_element(ms.begin(), ms.begin() + static_cast<std::ptrdiff_t>(ms.size() / 2), ms.end());
    out->median_ms = ms[ms.size() / 2];
    return true;
}

nlohmann::json timing_json(const Timing& t, int targets, int particles)
{
    return {{"fps", t.median_ms > 0 ? 1000.0 / t.median_ms : 0.0}, {"frame_ms_p50", t.median_ms},
        {"frame_ms_mean", t.mean_ms}, {"targets", targets}, {"particles", particles}, {"mean_tracks", t.mean_tracks}};
}

} // namespace

int bench_mot(const std::vector<std::string>& args)
{
    int frames = 60;
    int pixel_step = 2;
    std::string json = "-";
    for (std::size_t i = 1; i < args.size(); ++i) {
        if (args[i] == "--frames" && i + 1 < args.size()) {
            frames = std::atoi(args[++i].c_str());
            if (frames <= kWarmupFrames || frames > 10000) {
                std::fprintf(stderr, "ocellus-bench mot: --frames wants %d..10000\n", kWarmupFrames + 1);
                return kExitUsage;
            }
        } else if (args[i] == "--pixel-step" && i + 1 < args.size()) {
            pixel_step = std::atoi(args[++i].c_str());
            if (pixel_step < 1 || pixel_step > 8) {
                std::fprintf(stderr, "ocellus-bench mot: --pixel-step wants 1..8\n");
                return kExitUsage;
            }
        } else if (args[i] == "--json" && i + 1 < args.size()) {
            json = args[++i];
        } else {
            std::fprintf(stderr, "ocellus-bench mot: unknown argument %s\n", args[i].c_str());
            return kExitUsage;
        }
    }
    cv::setNumThreads(1);
    const mot::synth::SynthParams sp = bench_scene(frames);
    const mot::synth::SynthSequence seq = mot::synth::make_sequence(sp);
    nlohmann::json doc = tool_document("mot", "generated 768x576 scene, 10 walkers, panning camera, " +
            std::to_string(frames) + " frames");
    doc["simd_target"] = mot::colour_simd_target();
    doc["pixel_step"] = pixel_step;
    auto params = [&](int targets, int particles, bool simd, bool mc) {
        mot::TrackerParams p;
        p.image_width = sp.width;
        p.image_height = sp.height;
        p.H_ground_from_image = seq.H_ground_from_image;
        p.max_targets = targets;
        p.particles = particles;
        p.colour.pixel_step = pixel_step;
        p.colour.simd = simd;
        p.dynamics_sigma = 0.5;
        p.damping = 0.5;
        p.detection_sigma = 2.0;
        p.gate = 12;
        p.max_spread = 8;
        p.motion_compensation = mc;
        return p;
    };
    std::string why;
    struct Main {
        const char* name;
        bool simd;
        bool mc;
    };
    const Main mains[] = {{"ocellus", true, true}, {"ocellus_scalar", false, true},
        {"ocellus_no_motion_compensation", true, false}};
    for (const Main& m : mains) {
        Timing t;
        if (!time_tracker(seq, params(10, 100, m.simd, m.mc), &t, &why)) {
            std::fprintf(stderr, "ocellus-bench mot: %s\n", why.c_str());
            return 1;
        }
        doc["methods"][m.name] = timing_json(t, 10, 100);
        std::fprintf(stderr, "%-32s 10 x 100  %7.2f ms  %6.1f fps  (%.1f tracks)\n", m.name, t.median_ms,
            1000.0 / t.median_ms, t.mean_tracks);
    }
    const double simd_ms = doc["methods"]["ocellus"]["frame_ms_p50"].get<double>();
    const double scalar_ms = doc["methods"]["ocellus_scalar"]["frame_ms_p50"].get<double>();
    doc["simd_speedup"] = simd_ms > 0 ? scalar_ms / simd_ms : 0.0;
    for (int targets : kTargets) {
        for (int particles : kParticles) {
            for (bool simd : {true, false}) {
                Timing t;
                if (!time_tracker(seq, params(targets, particles, simd, true), &t, &why)) {
                    std::fprintf(stderr, "ocellus-bench mot: %s\n", why.c_str());
                    return 1;
                }
                const std::string key = std::string(simd ? "ocellus" : "ocellus_scalar") + "@" +
                    std::to_string(targets) + "x" + std::to_string(particles);
                doc["methods"][key] = timing_json(t, targets, particles);
                std::fprintf(stderr, "%-32s %7.2f ms  %6.1f fps\n", key.c_str(), t.median_ms, 1000.0 / t.median_ms);
            }
        }
    }
    std::fprintf(stderr, "SIMD (%s) speed-up at 10 x 100: %.2f\n", mot::colour_simd_target(),
        doc["simd_speedup"].get<double>());
    return write_tool_json(json, doc) ? 0 : 1;
}

} // namespace ocellus
