#pragma once
// Painted floor lines and the absolute heading they give (Cucchiara et al., Secs. 3.3 and 3.4, after
// Bertozzi and Broggi's GOLD). Inverse perspective mapping resamples the left image onto the Z = 0 plane
// of the vehicle frame (the homography of the floor from the calibration, StereoCamera::floor_to_image)
// as a top view at `resolution_m` per pixel; Sobel gradients above a threshold vote in a Hough
// accumulator (each edge votes only for orientations near its gradient direction). The strongest lines
// give their direction in the vehicle frame; since the map's lines are parallel or orthogonal to the map
// axes, the vehicle's yaw is known modulo 90 degrees from any of them, which corrects the odometry's
// heading (see localisation.h).
//
// Limits: the top view assumes a flat floor at the calibrated height and tilt; obstacles smear along the
// viewing rays and may vote for false directions (the heading gate rejects those).

#include "agv/geometry.h"
#include "agv/obstacles.h"

#include <opencv2/core/mat.hpp>

#include <span>
#include <string>
#include <vector>

namespace ocellus::agv {

struct FloorLineParams {
    double near_m = 0.8; // top view extent in front of the vehicle
    double far_m = 3.0;
    double half_width_m = 1.2; // to each side
    double resolution_m = 0.01; // top-view pixel size
    int edge_threshold = 80; // |gx| + |gy| of the 3x3 Sobel, 8-bit input
    double theta_step_deg = 0.5;
    double gradient_window_deg = 6.0; // an edge votes for orientations within this of its gradient
    int min_votes = 80; // a line needs this many edge pixels
    int max_lines = 4;
    double suppress_deg = 10.0; // around a found line, no other line is reported
    double floor_tolerance_px = 1.0; // with a disparity: the floor band, absolute
    double floor_tolerance_rel = 0.08; //   and relative to the row's floor disparity

    bool valid(std::string* why) const;
};

struct FloorLine {
    double theta_rad = 0.0; // direction of the line's normal in the top view, [0, pi)
    double rho_px = 0.0;
    int votes = 0;
    double direction_vehicle_rad = 0.0; // direction of the line in the vehicle frame, [0, pi)
};

struct FloorLineResult {
    std::span<const FloorLine> lines;
    // Yaw of the vehicle modulo 90 degrees implied by the strongest line, in (-pi/4, pi/4]: the yaw is
    // this plus k * pi/2.
    bool found = false;
    double yaw_mod_quarter_rad = 0.0;
};

class FloorLineDetector {
public:
    bool configure(const StereoCamera& cam, const FloorLineParams& params, std::string* why);
    // left: CV_8UC1 of the camera's size. With a disparity (CV_16S 1/16 px, CV_8U valid) and the floor
    // fit of this frame, edges whose image pixel is not floor (obstacles smeared by the mapping) do not
    // vote.
    FloorLineResult process(const cv::Mat& left, const cv::Mat& disparity_q4 = cv::Mat(),
        const cv::Mat& valid = cv::Mat(), const FloorFit* floor = nullptr);

    const cv::Mat& top_view() const { return top_; }
    // Vehicle-frame floor point of a top-view pixel centre.
    cv::Vec2d top_view_to_vehicle(double col, double row) const;

private:
    StereoCamera cam_;
    FloorLineParams p_;
    cv::Mat map_x_;
    cv::Mat map_y_;
    cv::Mat inside_; // CV_8U: top-view pixels whose 3x3 neighbourhood maps inside the image
    cv::Mat top_;
    cv::Mat gx_;
    cv::Mat gy_;
    int n_theta_ = 0;
    int n_rho_ = 0;
    double rho_offset_ = 0.0;
    std::vector<int> acc_;
    std::vector<float> cos_;
    std::vector<float> sin_;
    std::vector<FloorLine> lines_;
};

// Yaw of the vehicle from a line result and the predicted yaw: the candidate (yaw_mod + k pi/2) nearest
// the prediction.
double yaw_from_lines(double yaw_mod_quarter_rad, double predicted_yaw_rad);

} // namespace ocellus::agv
