#pragma once
// The stereo SLAM of Herath, Kodagoda, Dissanayake (IROS 2006) around the EKF of ekf_slam.h: feature
// tracks from the front end (front_end.h) become observations of mapped landmarks, or new landmarks.
//  - Noise filter (section IV.A): a feature whose 3x3 disparity patch has a depth standard deviation above
//    max_depth_std_m (0.1 m) is not used; a new feature must pass it, and give consistent world positions
//    (each within a chi-square bound of the first, under its own measurement covariance), for init_frames
//    frames in a row before it becomes a landmark (delayed initialisation).
//  - Update: SlamMethod::Batch gates innovations and makes one batch update (SLAM3D_batch);
//    SlamMethod::Validated runs the feature validation of section IV.B (SLAM3D); SlamMethod::Odometry
//    makes no update (dead reckoning, for comparison).
//  - Map management (beyond the paper, after MonoSLAM's): with SlamMethod::Validated, a landmark the
//    validation keeps leaving out is retired: no longer observed, no longer a loop-closure hypothesis.
//  - Loop closure (section V): before a feature is initialised, the landmarks not seen for
//    min_unseen_frames whose estimate lies within a bound of the new feature's estimate are hypotheses;
//    each is tested with the KLT dissimilarity: its keyframe patch (stored when it was initialised) is
//    tracked by Lucas-Kanade into the current image with the search window moved to the new feature's
//    pixel; the mean absolute difference after convergence is the dissimilarity. A unique hypothesis under
//    max_dissimilarity (converging within max_shift_px of the feature) re-associates the track with the
//    old landmark; otherwise a new landmark is initialised.
// Pixels reach the loop closure only through ImageWindows, so a simulator can render just the windows.
// Limits: data association between frames is the front end's track id; a landmark is never removed.

#include "slam/ekf_slam.h"
#include "slam/front_end.h"

#include <opencv2/core/mat.hpp>

#include <cstdint>
#include <string>
#include <vector>

namespace ocellus::slam {

enum class SlamMethod : uint8_t { Odometry, Batch, Validated };

const char* to_string(SlamMethod m);

// A square grey window of the current left image centred on a pixel.
class ImageWindows {
public:
    virtual ~ImageWindows() = default;
    // Writes the size x size window centred at (u, v) into *out (CV_8UC1); false when it leaves the image.
    virtual bool window(float u_px, float v_px, int size, cv::Mat* out) = 0;
};

// Windows cut from a whole grey image.
class MatWindows final : public ImageWindows {
public:
    explicit MatWindows(const cv::Mat& grey) : grey_(grey) { }
    bool window(float u_px, float v_px, int size, cv::Mat* out) override;

private:
    const cv::Mat& grey_;
};

struct LoopClosureParams {
    bool enabled = false;
    int min_unseen_frames = 40; // a landmark is "old" after this many frames without an observation
    double bound_m = 0.75; // hypotheses lie within bound_m plus 3 sigma of the new feature's estimate
    int patch_px = 21; // keyframe patch, odd
    int lk_window_px = 11; // odd, < patch_px
    int search_px = 41; // current-image window searched around the new feature, odd, > patch_px
    double max_dissimilarity = 10.0; // mean absolute grey difference after KLT convergence
    double max_shift_px = 2.0; // the patch must converge this near the new feature

    bool valid(std::string* why) const;
};

struct StereoSlamParams {
    StereoCamera camera;
    StereoNoise noise;
    EkfSlamParams ekf;
    SlamMethod method = SlamMethod::Validated;
    double max_depth_std_m = 0.1; // section IV.A
    double max_depth_m = 10.0; // farther features carry too little with a small baseline
    double min_disparity_px = 1.0;
    int init_frames = 3; // delayed initialisation
    double init_chi2 = 11.34; // consistency of the world positions during it (3 dof, 99 %)
    // Map management (SlamMethod::Validated): a landmark whose observations the validation has left out
    // more than retire_rejected_fraction of the time, once offered retire_min_observations times, is no
    // longer observed (nor a loop-closure hypothesis). It catches tracks locked onto a wrong match or a
    // phantom corner, whose observations conform on some frames and bias the pose there.
    // retire_min_observations = 0: never.
    int retire_min_observations = 3;
    double retire_rejected_fraction = 0.2;
    // Map management: once the map holds ekf.max_landmarks, a new landmark takes the slot of a retired
    // landmark, or else of the one with the fewest observations among those unseen for at least
    // recycle_unseen_frames (the longest unseen among equals); the old landmark is marginalised out. No
    // landmark a live track holds is taken. 0: a full map takes no new landmarks.
    int recycle_unseen_frames = 40;
    LoopClosureParams loop;

    bool valid(std::string* why) const;
};

struct SlamStepStats {
    int features = 0;
    int rejected_noise = 0; // by the noise filter
    int observed = 0; // observations of mapped landmarks offered to the update
    int used = 0; // of those, used by the update
    int initialised = 0;
    int recycled = 0; // of those, into the slot of an old landmark (map full)
    int loop_closures = 0;
    double update_ms = 0; // the EKF update (gating or validation included)
};

class StereoSlam {
public:
    bool configure(const StereoSlamParams& params, std::string* why);
    void reset(const Vec3& pose, const Mat3& P_pose);
    void predict(double v_mps, double omega_radps, double dt_s) { ekf_.predict(v_mps, omega_radps, dt_s); }
    // One frame's features. `windows` may be null (no loop closure then, and no keyframe patches).
    const SlamStepStats& update(const StereoFeature* features, int n, ImageWindows* windows);

    const EkfSlam& ekf() const { return ekf_; }
    const StereoSlamParams& params() const { return params_; }
    int loop_closures() const { return loop_closures_; }
    int64_t frame() const { return frame_; }
    // Frames each landmark was last observed in.
    const std::vector<int64_t>& last_seen() const { return last_seen_; }
    // The landmark is no longer observed (map management, see StereoSlamParams).
    bool retired(int landmark) const { return retired_[static_cast<std::size_t>(landmark)] != 0; }
    int retired_landmarks() const { return retired_count_; }
    // Landmarks marginalised out so far to make room in a full map.
    int recycled_landmarks() const { return recycled_count_; }

private:
    struct Track {
        int64_t id = 0;
        int landmark = -1; // -1: pending initialisation
        int good_frames = 0; // consecutive frames through the noise filter
        Vec3 first_world = Vec3::Zero();
    };
    bool try_loop_closure(const StereoFeature& f, const Vec3& z, const Mat3& R, ImageWindows* windows);
    // The landmark whose slot a new one takes in a full map (recycle_unseen_frames), -1 when none may go.
    int recycle_slot() const;
    void store_patch(int landmark, const StereoFeature& f, ImageWindows* windows);

    StereoSlamParams params_;
    EkfSlam ekf_;
    int64_t frame_ = 0;
    int loop_closures_ = 0;
    SlamStepStats stats_;
    std::vector<Track> tracks_;
    std::vector<Track> next_tracks_;
    std::vector<LandmarkObservation> obs_;
    std::vector<int> obs_track_; // index into next_tracks_ of each observation
    std::vector<uint8_t> accepted_;
    std::vector<int> to_init_;
    std::vector<Vec3> init_z_;
    std::vector<Mat3> init_R_;
    std::vector<int64_t> last_seen_;
    std::vector<uint16_t> attempts_; // observations offered to the validated update, per landmark
    std::vector<uint16_t> rejections_; // of those, the ones it left out
    std::vector<uint8_t> retired_; // rejected too often: no longer observed
    int retired_count_ = 0;
    std::vector<uint16_t> observations_; // per landmark, saturating
    std::vector<uint8_t> held_; // per landmark: a live track holds it (this frame)
    int recycled_count_ = 0;
    std::vector<cv::Mat> patches_; // keyframe patch of each landmark (empty when none)
    std::vector<uint8_t> has_patch_;
    cv::Mat search_;
    cv::Mat canvas_;
    std::vector<cv::Point2f> lk_in_;
    std::vector<cv::Point2f> lk_out_;
    std::vector<uint8_t> lk_status_;
    std::vector<float> lk_err_;
};

} // namespace ocellus::slam
