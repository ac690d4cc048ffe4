// ocellus-bench slam: the stereo EKF SLAM update (algorithms/slam/ekf_slam.h) against the size of the map.
//
//   ocellus-bench slam [--repeat N] [--observations M] --json FILE
//       for 50, 100, 200 and 400 landmarks, the time of one update with M (default 20) observations:
//       `joseph` (the batch Joseph-form update alone), `gated` (SLAM3D_batch: innovation gating, then the
//       batch update) and `validated` (SLAM3D: the feature validation of section IV.B, then the batch
//       update), median and minimum over N (default 50) updates, single thread. Keyed <method>@<landmarks>.

#include "core/latency.h"
#include "slam/ekf_slam.h"
#include "tools/json_out.h"

#include <algorithm>
#include <chrono>
#include <cstdio>
#include <cstdlib>
#include <random>
#include <string>
#include <vector>

namespace ocellus {

namespace {

constexpr int kExitUsage = 2;
constexpr int kSizes[] = {50, 100, 200, 400};

} // namespace

int bench_slam(const std::vector<std::string>& args)
{
    int repeat = 50;
    int m_obs = 20;
    std::string json = "-";
    for (std::size_t i = 1; i < args.size(); ++i) {
        if (args[i] == "--repeat" && i + 1 < args.size()) {
            repeat = std::max(1, std::atoi(args[++i].c_str()));
        } else if (args[i] == "--observations" && i + 1 < args.size()) {
            m_obs = std::atoi(args[++i].c_str());
            if (m_obs < 1 || m_obs > 50) {
                std::fprintf(stderr, "ocellus-bench slam: --observations wants 1..50\n");
                return kExitUsage;
            }
        } else if (args[i] == "--json" && i + 1 < args.size()) {
            json = args[++i];
        } else {
            std::fprintf(stderr, "usage: ocellus-bench slam [--repeat N] [--observations M] --json FILE\n");
            return kExitUsage;
        }
    }
    using namespace slam;
    nlohmann::json doc = tool_document("slam", "random map, " + std::to_string(m_obs) + " observations per update");
    doc["threads"] = 1;
    doc["observations"] = m_obs;
    for (const int n : kSizes) {
        std::mt19937 rng(static_cast<uint32_t>(n));
        std::uniform_real_distribution<double> u(-6, 6);
        std::normal_distribution<double> g(0, 0.02);
        EkfSlamParams p;
        p.max_landmarks = n;
        p.max_observations = m_obs;
        std::string why;
        for (const char* method : {"joseph", "gated", "validated"}) {
            EkfSlam ekf;
            if (!ekf.configure(p, &why)) {
                std::fprintf(stderr, "ocellus-bench slam: %s\n", why.c_str());
                return 1;
            }
            ekf.reset(Vec3::Zero(), Mat3::Identity() * 1e-4);
            std::vector<Vec3> world;
            for (int i = 0; i < n; ++i) {
                world.emplace_back(u(rng), u(rng), 1.0 + 0.1 * u(rng));
                ekf.add_landmark(observe(Vec3::Zero(), world.back()), Mat3::Identity() * 0.01);
                ekf.predict(0.0, 0.0, 0.1); // correlations as a moving robot builds them
            }
            std::vector<LandmarkObservation> obs(static_cast<std::size_t>(m_obs));
            std::vector<double> ms;
            for (int r = 0; r < repeat; ++r) {
                ekf.predict(0.1, 0.05, 0.1);
                for (int j = 0; j < m_obs; ++j) {
                    LandmarkObservation& o = obs[static_cast<std::size_t>(j)];
                    o.landmark = static_cast<int>((static_cast<long>(j) * 7919 + static_cast<long>(r) * 31) % n);
                    o.z_robot_m =
                        observe(ekf.pose(), world[static_cast<std::size_t>(o.landmark)]) + Vec3(g(rng), g(rng), g(rng));
                    o.R_robot_m2 =
                        Mat3::Identity() * 3.6e-3; // (3 sigma of the noise, as the eval models the front end)
                }
                // distinct landmarks per update (m_obs <= 50 < 7919, n >= 50)
                std::sort(obs.begin(), obs.end(), [](const auto& a, const auto& b) { return a.landmark < b.landmark; });
                obs.erase(std::unique(obs.begin(), obs.end(),
                              [](const auto& a, const auto& b) { return a.landmark == b.landmark; }),
                    obs.end());
                const auto t0 = std::chrono::steady_clock::now();
                const int k = static_cast<int>(obs.size());
                if (method[0] == 'j') {
                    ekf.update(obs.data(), k);
                } else if (method[0] == 'g') {
                    ekf.update_gated(obs.data(), k);
                } else {
                    ekf.update_validated(obs.data(), k);
                }
                ms.push_back(ms_since(t0));
                obs.resize(static_cast<std::size_t>(m_obs));
            }
            std::sort(ms.begin(), ms.end());
            const std::string key = std::string(method) + "@" + std::to_string(n);
            doc["methods"][key] = {{"landmarks", n}, {"state_size", ekf.state_size()}, {"ms_median", ms[ms.size() / 2]},
                {"ms_min", ms.front()}};
            std::fprintf(stderr, "%-10s %4d landmarks  %8.3f ms median  %8.3f ms min\n", method, n, ms[ms.size() / 2],
                ms.front());
        }
    }
    return write_tool_json(json, doc) ? 0 : 1;
}

} // namespace ocellus
