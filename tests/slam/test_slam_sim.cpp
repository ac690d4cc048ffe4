// The simulated office (slam_sim.h) and the whole SLAM on it: determinism by seed, config errors naming
// the key and line, rendered stereo pairs whose census disparity at the tracked features matches the
// ray-cast depth, the front end giving the noise filter usable corners,
// and the filter beating dead reckoning on the simulated measurements.

#include "slam/front_end.h"
#include "slam/stereo_slam.h"
#include "slam_sim.h"
#include "stereo/stereo_matcher.h"

#include <doctest/doctest.h>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <fstream>
#include <string>
#include <utility>
#include <vector>

using namespace ocellus;
using namespace ocellus::slam;
using namespace ocellus::slam::sim;

namespace {

SimParams short_run(uint32_t seed, double loops)
{
    SimParams p;
    p.seed = seed;
    p.loops = loops;
    return p;
}

bool same_features(const SlamSim& a, const SlamSim& b)
{
    if (a.frames() != b.frames()) {
        return false;
    }
    for (int k = 0; k < a.frames(); ++k) {
        const auto& fa = a.features(k);
        const auto& fb = b.features(k);
        if (fa.size() != fb.size() || a.odometry(k).omega_radps != b.odometry(k).omega_radps) {
            return false;
        }
        for (std::size_t i = 0; i < fa.size(); ++i) {
            if (fa[i].track_id != fb[i].track_id || fa[i].u_px != fb[i].u_px || fa[i].d_px != fb[i].d_px) {
                return false;
            }
        }
    }
    return true;
}

std::string write_temp(const std::string& name, const std::string& text)
{
    const std::string path = std::string("/tmp/") + name;
    std::ofstream(path) << text;
    return path;
}

// The first `frames` left images of a simulated run and their census disparities (64 levels).
void render_run(const SlamSim& sim, int frames, std::vector<cv::Mat>* lefts, std::vector<cv::Mat>* disps)
{
    const SimParams& sp = sim.params();
    StereoParams stp;
    stp.num_disparities = 64;
    std::string why;
    auto disparity = make_census_disparity(stp, sp.width, sp.height, &why);
    REQUIRE_MESSAGE(disparity, why);
    lefts->assign(static_cast<std::size_t>(frames), cv::Mat());
    disps->assign(static_cast<std::size_t>(frames), cv::Mat());
    cv::Mat right;
    for (int k = 0; k < frames; ++k) {
        const auto uk = static_cast<std::size_t>(k);
        sim.render(k, &(*lefts)[uk], &right);
        REQUIRE_MESSAGE(disparity->compute((*lefts)[uk], right, &(*disps)[uk], &why), why);
    }
}

FrontEndParams front_end_for(const StereoCamera& cam)
{
    FrontEndParams fp;
    fp.f_px = cam.f_px;
    fp.baseline_m = cam.baseline_m;
    return fp;
}

} // namespace

TEST_CASE("the simulator is deterministic for a seed")
{
    SlamSim a;
    SlamSim b;
    SlamSim c;
    std::string why;
    REQUIRE_MESSAGE(a.build(short_run(5, 0.1), &why), why);
    REQUIRE(b.build(short_run(5, 0.1), &why));
    REQUIRE(c.build(short_run(6, 0.1), &why));
    CHECK(a.frames() > 20);
    CHECK(same_features(a, b));
    CHECK_FALSE(same_features(a, c));
    for (int k = 0; k < a.frames(); ++k) {
        CHECK(static_cast<int>(a.features(k).size()) == a.params().features);
    }
}

TEST_CASE("world files: every key optional, bad ones named with their line")
{
    struct Case {
        const char* text;
        bool ok;
        const char* mentions;
    };
    const Case cases[] = {
        {"seed = 4\nloops = 0.5\n", true, ""},
        {"seed = 4\nlopps = 0.5\n", false, ":2: unknown key lopps"},
        {"features = \"many\"\n", false, ":1: features wants a number"},
        {"features = 2.5\n", false, "features wants an integer"},
        {"loops = -1\n", false, "loops"},
        {"texture_dir = \"/nonexistent\"\n", true, ""}, // valid as parameters; build() reports the texture
        {"seed = [\n", false, ":1"},
    };
    for (const Case& c : cases) {
        CAPTURE(c.text);
        SimParams p;
        std::string why;
        const bool ok = load_sim_params(write_temp("ocellus_slam_world.toml", c.text), &p, &why);
        CHECK(ok == c.ok);
        CHECK_MESSAGE(why.find(c.mentions) != std::string::npos, why);
    }
    SimParams p;
    std::string why;
    CHECK_FALSE(load_sim_params("/nonexistent/world.toml", &p, &why));
    p.texture_dir = "/nonexistent";
    SlamSim s;
    CHECK_FALSE(s.build(p, &why));
    CHECK(why.find("/nonexistent/") != std::string::npos);
}

TEST_CASE("rendered pairs through the real front end: census disparity matches the ray-cast depth")
{
    SimParams sp = short_run(2, 0.02);
    SlamSim sim;
    std::string why;
    REQUIRE_MESSAGE(sim.build(sp, &why), why);
    const StereoCamera cam = sim.camera();
    const FrontEndParams fp = front_end_for(cam);
    StereoFrontEnd front;
    REQUIRE_MESSAGE(front.configure(fp, sp.width, sp.height, &why), why);
    std::vector<StereoFeature> feats;
    const int frames = std::min(sim.frames(), 8);
    std::vector<cv::Mat> lefts;
    std::vector<cv::Mat> disps;
    render_run(sim, frames, &lefts, &disps);
    std::vector<double> errors;
    int tracked = 0;
    int64_t last_max_id = 0;
    for (int k = 0; k < frames; ++k) {
        const auto uk = static_cast<std::size_t>(k);
        REQUIRE_MESSAGE(front.process(lefts[uk], disps[uk], &feats, &why), why);
        CHECK(static_cast<int>(feats.size()) == fp.features); // held constant
        for (const StereoFeature& f : feats) {
            tracked += f.track_id <= last_max_id;
            const double z = sim.true_depth_m(k, f.u_px, f.v_px);
            if (z > 0 && f.d_px > 0 && f.depth_std_m < 0.1f) {
                errors.push_back(std::abs(f.d_px - cam.f_px * cam.baseline_m / z));
            }
        }
        for (const StereoFeature& f : feats) {
            last_max_id = std::max(last_max_id, f.track_id);
        }
    }
    REQUIRE(errors.size() > 40);
    std::nth_element(errors.begin(), errors.begin() + static_cast<std::ptrdiff_t>(errors.size() / 2), errors.end());
    CHECK(errors[errors.size() / 2] < 0.5); // median disparity error, pixels
    CHECK(tracked > (frames - 1) * fp.features / 2); // most features carried from frame to frame
}

TEST_CASE("the front end gives the noise filter usable corners: preferred when new, far ones dropped")
{
    // Down the first corridor the end wall is 4-10 m away: its corners track well but fail the 0.1 m depth
    // filter. With the default settings they give way; with max_depth_std_m = 0 they keep their slots.
    SimParams sp = short_run(1, 0.1);
    SlamSim sim;
    std::string why;
    REQUIRE_MESSAGE(sim.build(sp, &why), why);
    const int frames = std::min(sim.frames(), 60);
    std::vector<cv::Mat> lefts;
    std::vector<cv::Mat> disps;
    render_run(sim, frames, &lefts, &disps);
    double usable_share[2] = {0, 0};
    int longest_run[2] = {0, 0};
    for (const int on : {1, 0}) {
        CAPTURE(on);
        FrontEndParams fp = front_end_for(sim.camera());
        if (!on) {
            fp.max_depth_std_m = 0;
        }
        StereoFrontEnd front;
        REQUIRE_MESSAGE(front.configure(fp, sp.width, sp.height, &why), why);
        std::vector<StereoFeature> feats;
        std::vector<std::pair<int64_t, int>> runs; // track id, consecutive frames outside 0.1 m
        int usable = 0;
        int total = 0;
        for (int k = 0; k < frames; ++k) {
            const auto uk = static_cast<std::size_t>(k);
            REQUIRE_MESSAGE(front.process(lefts[uk], disps[uk], &feats, &why), why);
            CHECK(static_cast<int>(feats.size()) == fp.features);
            std::vector<std::pair<int64_t, int>> next;
            for (const StereoFeature& f : feats) {
                const bool ok = f.d_px > 0 && f.depth_std_m <= 0.1f;
                usable += ok;
                ++total;
                int run = 0;
                for (const auto& r : runs) {
                    if (r.first == f.track_id) {
                        run = r.second;
                    }
                }
                run = ok ? 0 : run + 1;
                longest_run[on] = std::max(longest_run[on], run);
                next.emplace_back(f.track_id, run);
            }
            runs = std::move(next);
        }
        usable_share[on] = static_cast<double>(usable) / total;
    }
    MESSAGE("features within the depth filter: ", usable_share[1], " (default) against ", usable_share[0],
        " (off); longest run outside it ", longest_run[1], " against ", longest_run[0], " frames");
    const FrontEndParams defaults;
    CHECK(longest_run[1] <= defaults.drop_rejected_frames - 1);
    CHECK(longest_run[0] > 2 * defaults.drop_rejected_frames);
    CHECK(usable_share[1] > usable_share[0] + 0.15);
}

TEST_CASE("on simulated measurements the filter beats dead reckoning")
{
    SlamSim sim;
    std::string why;
    SimParams sp = short_run(4, 0.1);
    sp.odo_sigma_omega_radps = 0.1;
    REQUIRE_MESSAGE(sim.build(sp, &why), why);
    double ate[2] = {0, 0};
    for (int m = 0; m < 2; ++m) {
        StereoSlamParams p;
        p.camera = sim.camera();
        p.ekf.max_landmarks = 150;
        p.ekf.max_observations = 32;
        p.ekf.sigma_v_mps = sp.odo_sigma_v_mps;
        p.ekf.sigma_omega_radps = sp.odo_sigma_omega_radps;
        p.method = m == 0 ? SlamMethod::Odometry : SlamMethod::Validated;
        StereoSlam filter;
        REQUIRE_MESSAGE(filter.configure(p, &why), why);
        filter.reset(sim.true_pose(0), Mat3::Identity() * 1e-8);
        double se = 0;
        for (int k = 0; k < sim.frames(); ++k) {
            if (k > 0) {
                filter.predict(sim.odometry(k).v_mps, sim.odometry(k).omega_radps, sim.dt_s());
            }
            const auto& f = sim.features(k);
            filter.update(f.data(), static_cast<int>(f.size()), nullptr);
            se += (filter.ekf().pose() - sim.true_pose(k)).head<2>().squaredNorm();
        }
        ate[m] = std::sqrt(se / sim.frames());
    }
    MESSAGE("ATE odometry " << ate[0] << " m, slam3d " << ate[1] << " m");
    CHECK(ate[1] < 0.6 * ate[0]);
}

TEST_CASE("the same run twice gives bit-identical poses (validation's random primaries are seeded)")
{
    SlamSim sim;
    std::string why;
    REQUIRE_MESSAGE(sim.build(short_run(7, 0.04), &why), why);
    Vec3 final_pose[2];
    for (Vec3& out : final_pose) {
        StereoSlamParams p;
        p.camera = sim.camera();
        p.ekf.max_landmarks = 60;
        p.ekf.max_observations = 32;
        p.loop.enabled = true;
        StereoSlam filter;
        REQUIRE_MESSAGE(filter.configure(p, &why), why);
        filter.reset(sim.true_pose(0), Mat3::Identity() * 1e-8);
        for (int k = 0; k < sim.frames(); ++k) {
            if (k > 0) {
                filter.predict(sim.odometry(k).v_mps, sim.odometry(k).omega_radps, sim.dt_s());
            }
            SlamSim::Windows windows(sim, k);
            const auto& f = sim.features(k);
            filter.update(f.data(), static_cast<int>(f.size()), &windows);
        }
        REQUIRE(filter.ekf().num_landmarks() > 10);
        out = filter.ekf().pose();
    }
    CHECK(final_pose[0] == final_pose[1]);
}
