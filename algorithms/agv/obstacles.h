#pragma once
// Floor removal and obstacle blobs from a disparity image (Cucchiara et al., Sec. 3.6, after Labayrade's
// v-disparity). The floor of a tilted camera is a straight line d(v) = a v + b in the v-disparity image
// (one disparity histogram per image row); a RANSAC fit over the histogram cells finds it in spite of
// obstacles and walls, whose pixels pile up in vertical segments off the line. Pixels within a tolerance
// of the floor disparity of their row are floor and removed; what remains is grouped into 4-connected
// blobs of similar disparity on a decimated grid (the paper runs this step at half resolution), and each
// blob large enough and tall enough is an obstacle with its depth Z = f B / d, its 3D box in the vehicle
// frame and its height above the floor.
//
// Limits: a flat floor (one plane); ramps and steps bend the v-disparity line and show up as obstacles.
// Blobs of two objects that touch in the image at the same disparity merge. The box comes from the
// visible surface only (its depth extent is the visible part).

#include "agv/geometry.h"

#include <opencv2/core/mat.hpp>

#include <cstdint>
#include <span>
#include <string>
#include <vector>

namespace ocellus::agv {

struct FloorParams {
    int max_disparity_px = 128; // histogram width; larger disparities are ignored
    int min_cell_count = 2; // v-disparity cells with fewer pixels take no part in the fit
    int ransac_iterations = 150;
    double inlier_tolerance_px = 1.0; // distance of a cell from the line to count as inlier
    double slope_tolerance = 0.5; // the fitted slope must lie within (1 +- this) of the calibrated one
    int min_inlier_pixels = 200; // below: the fit falls back to the calibrated floor
    uint32_t seed = 12345; // the RANSAC sampler restarts from this seed every frame (deterministic)

    bool valid(std::string* why) const;
};

// Floor disparity d(v) = slope * v + offset, in pixels.
struct FloorFit {
    bool fitted = false; // false: from the calibration (too few floor pixels)
    double slope_px_per_row = 0.0;
    double offset_px = 0.0;
    int inlier_pixels = 0;

    double disparity_px(double row) const { return slope_px_per_row * row + offset_px; }
};

// The floor line the calibration predicts: d(v) = B/h ((v - cy) cos t + f sin t).
FloorFit calibrated_floor(const StereoCamera& cam);

class FloorEstimator {
public:
    bool configure(const StereoCamera& cam, const FloorParams& params, std::string* why);
    // disparity_q4: CV_16S in 1/16 px; valid: CV_8U (non-zero = valid), both of the camera's size.
    FloorFit fit(const cv::Mat& disparity_q4, const cv::Mat& valid);
    const cv::Mat& v_disparity() const { return hist_; } // CV_32S rows x (max_disparity_px + 1)

private:
    StereoCamera cam_;
    FloorParams p_;
    cv::Mat hist_;
    struct Cell {
        int row;
        int disparity;
        int count;
    };
    std::vector<Cell> cells_;
    std::vector<long> cumulative_;
};

struct ObstacleParams {
    int grid_step_px = 2; // decimation of the obstacle grid (2 = half resolution)
    double floor_tolerance_px = 1.0; // absolute part of the floor band
    double floor_tolerance_rel = 0.06; // part proportional to the floor disparity of the row
    double min_cell_height_m = 0.03; // cells lower than this above the floor count as floor
    double min_disparity_px = 4.0; // farther pixels are ignored
    double max_depth_m = 8.0;
    double connect_tolerance_px = 1.0; // neighbours join a blob when their disparities differ less than
    double connect_tolerance_rel = 0.05; //   this absolute plus relative amount
    int min_area_cells = 10; // on the decimated grid
    double min_height_m = 0.10; // the paper detects obstacles taller than 10 cm
    int max_obstacles = 64;

    bool valid(std::string* why) const;
};

struct Obstacle {
    cv::Rect bbox_px; // in the full-resolution image
    int area_cells = 0;
    double disparity_px = 0.0; // median
    double depth_m = 0.0; // Z = f B / d of the median disparity
    double nearest_x_m = 0.0; // forward distance of the nearest part (5th percentile)
    double min_y_m = 0.0; // lateral extent in the vehicle frame (left positive)
    double max_y_m = 0.0;
    double height_m = 0.0; // top above the floor (95th percentile)
    int first_cell = 0; // index into ObstacleDetector::cells() of this blob's first grid cell
};

class ObstacleDetector {
public:
    bool configure(const StereoCamera& cam, const FloorParams& floor, const ObstacleParams& params,
        std::string* why);
    // Returns the obstacles of this frame; valid until the next call.
    std::span<const Obstacle> process(const cv::Mat& disparity_q4, const cv::Mat& valid);

    const FloorFit& floor() const { return floor_fit_; }
    const FloorEstimator& floor_estimator() const { return floor_; }
    int grid_cols() const { return gcols_; }
    int grid_rows() const { return grows_; }
    // Grid cells of every blob in label order (an obstacle's cells start at first_cell, area_cells long).
    std::span<const int> cells() const { return {queue_.data(), static_cast<std::size_t>(used_cells_)}; }
    // Full-resolution pixel of a grid cell.
    cv::Point cell_pixel(int cell) const;

private:
    StereoCamera cam_;
    ObstacleParams p_;
    FloorEstimator floor_;
    FloorFit floor_fit_;
    int gcols_ = 0;
    int grows_ = 0;
    std::vector<float> d_; // cell disparity, 0 = none/floor
    std::vector<cv::Vec3f> p_vehicle_; // cell 3D point
    std::vector<int> label_;
    std::vector<int> queue_;
    int used_cells_ = 0;
    std::vector<float> scratch_;
    std::vector<Obstacle> obstacles_;
};

} // namespace ocellus::agv
