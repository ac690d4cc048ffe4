#pragma once
// Multi-target tracker after Cai, de Freitas and Little, "Robust Visual Tracking for Multiple Targets"
// (ECCV 2006). Each target has its own particle set (section 2; not a mixture particle filter) whose
// state is the target's foot point on the ground plane, reached from the image through the homography
// H_ground_from_image (section 3). Dynamics are second-order autoregressive, x_t = A x_{t-1} + B x_{t-2}
// + C N(0, Sigma) with A = (1 + damping) I, B = -damping I, C = I, Sigma = dynamics_sigma^2 I (section
// 3, here a damped constant velocity). Detections are associated to tracks in ground coordinates with
// a gate (section 4): by the paper's rule (each detection to its nearest gated track, eq. 6; a track
// uses its nearest detection, or none) or optionally one-to-one by the Hungarian method. A track with a
// detection samples from the mixture proposal q = alpha q_det + (1 - alpha) p(x_t | x_{t-1}) (eq. 3),
// alpha = alpha_max times the Bhattacharyya overlap of the detection's Gaussian and a Gaussian fitted
// to the predicted particles. Then (section 5.3) every particle is moved by mean-shift in the image on
// the two-part HSV colour model (colour_model.h, eqs. 12-13) with a per-particle adaptive scale
// (Comaniciu et al.'s +-10 % search, smoothed), a new particle is drawn from N(x~, meanshift_var I),
// and weighted by eq. 14, w = p(y|x) p(x|x_{t-1}) / N(x; x~, Sigma); likelihood exp(-lambda d^2) with
// d the Bhattacharyya distance to the reference model taken when the track was born. Resampling is
// deterministic (systematic with a fixed offset); the output is the weighted mean before resampling.
// With use_meanshift off the filter is Okuma et al.'s boosted particle filter: sampling from q and
// weighting p(y|x) p(x|x_{t-1}) / q.
// Detections outside every gate start tracks; a track is removed when its particle spread exceeds
// max_spread or it has had no detection for max_missed_frames.
// Beyond the paper (each can be turned off): a new track is tentative, and not reported, until it has
// had detections on its first confirm_frames frames the detector ran on, so that a false detection does
// not become a track (SORT's min_hits). A target whose box a nearer track's box covers by more than
// meanshift_max_occlusion is not mean-shifted that frame: the shift would pull its particles onto the edge
// of the person in front, and the track would then ride along with that person. The box size follows the
// associated detections (size_gain) instead of keeping the birth detection's. The associated detection is
// also an observation (detection_likelihood_px): the weights take the Gaussian likelihood of its foot point
// given the particle's, in the image, besides the colour likelihood. The paper uses the detection in the
// proposal only, so the estimate is where the colour fits best, which on a person in plain clothes is a few
// pixels either way; the detector's box is tighter. A detection inside a gate that no track takes starts a
// track when it overlaps no track's box by birth_max_iou: in the paper's rule it never does, so a person whose
// track was lost next to another's went untracked for as long as they walked inside that track's gate. And a
// target hidden behind a nearer track misses its detections for a reason: those frames do not count toward
// max_missed_frames (up to max_occluded_frames), so the track waits for the person to come out.
// All buffers are sized by configure(); process() allocates nothing. Deterministic for a given seed.
// With motion_compensation (on by default) the frame-to-frame homography of the background
// (camera_motion.h) is chained onto the image-to-ground mapping before prediction, so a panning camera
// does not move the targets' ground states (section 3.1, the rink coordinates consistent over time).
// Limits: no perspective size model; between detections a box keeps its size times the per-particle scale.

#include "core/image.h"
#include "mot/assignment.h"
#include "mot/camera_motion.h"
#include "mot/colour_model.h"

#include <opencv2/core/mat.hpp>
#include <opencv2/core/matx.hpp>

#include <cstdint>
#include <string>
#include <vector>

namespace ocellus::mot {

enum class Association { NearestGated, Hungarian };

struct TrackerParams {
    int image_width = 0;
    int image_height = 0;
    cv::Matx33d H_ground_from_image = cv::Matx33d::eye(); // image px (u, v, 1) -> ground units
    int max_targets = 16;
    int max_detections = 64;
    int particles = 100;
    ColourModelParams colour;
    double lambda = 20.0; // likelihood exp(-lambda d^2)
    double damping = 1.0; // A = (1 + damping) I, B = -damping I; 1: constant velocity
    double dynamics_sigma = 4.0; // ground units per frame
    double detection_sigma = 3.0; // ground units, the detection's Gaussian in q_det
    double detection_likelihood_px =
        3.0; // the associated detection's foot point as an observation, N(particle's image foot; sigma^2 I) (0: off)
    double alpha_max = 0.5;
    bool use_meanshift = true;
    int meanshift_iterations = 3;
    double meanshift_min_similarity =
        0.8; // no mean-shift from a box less similar (Bhattacharyya coefficient) to the reference
    double meanshift_max_occlusion =
        0.1; // no mean-shift for a target whose box a nearer track's box covers by more than this fraction (1: never)
    double meanshift_var = 0.3; // ground units^2, Sigma of N(x~, Sigma) (the paper's 0.3)
    double scale_step = 0.1; // adaptive scale tries (1 +- step) s
    double scale_smoothing = 0.1; // s <- (1 - g) s + g s_best
    double gate = 30.0; // ground units
    Association association = Association::NearestGated;
    double max_spread = 40.0; // ground units, std of the particle positions
    int max_missed_frames = 15;
    int max_occluded_frames = 60; // frames without a detection while a nearer track's box covers the target by at
                                  // least occluded_min_fraction do not count toward max_missed_frames, up to this many
                                  // in all (<= max_missed_frames: off)
    double occluded_min_fraction = 0.3;
    double size_gain = 0.2; // box size <- size + g (detection's size / scale - size) on a frame with a detection
                            // (0: the birth detection's size)
    double birth_max_iou = 0.3; // a detection inside a gate that no track takes starts a track when its box overlaps
                                // every track's box less than this (IoU; 0: only detections outside every gate)
    int confirm_frames = 3; // a new track is reported, and gets its id, after detections on its first this many
                            // detector frames; a tentative track that misses one is removed (1: reported at birth)
    bool motion_compensation = true; // chain the background's frame-to-frame homography onto the ground map
    CameraMotionParams camera_motion;
    uint64_t seed = 1;
    bool valid(std::string* why) const;
};

struct Detection {
    double left_px = 0;
    double top_px = 0;
    double width_px = 0;
    double height_px = 0;
    double score = 1;
};

struct TrackOutput {
    int id = 0; // 1-based, never reused
    double x_ground = 0;
    double y_ground = 0;
    double left_px = 0;
    double top_px = 0;
    double width_px = 0;
    double height_px = 0;
    int age_frames = 0;
    int missed_frames = 0;
    double spread = 0; // std of particle positions, ground units
};

class MultiTargetTracker {
public:
    bool configure(const TrackerParams& params, std::string* why);

    // One frame: a Bgr8 image of the configured size and its detections (at most max_detections are
    // used). detector_ran is false on a frame the detector did not look at (it runs every n-th frame):
    // a tentative track is then not dropped for having no detection. Returns false with a reason when
    // the image does not fit the configuration.
    bool process(const ImageView& bgr, const Detection* detections, int detection_count, std::string* why,
        bool detector_ran = true);

    const TrackOutput* tracks() const { return outputs_.data(); }
    int track_count() const { return output_count_; }
    int frame_index() const { return frame_; }
    // The image-to-ground mapping of the last frame (the configured one, times the camera's motion since).
    const cv::Matx33d& H_ground_from_image() const { return H_ground_from_image_; }
    const CameraMotionEstimator& camera_motion() const { return motion_; }

private:
    struct Particle {
        double x = 0, y = 0; // ground, now
        double px = 0, py = 0; // at t-1
        double ppx = 0, ppy = 0; // at t-2
        double scale = 1;
        double log_w = 0;
    };
    struct Target {
        bool alive = false;
        bool confirmed = false;
        int id = 0; // 0 until confirmed
        int hits = 0; // frames with a detection
        int age = 0;
        int missed = 0; // frames since the last detection
        int missed_visible = 0; // of those, frames it was not occluded
        bool occluded = false; // this frame, by a nearer track's box (occluded_min_fraction)
        double width_px = 0;
        double height_px = 0;
        double ex = 0, ey = 0; // estimate
        double pex = 0, pey = 0; // previous estimate
        double spread = 0;
        double mean_scale = 1;
        std::vector<Particle> particles;
        std::vector<Particle> scratch;
        std::vector<float> reference; // colour model at birth
    };

    double gauss();
    double uniform();
    cv::Point2d to_ground(double u, double v) const;
    cv::Point2d to_image(double x, double y) const;
    Box2 box_at(const Target& t, double gx, double gy, double scale) const;
    void birth(const Detection& d);
    void step_target(Target& t, const Detection* det, bool meanshift, bool detector_ran);
    void associate(int n);
    Box2 estimate_box(const Target& t) const; // the box of the weighted-mean estimate
    double occluded_fraction(int i) const; // the largest part of target i's box a nearer track's box covers (est_box_)
    double max_track_iou(const Detection& d) const; // the largest IoU of d with a live track's box

    void compensate_camera_motion(const cv::Mat& bgr);

    TrackerParams p_;
    cv::Matx33d H_ground_from_image_;
    cv::Matx33d H_image_from_ground_;
    CameraMotionEstimator motion_;
    cv::Mat grey_;
    std::vector<Box2> exclude_;
    bool configured_ = false;
    int frame_ = 0;
    int next_id_ = 1;
    uint64_t rng_ = 0;
    bool has_spare_ = false;
    double spare_ = 0;
    cv::Mat hsv_;
    cv::Mat bins_;
    std::vector<Target> targets_;
    std::vector<float> hist_;
    std::vector<float> hist2_;
    std::vector<double> cost_;
    std::vector<int> row_to_col_;
    std::vector<int> det_track_; // per detection: target index or -1 (outside all gates)
    std::vector<int> track_det_; // per target: detection index or -1
    std::vector<uint8_t> meanshift_; // per target: mean-shift this frame (not occluded)
    std::vector<Box2> est_box_; // per target: the previous frame's estimate's box (removal, occlusion test)
    std::vector<cv::Point2d> det_ground_;
    std::vector<Detection> dets_;
    std::vector<double> cdf_;
    Assignment solver_;
    std::vector<TrackOutput> outputs_;
    int output_count_ = 0;
};

} // namespace ocellus::mot
