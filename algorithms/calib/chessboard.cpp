#include "calib/chessboard.h"

#include <opencv2/calib3d.hpp>
#include <opencv2/imgproc.hpp>

namespace ocellus::calib {

namespace {

constexpr int kMinViews = 3;
constexpr int kSubpixIterations = 30;
constexpr double kSubpixEpsilon = 0.01;

} // namespace

bool ChessboardParams::valid(std::string* why) const
{
    if (inner_corners.width < 2 || inner_corners.height < 2 || !(square_size_m > 0) || subpix_half_window_px < 1) {
        *why = "chessboard wants at least 2x2 inner corners, square_size_m > 0 and subpix_half_window_px >= 1";
        return false;
    }
    return true;
}

bool find_chessboard(const cv::Mat& grey, const ChessboardParams& params, std::vector<cv::Point2f>* corners)
{
    const int flags = cv::CALIB_CB_ADAPTIVE_THRESH | cv::CALIB_CB_NORMALIZE_IMAGE |
        (params.fast_check ? cv::CALIB_CB_FAST_CHECK : 0);
    if (!cv::findChessboardCorners(grey, params.inner_corners, *corners, flags)) {
        return false;
    }
    const int w = params.subpix_half_window_px;
    cv::cornerSubPix(grey, *corners, cv::Size(w, w), cv::Size(-1, -1),
        cv::TermCriteria(cv::TermCriteria::EPS | cv::TermCriteria::COUNT, kSubpixIterations, kSubpixEpsilon));
    return true;
}

bool calibrate_chessboard(
    const std::vector<cv::Mat>& greys, const ChessboardParams& params, ChessboardResult* out, std::string* why)
{
    if (!params.valid(why)) {
        return false;
    }
    std::vector<cv::Point3f> board;
    for (int r = 0; r < params.inner_corners.height; ++r) {
        for (int c = 0; c < params.inner_corners.width; ++c) {
            board.emplace_back(static_cast<float>(c * params.square_size_m), static_cast<float>(r * params.square_size_m), 0.0f);
        }
    }
    std::vector<std::vector<cv::Point3f>> object;
    std::vector<std::vector<cv::Point2f>> image;
    out->used.clear();
    cv::Size size;
    for (std::size_t i = 0; i < greys.size(); ++i) {
        const cv::Mat& g = greys[i];
        if (g.type() != CV_8UC1) {
            *why = "chessboard view " + std::to_string(i) + " is not 8-bit grey";
            return false;
        }
        if (size.area() == 0) {
            size = g.size();
        } else if (g.size() != size) {
            *why = "chessboard view " + std::to_string(i) + " differs in size from the first";
            return false;
        }
        std::vector<cv::Point2f> corners;
        if (find_chessboard(g, params, &corners)) {
            object.push_back(board);
            image.push_back(corners);
            out->used.push_back(static_cast<int>(i));
        }
    }
    if (static_cast<int>(image.size()) < kMinViews) {
        *why = "the board was found in " + std::to_string(image.size()) + " views, calibration needs " +
            std::to_string(kMinViews);
        return false;
    }
    cv::Mat K;
    cv::Mat D;
    std::vector<cv::Mat> rvecs;
    std::vector<cv::Mat> tvecs;
    const double rms = cv::calibrateCamera(object, image, size, K, D, rvecs, tvecs);
    CameraCalibration& c = out->calibration;
    c.image_width = size.width;
    c.image_height = size.height;
    c.camera_matrix = cv::Matx33d(K);
    D = D.reshape(1, 1);
    c.distortion.assign(D.ptr<double>(), D.ptr<double>() + D.cols);
    c.rms_px = rms;
    return c.valid(why);
}

} // namespace ocellus::calib
