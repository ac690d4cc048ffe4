// write_projector_captures DIR: the captures of the rendered projector-camera scene (projector_scene.h)
// in the layout `ocellus calibrate projector --captures DIR` reads, DIR/pose_NN/NN.png, for the CLI
// test. Prints the truth on one line: projector fx fy cx cy (px) and T_proj_from_cam's translation (m).
#include "calib/projector_calib.h"
#include "calib/projector_scene.h"

#include <opencv2/imgcodecs.hpp>

#include <cstdio>
#include <filesystem>
#include <string>

using namespace ocellus::calib;

int main(int argc, char** argv)
{
    if (argc != 2) {
        std::fprintf(stderr, "usage: write_projector_captures DIR\n");
        return 2;
    }
    const synth::ProjectorScene s = synth::default_projector_scene();
    std::vector<cv::Mat> patterns;
    std::string why;
    if (!make_projector_patterns(s.projector_size, &patterns, &why)) {
        std::fprintf(stderr, "write_projector_captures: %s\n", why.c_str());
        return 1;
    }
    char name[32];
    for (int pose = 0; pose < static_cast<int>(s.poses.size()); ++pose) {
        std::snprintf(name, sizeof name, "pose_%02d", pose);
        const std::filesystem::path folder = std::filesystem::path(argv[1]) / name;
        std::filesystem::create_directories(folder);
        const std::vector<cv::Mat> images = synth::render_pose(s, pose, patterns);
        for (std::size_t i = 0; i < images.size(); ++i) {
            std::snprintf(name, sizeof name, "%02zu.png", i);
            if (!cv::imwrite((folder / name).string(), images[i])) {
                std::fprintf(stderr, "write_projector_captures: %s: cannot be written\n", (folder / name).c_str());
                return 1;
            }
        }
    }
    std::printf("%.6f %.6f %.6f %.6f %.6f %.6f %.6f\n", s.K_proj(0, 0), s.K_proj(1, 1), s.K_proj(0, 2), s.K_proj(1, 2),
        s.t_proj_from_cam[0], s.t_proj_from_cam[1], s.t_proj_from_cam[2]);
    return 0;
}
