#pragma once
// Person detectors that feed the multi-target tracker (tracker.h). The paper detects hockey players
// with a boosted cascade; Ocellus offers OpenCV's two trained pedestrian detectors:
//   Hog      Dalal and Triggs' HOG + linear SVM people detector (cv::HOGDescriptor's default), whose
//            64x128 window finds people about 100 px tall and taller;
//   Cascade  a Viola-Jones cascade (cv::CascadeClassifier), by default OpenCV's full-body Haar cascade.
// The image is resized by `scale` first (above 1 finds smaller people, costs more), and boxes come
// back in the input image's pixels, at most max_detections of them, strongest first. Detection is slow
// (tens to hundreds of milliseconds): the mot mode runs it on a worker thread.

#include "mot/tracker.h"

#include <opencv2/core/mat.hpp>
#include <opencv2/objdetect.hpp>

#include <string>
#include <vector>

namespace ocellus::mot {

enum class DetectorKind { Hog, Cascade };

struct DetectorParams {
    DetectorKind kind = DetectorKind::Hog;
    std::string cascade_file = "/usr/share/opencv4/haarcascades/haarcascade_fullbody.xml";
    double scale = 1.0; // resize factor before detection, 0.25..4
    double hog_hit_threshold = 0.0; // SVM margin; higher: fewer, surer detections
    int cascade_min_neighbours = 3;
    int max_detections = 64;
    bool valid(std::string* why) const;
};

class PersonDetector {
public:
    // Loads the model (the cascade file may be missing or unreadable: false with the path).
    bool configure(const DetectorParams& params, std::string* why);
    // bgr: CV_8UC3. Replaces `out` with the detections.
    void detect(const cv::Mat& bgr, std::vector<Detection>* out);

private:
    DetectorParams p_;
    cv::HOGDescriptor hog_;
    cv::CascadeClassifier cascade_;
    cv::Mat grey_;
    cv::Mat scaled_;
    std::vector<cv::Rect> rects_;
    std::vector<double> weights_;
    std::vector<int> levels_;
    std::vector<double> level_weights_;
};

} // namespace ocellus::mot
