#pragma once
// Self-similar landmarks (Briggs, Scharstein et al., ICRA 2000, as modified by Cucchiara et al., Sec. 3.2
// and Sec. 4). The pattern is the square wave S(2 log2(x / x_min)) for x in [x_min, 8 x_min]: six bars,
// each sqrt(2) times wider than the one before, dark first. Seen from any distance it keeps the property
// that the intensity at x equals the intensity at 2x and is opposite to the intensity at sqrt(2) x, with x
// measured from the pattern's origin (x = 0, left of the first bar), because a camera maps a fronto-
// parallel pattern, and a floor pattern along an image row, linearly to image columns. The detector tests
// this along image rows: for each origin column and each window length L (the pattern's right end is at
// origin + L), twelve samples placed in log space at 1/4 and 3/4 of each bar give a signed contrast
// between opposite bars and a dissimilarity between similar ones. The window is variable (the paper's
// change to Briggs' fixed window), geometric from `min_window_px` to `max_window_px`, which finds the
// landmarks from 0.8 to 6 m on the floor and on walls. Row hits of equal origin and window are grouped
// into one landmark; its bar code, a band below the pattern (a dark guard cell, four data cells, dark =
// 1, most significant first, a bright guard cell), gives its ID; the disparity over the pattern gives its
// distance by triangulation, and its width in metres checks that the size fits the design.
// Speed: for each row and window, 16 origins at a time (OpenCV universal intrinsics: SSE2 or NEON) pass
// through the score's early test and a bound on its signed contrast; only the few that pass both are
// scored exactly, so the hits are the same as scoring every origin.
//
// Limits: the rows must cross the pattern (roll below ~10 degrees); landmarks viewed more than ~50 degrees
// off their normal compress below the width check; 16 IDs.

#include "agv/geometry.h"

#include <opencv2/core/mat.hpp>

#include <array>
#include <cstddef>
#include <span>
#include <string>
#include <vector>

namespace ocellus::agv {

constexpr int kLandmarkBars = 6; // three octaves, two bars per octave
constexpr std::size_t kLandmarkSamples = 2 * static_cast<std::size_t>(kLandmarkBars); // two per bar
constexpr int kLandmarkCodeBits = 4;
constexpr int kLandmarkIds = 1 << kLandmarkCodeBits;
constexpr int kLandmarkCodeCells = kLandmarkCodeBits + 2; // guard, bits, guard

struct LandmarkDesign {
    double width_m = 0.5; // across, the six bars of the pattern (x_min to 8 x_min)
    double pattern_height_m = 0.3;
    double code_height_m = 0.2; // the bar code band, directly below (or nearer, on the floor)

    bool valid(std::string* why) const;
};

// Paint of a landmark at (s, t): s in [0, 1) across from the pattern's left edge, t_m down from the
// pattern band's centre line. Returns 0 (dark), 1 (bright) or -1 (outside the landmark).
int landmark_paint(const LandmarkDesign& design, int id, double s, double t_m);

struct LandmarkParams {
    LandmarkDesign design;
    int row_step_px = 2; // rows scanned
    int min_window_px = 20; // window length (origin to the pattern's right end), smallest and largest
    int max_window_px = 600;
    double window_ratio = 1.12; // between successive window lengths (the samples tolerate 1/8 octave)
    double min_contrast = 40.0; // grey levels between opposite bars
    double max_dissimilarity = 0.35; // mean difference of similar samples over the contrast
    int min_rows = 3; // hits in this many scanned rows make a landmark
    double min_width_ratio = 0.5; // triangulated width over the design width, accepted range
    double max_width_ratio = 1.4;
    int max_hits = 8192;
    int max_landmarks = 16;

    bool valid(std::string* why) const;
};

struct LandmarkDetection {
    int id = -1;
    double u_left_px = 0.0; // pattern extent in the image
    double u_right_px = 0.0;
    int row_top_px = 0;
    int row_bottom_px = 0;
    double contrast = 0.0;
    double disparity_px = 0.0; // median over the pattern; 0 when unknown
    cv::Vec3d p_vehicle_m; // the pattern's centre, triangulated
    double range_m = 0.0; // horizontal distance from the vehicle origin
    double bearing_rad = 0.0; // atan2(y, x) in the vehicle frame
    double width_m = 0.0; // triangulated pattern width
};

class LandmarkDetector {
public:
    bool configure(const StereoCamera& cam, const LandmarkParams& params, std::string* why);
    // left: CV_8UC1; disparity_q4 CV_16S 1/16 px and valid CV_8U, or empty Mats (no triangulation, IDs only).
    std::span<const LandmarkDetection> process(const cv::Mat& left, const cv::Mat& disparity_q4, const cv::Mat& valid);

private:
    struct Hit {
        int row;
        float origin;
        float window_px;
        float contrast;
    };
    struct Cluster {
        int first_row;
        int last_row;
        int rows;
        double origin_sum;
        double window_px_sum;
        double contrast_sum;
        double last_window_px; // the newest hit: the cluster's reference
        double last_origin;
    };
    static bool overlap(const Hit& a, const Hit& b);
    float pattern_score(const uint8_t* row, int u0, const std::array<int, kLandmarkSamples>& off, bool* pass) const;
    // Fits the origin and window of a cluster finely on its rows (sub-window steps).
    // origin(row) = origin + origin_per_row (row - row_mid), likewise the window length.
    struct Model {
        double row_mid = 0.0;
        double origin = 0.0;
        double origin_per_row = 0.0;
        double window_px = 0.0;
        double window_per_row = 0.0;
        double origin_at(double row) const { return origin + origin_per_row * (row - row_mid); }
        double window_at(double row) const { return window_px + window_per_row * (row - row_mid); }
    };
    Model fit_model(int cluster) const;
    void refine(const cv::Mat& left, const Cluster& c, Model* m) const;
    bool decode(const cv::Mat& left, int cluster, LandmarkDetection* out) const;

    StereoCamera cam_;
    LandmarkParams p_;
    std::vector<int> windows_px_;
    std::vector<std::array<int, kLandmarkSamples>> offsets_;
    std::vector<Hit> hits_;
    std::vector<Hit> row_hits_;
    std::vector<int> hit_cluster_;
    std::vector<int> order_;
    std::vector<Cluster> clusters_;
    std::vector<float> scratch_;
    std::vector<LandmarkDetection> found_;
};

} // namespace ocellus::agv
