#pragma once
// `ocellus calibrate projector`: the projector-camera calibration of the sar mode (calib/projector_calib.h,
// Gray-code structured light after Moreno and Taubin 2012) in two steps, with the projection and the
// capture done by any means in between:
//   1. write_projector_patterns() writes the images to project, NN.png numbered in the projection order
//      (00 white, 01 black, then the Gray code's column and row bits with their inverses);
//   2. calibrate_projector_captures() reads DIR/<pose>/NN.png (one folder per pose of the chessboard,
//      taken in name order; in each exactly the captures of every pattern under its pattern's name),
//      finds each pose's corners and their projector coordinates one pose at a time (only one pose's
//      images are held), calibrates, and writes the result file sar.projector_calibration reads.
// On the device, capture_projector_patterns() does the projection and capture of one pose: it shows each
// pattern on the configured display (the projector) and keeps the first camera frame whose timestamp is
// at least settle_ms after the pattern was on screen (a frame exposed while the previous pattern was up
// would decode wrongly), writing DIR/<pose>/NN.png.
// Errors: false with a message naming the folder, the file or the pose at fault.

#include "calib/projector_calib.h"
#include "camera/camera.h"
#include "display/display.h"

#include <opencv2/core/types.hpp>

#include <string>

namespace ocellus {

// "NN.png" for pattern index i.
std::string projector_pattern_file(int index);

// Writes the patterns of a projector of this size into dir (created if needed); refuses to replace a
// pattern file unless force.
bool write_projector_patterns(const std::string& dir, cv::Size projector, bool force, int* written, std::string* why);

struct ProjectorCalibrationRequest {
    std::string captures_dir;
    cv::Size projector_size;
    cv::Size board_inner_corners;
    double square_size_m = 0;
    std::string camera_calibration_path; // "": the camera is calibrated from the same poses
    std::string output_path;
    bool force = false; // replace an existing output file
};

struct ProjectorCaptureRequest {
    std::string pose_dir; // created; its captures are replaced only with force
    cv::Size projector_size;
    int settle_ms = 250; // after a pattern is on screen, before the frame that shows it is exposed
    int timeout_ms = 5000; // per pattern: no frame that new within this is an error
    bool force = false;
};

// One pose: every pattern shown on `display` (at least projector-sized), one camera frame kept per pattern
// (grey), written under its pattern's name. `written` counts the files.
bool capture_projector_patterns(Camera& camera, Display& display, const ProjectorCaptureRequest& request,
    int* written, std::string* why);

bool calibrate_projector_captures(
    const ProjectorCalibrationRequest& request, calib::ProjectorCalibration* result, std::string* why);

} // namespace ocellus
