#pragma once
// Chessboard calibration, the reference the rotation calibration is compared with: inner corners found
// by cv::findChessboardCorners (adaptive threshold, normalised image) and refined by cv::cornerSubPix,
// then Zhang's method as implemented by cv::calibrateCamera (k1 k2 p1 p2 k3). Views where the board
// is not found are skipped and listed. Limits: one planar board of known geometry; no per-view
// outlier rejection.
// Errors follow the algorithms/ convention: bool with a message in *why.

#include "calib/calib_io.h"

#include <opencv2/core/mat.hpp>

#include <string>
#include <vector>

namespace ocellus::calib {

struct ChessboardParams {
    cv::Size inner_corners{9, 6};
    double square_size_m = 0.025; // scales the extrinsics only, not K
    int subpix_half_window_px = 11;
    bool fast_check = false; // cv::CALIB_CB_FAST_CHECK: give up quickly on a view without a board
    bool valid(std::string* why) const;
};

struct ChessboardResult {
    CameraCalibration calibration; // rms_px is calibrateCamera's RMS reprojection error
    std::vector<int> used; // indices of the views where the board was found
};

bool find_chessboard(const cv::Mat& grey, const ChessboardParams& params, std::vector<cv::Point2f>* corners);
bool calibrate_chessboard(
    const std::vector<cv::Mat>& greys, const ChessboardParams& params, ChessboardResult* out, std::string* why);

} // namespace ocellus::calib
