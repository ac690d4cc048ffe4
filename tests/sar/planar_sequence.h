#pragma once
// Generated planar-object sequences with exact ground truth, for the SAR tracker's tests, evaluation and
// benchmark. A real texture from Debian's opencv-doc images (box.png, graf1.png, ...) is the planar
// object, seen by a pinhole camera K while it moves in 3D (smooth sinusoidal translation, tilt and
// spin, so the image motion is a known, moving homography) in front of a static background photograph.
// Disturbances of the SAR case, each switchable: hand-like occluders (a textured skin-coloured palm
// with four fingers) sweeping over the object and covering 20 to 60 % of it at their widest, a
// projected overlay (animated bright pattern added onto the object, as a projector adds light, switched
// on and off), sudden global lighting changes (gain steps) and motion blur along the object's image
// motion, plus sensor noise. Everything is seeded: the same spec gives the same frames.
// Ground truth is the POT format: per frame the object's corners TL, TR, BR, BL in pixels; the pose
// T_cam_from_world (world units: metres, origin at the object's centre, z = 0 on the object) and the
// fraction of the object hidden by the occluder are kept as well. write_pot_folder() writes
// img/NNNN.jpg, groundtruth.txt, object.png, K.yaml and occlusion.txt.

#include <opencv2/core/mat.hpp>
#include <opencv2/core/matx.hpp>

#include <array>
#include <cstdint>
#include <string>
#include <vector>

namespace ocellus::sar::synth {

struct PlanarSequenceSpec {
    std::string name;
    std::string object_path; // texture
    std::string background_path;
    int width = 640;
    int height = 480;
    int frames = 300;
    int object_max_side_px = 320; // the object image is resized so that its longer side is this
    double object_width_m = 0.3;
    double focal_px = 600;
    double distance_m = 0.7; // mean camera-to-object distance
    double motion = 1.0; // scales the translation and rotation amplitudes
    bool occluders = true;
    bool overlay = true;
    bool lighting = true;
    bool blur = true;
    double noise_sigma = 2.0; // grey levels
    uint64_t seed = 1;
};

// The four or more default sequences (opencv-doc textures); `frames`, `width` and `height` override
// the spec's (tests use short, small ones).
std::vector<PlanarSequenceSpec> default_specs(int frames = 300, int width = 640, int height = 480);

struct PlanarFrameTruth {
    std::array<cv::Point2f, 4> corners_px{}; // TL, TR, BR, BL
    cv::Matx33d R_cam_from_world = cv::Matx33d::eye();
    cv::Vec3d t_cam_from_world_m = {0, 0, 0};
    double occluded_fraction = 0; // of the object's visible area
    bool lighting_step = false; // the gain changed at this frame
};

// Renders the frames of one spec one at a time (a 300-frame sequence does not fit in memory twice).
class PlanarSequenceRenderer {
public:
    // False with a reason when a texture cannot be read or the spec is unusable.
    bool configure(const PlanarSequenceSpec& spec, std::string* why);
    const PlanarSequenceSpec& spec() const { return spec_; }
    const cv::Mat& object() const { return object_; } // BGR, the object image (p_w's frame)
    double world_per_object_px() const { return world_per_px_; }
    const cv::Matx33d& K() const { return K_; }
    // Frame i (0-based) as BGR into `bgr`, and its truth.
    void render(int i, cv::Mat& bgr, PlanarFrameTruth* truth);

private:
    void pose(double frame, cv::Matx33d* R, cv::Vec3d* t) const;
    cv::Matx33d H_img_from_obj(const cv::Matx33d& R, const cv::Vec3d& t) const;

    PlanarSequenceSpec spec_;
    cv::Mat object_;
    cv::Mat object_mask_;
    cv::Mat background_;
    cv::Mat hand_texture_;
    cv::Mat hand_mask_;
    double hand_area_px_ = 1;
    double world_per_px_ = 0;
    cv::Matx33d K_ = cv::Matx33d::eye();
    std::array<double, 8> phase_{};
    std::vector<double> gain_; // per frame
    struct Sweep {
        int first = 0;
        int last = 0;
        double from_angle = 0; // direction the hand enters from (rad)
        double dx = 0; // resting offset from the object's centre, in object diagonals
        double dy = 0;
        double spin = 0;
    };
    std::vector<Sweep> sweeps_;
    std::vector<std::pair<int, int>> overlay_on_;
    std::vector<std::pair<int, int>> shake_;
    // Per-frame scratch.
    cv::Mat layer_;
    cv::Mat alpha_;
    cv::Mat overlay_obj_;
    cv::Mat overlay_img_;
    cv::Mat hand_warp_;
    cv::Mat hand_alpha_;
    cv::Mat warped_;
    cv::Mat noise_;
};

// Writes the POT-format folder (creating it): img/NNNN.jpg, groundtruth.txt, object.png, K.yaml,
// occlusion.txt; false with a reason on failure.
bool write_pot_folder(const PlanarSequenceSpec& spec, const std::string& dir, std::string* why);

} // namespace ocellus::sar::synth
