#pragma once
// Re-creates the bundled test recordings (tests/data/recordings/) from opencv-doc sample images,
// deterministically: fixed motion, fixed RNG seeds, the RecordingWriter of drivers/recording.
//
//   default/  mono ASL, 20 frames 640x480 grey at 30 Hz from t = 1700000000000000000 ns: graf1.png
//             moving under a smooth homography (written per frame to homography.csv: row-major H
//             mapping graf1 grey pixels to frame pixels), with sensor.yaml, odometry.csv (30 Hz) and
//             gpio.csv (6 edges)
//   stereo/   stereo ASL, 20 pairs 320x240 grey at 20 Hz: aloeL/aloeR.jpg cropped to 4:3, scaled and
//             shifted by a few pixels per frame, with sensor.yaml per camera and odometry.csv

#include <string>

namespace ocellus::testdata {

inline constexpr const char* kOpenCvDocData = "/usr/share/doc/opencv-doc/examples/data";

// Writes <out>/default and <out>/stereo (neither may exist yet). false with the reason on failure.
bool make_recordings(const std::string& opencv_data, const std::string& out, std::string* why);

} // namespace ocellus::testdata
