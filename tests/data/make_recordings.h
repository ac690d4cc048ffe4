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
//   agv/      stereo ASL, 32 pairs 320x240 grey at 16 Hz rendered by tests/agv/scene_renderer: a vehicle
//             driving straight at 0.75 m/s towards a box obstacle (2.0 m to 0.55 m ahead), floor lines
//             and wall landmarks; sensor.yaml per camera whose T_BS is the camera mounting in the
//             vehicle frame (height, tilt, baseline), odometry.csv (16 Hz)
//   slam/     stereo ASL, 56 pairs 320x240 grey at 2 Hz rendered by tests/slam/slam_sim: 1.1 laps of a
//             simulated office's corridor; sensor.yaml per camera (T_BS: camera in the robot frame),
//             odometry.csv (the simulated wheels, with noise) and gt.tum (the true pose per frame)
//   sar/      mono ASL, 30 frames 640x480 grey at 30 Hz from tests/sar/planar_sequence: graf1.png moving
//             in 3D over stuff.jpg while a hand sweeps over up to 56 % of it; sensor.yaml (f = 600),
//             object.png, groundtruth.txt (POT corners per frame) and occlusion.txt

#include <string>

namespace ocellus::testdata {

inline constexpr const char* kOpenCvDocData = "/usr/share/doc/opencv-doc/examples/data";

// Writes <out>/default, <out>/stereo, <out>/agv, <out>/slam and <out>/sar (none may exist yet). false with
// the reason on failure.
bool make_recordings(const std::string& opencv_data, const std::string& out, std::string* why);

// The agv recording alone into `dir` (which may not exist yet), at any size (the bundled one is
// 320x240; 640x480 for frame-rate measurements): the focal length scales with the width.
bool make_agv_recording(const std::string& dir, int width, int height, std::string* why);

} // namespace ocellus::testdata
