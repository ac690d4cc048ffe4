#pragma once
// Synthetic stereo floor scenes with exact ground truth, for the AGV tests and `ocellus-eval agv-scene`.
// A rectangular room (textured floor and walls) with painted floor lines, self-similar landmarks on the
// floor and on the walls (agv::landmark_paint) and box obstacles, ray cast once per pixel for a rectified
// stereo pair: the right camera sits baseline_m to the right of the left one. Outputs the left and right
// images, the exact disparity of the left view (float and OpenCV 1/16 px), an object id per pixel and the
// surface depth. Textures are hashed value noise of the world point, so both views see the same surface;
// everything is a pure function of the scene (with its seed) and the pose: deterministic.
//
// Limits: no lighting, no anti-aliasing (one ray per pixel), no lens distortion, no sensor noise.

#include "agv/geometry.h"
#include "agv/localisation.h"

#include <opencv2/core/mat.hpp>

#include <cstdint>
#include <vector>

namespace ocellus::agv::sim {

constexpr int kIdNone = 0; // nothing hit
constexpr int kIdFloor = 1;
constexpr int kIdWall = 2;
constexpr int kIdFirstBox = 10; // box i has id kIdFirstBox + i

struct SceneBox {
    cv::Vec2d centre_m; // on the floor, map frame
    cv::Vec3d size_m; // length (along its yaw), width, height
    double yaw_rad = 0.0;
    int brightness = 140; // mean grey level of its texture
};

struct Scene {
    bool walls = true;
    double min_x_m = -3.0; // the room
    double max_x_m = 3.0;
    double min_y_m = -3.0;
    double max_y_m = 3.0;
    double wall_height_m = 2.0;
    std::vector<SceneBox> boxes;
    AgvMap map; // landmarks and painted lines
    uint32_t seed = 1;
    int floor_brightness = 110;
    int wall_brightness = 150;
    int texture_amplitude = 45; // grey levels of the noise texture
    int line_level = 235;
    int landmark_dark = 25;
    int landmark_bright = 225;
};

struct RenderedPair {
    cv::Mat left; // CV_8UC1
    cv::Mat right; // CV_8UC1, empty if not rendered
    cv::Mat disparity_px; // CV_32FC1 exact, 0 where nothing was hit
    cv::Mat disparity_q4; // CV_16SC1 OpenCV convention, -16 where nothing was hit
    cv::Mat valid; // CV_8UC1
    cv::Mat object_id; // CV_32SC1
};

// Renders the scene seen by `cam` on a vehicle at `pose`. Buffers of `out` are reused.
void render(const Scene& scene, const StereoCamera& cam, const Pose2D& pose, bool with_right, RenderedPair* out);

// Whether the centre of landmark `lm` is seen unoccluded at `pose` (projects inside the image and the
// rendered depth there matches), and the pixel it projects to.
bool landmark_visible(const Scene& scene, const StereoCamera& cam, const Pose2D& pose, const MapLandmark& lm,
    const RenderedPair& rendered, cv::Point2d* pixel);

// A landmark of the scene's map facing the direction `facing_yaw_rad`.
MapLandmark wall_landmark(int id, double x_m, double y_m, double centre_height_m, double facing_yaw_rad);
MapLandmark floor_landmark(int id, double x_m, double y_m, double facing_yaw_rad);

} // namespace ocellus::agv::sim
