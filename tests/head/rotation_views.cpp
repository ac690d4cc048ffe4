// Stand-in for a camera on the head's left eye, for the `ocellus calibrate rotation` system test:
//   rotation_views render DIR [PAN_DEG TILT_DEG PAN_VIEWS TILT_VIEWS [OFFSET_MM]]
//       renders the synthetic rotation set of tests/calib/rotation_set.h at the orientations of the
//       calibration schedule (head.calib_* defaults: +-20 deg pan in 5 views, +-15 deg tilt in 4 rows, no
//       roll) as an ASL recording DIR/cam0 (one frame per view, 1 s apart) plus DIR/K_true.yml. OFFSET_MM
//       puts the centre of projection that far ahead of the rotation centre (parallax).
//   rotation_views check K_TRUE.yml RESULT.yml MAX_F_PCT MAX_PP_PX
//       compares a written calibration with the truth; exit 1 beyond either bound.
// Exit 77 when the opencv-doc textures are not installed.
#include "calib/calib_io.h"
#include "calib/rotation_set.h"

#include <opencv2/imgcodecs.hpp>

#include <sys/stat.h>

#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <fstream>
#include <string>

using namespace ocellus::calib;

namespace {

constexpr int64_t kFramePeriodNs = 1'000'000'000;
constexpr int64_t kFirstFrameNs = 1'000'000'000;

int render(int argc, char** argv)
{
    synth::SynthParams p;
    p.schedule.roll_deg = 0;
    if (argc >= 7) {
        p.schedule.pan_max_deg = std::atof(argv[3]);
        p.schedule.tilt_max_deg = std::atof(argv[4]);
        p.schedule.pan_steps = std::atoi(argv[5]);
        p.schedule.tilt_steps = std::atoi(argv[6]);
    }
    if (argc >= 8) {
        p.axis_offset_m = std::atof(argv[7]) * 1e-3;
    }
    if (synth::texture_dir().empty()) {
        std::printf("skipped: opencv-doc textures are not installed\n");
        return 77;
    }
    synth::SynthSet s;
    std::string why;
    if (!synth::render_rotation_set(p, &s, &why)) {
        std::fprintf(stderr, "rotation_views: %s\n", why.c_str());
        return 1;
    }
    const std::string dir = argv[2];
    const std::string cam = dir + "/cam0";
    ::mkdir(dir.c_str(), 0755);
    ::mkdir(cam.c_str(), 0755);
    ::mkdir((cam + "/data").c_str(), 0755);
    std::ofstream index(cam + "/data.csv");
    index << "#timestamp [ns],filename\n";
    for (std::size_t i = 0; i < s.images.size(); ++i) {
        const int64_t t_ns = kFirstFrameNs + static_cast<int64_t>(i) * kFramePeriodNs;
        const std::string name = std::to_string(t_ns) + ".png";
        if (!cv::imwrite(cam + "/data/" + name, s.images[i])) {
            std::fprintf(stderr, "rotation_views: cannot write %s/data/%s\n", cam.c_str(), name.c_str());
            return 1;
        }
        index << t_ns << ',' << name << '\n';
    }
    const CameraCalibration truth = to_calibration(p.K_true, p.width, p.height, 0.0);
    if (!index.good() || !write_calibration_yaml(dir + "/K_true.yml", truth, &why)) {
        std::fprintf(stderr, "rotation_views: %s\n", why.empty() ? "cannot write the index" : why.c_str());
        return 1;
    }
    std::printf("%zu views in %s\n", s.images.size(), dir.c_str());
    return 0;
}

int check(char** argv)
{
    CameraCalibration truth;
    CameraCalibration got;
    std::string why;
    if (!read_calibration_yaml(argv[2], &truth, &why) || !read_calibration_yaml(argv[3], &got, &why)) {
        std::fprintf(stderr, "rotation_views: %s\n", why.c_str());
        return 1;
    }
    const double max_f_pct = std::atof(argv[4]);
    const double max_pp_px = std::atof(argv[5]);
    const Intrinsics t = to_intrinsics(truth);
    const Intrinsics e = to_intrinsics(got);
    const double fx_pct = 100 * std::abs(e.fx_px - t.fx_px) / t.fx_px;
    const double fy_pct = 100 * std::abs(e.fy_px - t.fy_px) / t.fy_px;
    const double cx_px = std::abs(e.cx_px - t.cx_px);
    const double cy_px = std::abs(e.cy_px - t.cy_px);
    std::printf("fx %.3f%% fy %.3f%% cx %.3f px cy %.3f px k1 %.4f (true %.4f)\n", fx_pct, fy_pct, cx_px, cy_px, e.k1,
        t.k1);
    const bool ok = fx_pct <= max_f_pct && fy_pct <= max_f_pct && cx_px <= max_pp_px && cy_px <= max_pp_px &&
        got.image_width == truth.image_width && got.image_height == truth.image_height;
    return ok ? 0 : 1;
}

} // namespace

int main(int argc, char** argv)
{
    if (argc >= 3 && std::string(argv[1]) == "render") {
        return render(argc, argv);
    }
    if (argc == 6 && std::string(argv[1]) == "check") {
        return check(argv);
    }
    std::fprintf(stderr, "usage: rotation_views render DIR [PAN TILT PAN_VIEWS TILT_VIEWS [OFFSET_MM]] | "
                         "check K_TRUE RESULT MAX_F_PCT MAX_PP_PX\n");
    return 2;
}
