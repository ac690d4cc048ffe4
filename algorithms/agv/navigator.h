#pragma once
// AgvNavigator: one synchronous step of the AGV vision of Cucchiara et al. per stereo frame. Every frame:
// floor fit and obstacles (obstacles.h), the nearest obstacle in the corridor with its time to collision
// and the speed command (collision.h). Interleaved as in the paper's Table 2: frame A looks for the
// self-similar landmarks (landmarks.h) and corrects the position, frame B looks for the painted floor
// lines (floor_lines.h) and corrects the yaw. The pose is wheel odometry (the OdometrySample list handed
// in with each frame, everything since the previous frame) fused with those corrections (localisation.h).
//
// Inputs: the rectified left image (CV_8UC1), the disparity (CV_16S, 1/16 px, invalid < 0) and its
// validity mask (CV_8U) from the stereo matcher, of the camera's size. The output's spans point into the
// navigator and hold until the next call. No allocation per frame after configure().
//
// Limits: see the parts; the speed command is advisory (the app turns it into drive commands and owns
// the e-stop).

#include "agv/collision.h"
#include "agv/floor_lines.h"
#include "agv/geometry.h"
#include "agv/landmarks.h"
#include "agv/localisation.h"
#include "agv/obstacles.h"
#include "core/types.h"

#include <opencv2/core/mat.hpp>

#include <span>
#include <string>

namespace ocellus::agv {

struct AgvParams {
    StereoCamera camera;
    FloorParams floor;
    ObstacleParams obstacles;
    CollisionParams collision;
    FloorLineParams lines;
    LandmarkParams landmarks;
    StereoErrorModel stereo_error;
    PoseFilterParams pose;
    bool interleave = true; // false: landmarks and lines every frame
    bool correct_pose = true; // false: odometry only (for comparisons)

    bool valid(std::string* why) const;
};

enum class FrameKind : uint8_t { A_Landmarks, B_Lines };

struct AgvOutput {
    int64_t t_ns = 0;
    FrameKind kind = FrameKind::A_Landmarks;
    FloorFit floor;
    std::span<const Obstacle> obstacles;
    CollisionState collision;
    SpeedCommand command = SpeedCommand::Normal;
    std::span<const LandmarkDetection> landmarks; // frame A only
    FloorLineResult lines; // frame B only
    Pose2D pose;
    bool position_corrected = false;
    bool yaw_corrected = false;
    int corrections_rejected = 0; // this frame
};

class AgvNavigator {
public:
    bool configure(const AgvParams& params, const AgvMap& map, std::string* why);
    void reset_pose(const Pose2D& pose, int64_t t_ns);
    // False (with `why`) when the images do not match the configured camera.
    bool process(int64_t t_ns, const cv::Mat& left, const cv::Mat& disparity_q4, const cv::Mat& valid,
        std::span<const OdometrySample> odometry, AgvOutput* out, std::string* why);

    const PoseFilter& pose_filter() const { return pose_; }
    const ObstacleDetector& obstacle_detector() const { return obstacles_; }
    const FloorLineDetector& line_detector() const { return lines_; }

private:
    AgvParams p_;
    AgvMap map_;
    ObstacleDetector obstacles_;
    CollisionMonitor collision_;
    FloorLineDetector lines_;
    LandmarkDetector landmarks_;
    PoseFilter pose_;
    long frame_ = 0;
    std::vector<LandmarkFix> fixes_;
};

} // namespace ocellus::agv
