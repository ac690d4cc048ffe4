#pragma once
// A 2D occupancy grid of the floor plane built from range rays (the `slam` mode casts one ray per sampled
// image column, from the camera to the nearest obstacle that stereo depth shows in that column), the map
// output the issue asks for next to the landmark map of the stereo SLAM (Herath, Kodagoda, Dissanayake,
// IROS 2006). Each cell holds the log-odds of being occupied; a ray lowers it by `miss` in every cell it
// crosses (Bresenham's line, end cell excluded) and raises it by `hit` in the end cell when the ray ended on
// an obstacle; both clamped to [min, max] so a cell can change its mind. Cells of a ray that lie outside
// the grid are skipped (the part inside is still used). The grid is written in the format of ROS
// map_server: an 8-bit PGM (P5, top row = largest y) with 0 for occupied, 254 for free, 205 for unknown,
// and a YAML file with image, resolution, origin (the world pose of the lower-left cell's corner), negate,
// occupied_thresh, free_thresh.
// Limits: the rays are taken as exact (no range noise model); the robot's pose uncertainty is ignored;
// the grid does not grow (cells beyond its bounds are lost).

#include <cstdint>
#include <span>
#include <string>
#include <vector>

namespace ocellus::slam {

struct OccupancyGridParams {
    double resolution_m = 0.05; // side of a cell
    double size_x_m = 20.0;
    double size_y_m = 20.0;
    double origin_x_m = -10.0; // world position of the lower-left corner of cell (0, 0)
    double origin_y_m = -10.0;
    float log_odds_hit = 0.85f; // added at the end of a ray that hit something
    float log_odds_miss = -0.4f; // added along a ray
    float log_odds_min = -2.0f;
    float log_odds_max = 3.5f;
    double occupied_thresh = 0.65; // map_server: p above this is occupied
    double free_thresh = 0.196; // p below this is free

    bool valid(std::string* why) const;
};

class OccupancyGrid {
public:
    // Sizes the grid (all unknown). False with the reason on bad parameters.
    bool configure(const OccupancyGridParams& params, std::string* why);
    void clear();

    // A ray from (x0, y0) to (x1, y1), world metres: free along it, occupied at its end when `hit`.
    void integrate_ray(double x0_m, double y0_m, double x1_m, double y1_m, bool hit);

    int width_cells() const { return width_; }
    int height_cells() const { return height_; }
    // The cell holding world point (x, y); false outside the grid.
    bool cell_of(double x_m, double y_m, int* ix, int* iy) const;
    float log_odds(int ix, int iy) const { return cells_[static_cast<std::size_t>(iy) * width_ + ix]; }
    // Every cell's log odds, row by row from the lowest y (width_cells() per row).
    std::span<const float> cells() const { return cells_; }
    // The log odds above which a cell is occupied, below which it is free (occupied_thresh, free_thresh).
    float occupied_log_odds() const;
    float free_log_odds() const;
    // 1 - 1 / (1 + exp(log_odds)).
    double probability(int ix, int iy) const;
    // Cells whose probability is above occupied_thresh / below free_thresh.
    int occupied_cells() const;
    int free_cells() const;
    const OccupancyGridParams& params() const { return params_; }

    // The PGM image (P5 header + rows, top row = largest y) and the YAML naming `image_name` (the files
    // are written by the caller).
    std::string pgm() const;
    std::string yaml(const std::string& image_name) const;

private:
    void add(int ix, int iy, float delta);

    OccupancyGridParams params_;
    int width_ = 0;
    int height_ = 0;
    std::vector<float> cells_; // row iy = 0 is the lowest y
};

} // namespace ocellus::slam
