#pragma once
// A generated panning sequence for the panorama tests and the bundled panorama recording: a wall made of
// real photographs from Debian's opencv-doc images (building.jpg, graf1.png and starry_night.jpg side by
// side, resized to a common height), filmed by a camera that pans along it with a slight roll, zoom
// and perspective, so every frame is a known homography of the wall. Frame i is
// warpPerspective(wall, H_cam_from_wall(i)) plus seeded sensor noise; an optional gain (per frame)
// imitates auto-exposure. Truth: H_cam_from_wall per frame, from which the homography between any
// two frames, and between a frame and the first frame's mosaic, follow.

#include <opencv2/core/mat.hpp>
#include <opencv2/core/matx.hpp>

#include <cstdint>
#include <string>
#include <vector>

namespace ocellus::sar::synth {

struct PanSpec {
    std::string data_dir = "/usr/share/doc/opencv-doc/examples/data"; // the opencv-doc images
    int width = 640;
    int height = 480;
    int frames = 120;
    double wall_height_px = 600; // the wall's height in wall pixels
    double view_fraction = 0.9; // of the wall's height the frame sees
    double pan_fraction = 0.55; // of the wall's width the view's centre travels over the sequence
    double roll_deg = 3; // amplitude of the roll
    double zoom = 0.05; // amplitude of the relative zoom
    double perspective = 2e-5; // amplitude of the homography's projective terms
    double noise_sigma = 1.5;
    std::vector<double> gain; // per frame (empty: 1)
    uint64_t seed = 5;
};

class PanRenderer {
public:
    // False with a reason when an opencv-doc image cannot be read.
    bool configure(const PanSpec& spec, std::string* why);
    const PanSpec& spec() const { return spec_; }
    const cv::Mat& wall() const { return wall_; }
    cv::Matx33d H_cam_from_wall(int i) const;
    void render(int i, cv::Mat& bgr);

private:
    PanSpec spec_;
    cv::Mat wall_;
    cv::Mat noise_;
};

// True when the opencv-doc images are installed.
bool have_pan_images();

} // namespace ocellus::sar::synth
