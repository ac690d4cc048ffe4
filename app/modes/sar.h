#pragma once
// The `sar` mode: a projector-camera unit tracks a planar object and projects an image onto it (Lee and
// Jang, "Robust Multithreaded Object Tracker through Occlusions for Spatial Augmented Reality", ETRI
// Journal 40(2), 2018; the algorithms in algorithms/sar/).
//
//   frame thread:  frame -> PlanarTracker (pyramidal LK, the new features of a finished detection moved
//                  in by eq. 9-10, outlier filter with the adaptive threshold t_nor * s, PnP -> X_w)
//                  -> projector pose X X_w -> ProjectionRenderer (I_p = M_p X X_w I_w, a perspective
//                  warp of the content into the projector frame) -> Display (file sink or DRM)
//   worker thread: SlowStage running the detection step (ORB + ratio-test matching + RANSAC check) on a
//                  copy of the grey frame, whenever fewer than sar.min_tracked features are tracked or
//                  every sar.detect_every frames; in replay its result reaches the tracker exactly
//                  sar.detect_delay_frames later (deterministic), live as soon as it is ready
//   GPIO:          the projector-enable output (gpio.projector_line) is active while the object is tracked
//                  with a pose and the projection went to the display, inactive when it is lost and at
//                  stop (the display then shows black)
//
// Camera intrinsics come from sar.camera_calibration or the camera itself (a recording's sensor.yaml);
// the projector's intrinsics, resolution and X = T_proj_from_cam from sar.projector_calibration, or by
// default a projector at the camera with the camera's intrinsics and resolution (what a replay without a
// projector can check: the projection then lies on the object's image). The display runs on a thread of
// its own when live (a DRM page flip waits for a vertical blank; the frame thread only renders into a
// free buffer and hands it over, runtime/display_worker.h), on the frame thread in replay. Known limit:
// the detection result's vectors are allocated by the worker and freed on the frame thread.

#include "display/display.h"
#include "gpio/gpio.h"
#include "runtime/display_worker.h"
#include "runtime/pipeline.h"
#include "runtime/slow_stage.h"
#include "sar/detection.h"
#include "sar/planar_tracker.h"
#include "sar/pose.h"
#include "sar/threshold.h"

#include <opencv2/core/mat.hpp>

#include <array>
#include <cstdint>
#include <memory>
#include <string>
#include <vector>

namespace ocellus {

// The projector-camera geometry the mode uses.
struct SarGeometry {
    cv::Matx33d K_cam = cv::Matx33d::eye();
    std::vector<double> dist_cam; // OpenCV order, empty: none
    int projector_width = 0;
    int projector_height = 0;
    cv::Matx33d K_proj = cv::Matx33d::eye();
    sar::RigidTransform T_proj_from_cam; // X
};

// Reads sar.projector_calibration: projector_width, projector_height, projector_matrix (3x3) and
// T_proj_from_cam (4x4, rigid, metres) from an OpenCV FileStorage YAML, as `ocellus calibrate projector`
// writes it (calib::read_projector_calibration_yaml). False with the reason (naming the file and the node)
// when a node is missing or unusable.
bool read_projector_calibration(const std::string& path, SarGeometry* geometry, std::string* why);

// The detection and tracking steps' parameters from the sar.* keys (the panorama mode tracks its mosaic
// with the same keys).
sar::DetectorParams sar_detector_params(const SarConfig& c);
sar::PlanarTrackerParams sar_tracker_params(const SarConfig& c, const CameraInfo& camera, sar::ThresholdMethod method);

// The output display of a mode (display.backend: file, drm, none; auto: file in replay, drm otherwise)
// at width x height; `size_from` names where the size comes from, for the error of a smaller DRM mode.
// *out stays empty for "none".
bool open_output_display(const Config& config, int width, int height, const std::string& size_from,
    std::unique_ptr<Display>* out, std::string* backend, std::string* why);

struct SarFrameResult {
    int64_t t_ns = 0;
    int64_t frame = 0;
    bool tracking = false;
    bool pose_ok = false;
    bool projector_on = false; // the enable line (or, without one, the projection) was on after this frame
    bool detection_started = false; // a detection step was handed to the worker on this frame
    bool detection_arrived = false; // a detection result reached the tracker on this frame
    int features = 0;
    int added = 0;
    int duplicates = 0;
    int64_t display_frame = -1; // replay: the display's frame counter of this frame's projection, -1: none shown
    double threshold_px = 0;
    double t_nor = 0;
    std::array<cv::Point2f, 4> corners_px {}; // TL, TR, BR, BL, valid when tracking
    sar::RigidTransform T_cam_from_world; // valid when pose_ok
    sar::RigidTransform T_proj_from_world;
};

struct SarCounters {
    uint64_t frames_tracked = 0;
    uint64_t frames_lost = 0; // frames without a valid object homography
    uint64_t losses = 0; // tracked -> lost transitions
    uint64_t detections_run = 0; // handed to the worker
    uint64_t detections_skipped = 0; // due but not run: the live worker was busy
    uint64_t detections_applied = 0; // results the tracker took
    uint64_t detections_empty = 0; // results without a match
    uint64_t detections_rejected = 0; // results for a frame the tracker no longer waited for
    uint64_t features_added = 0;
    uint64_t duplicates = 0;
    uint64_t display_frames = 0; // projections and black frames shown
    uint64_t display_errors = 0;
    uint64_t display_dropped = 0; // live: replaced by a newer projection before the display took it
    uint64_t projector_enables = 0; // edges of the enable line to active
    uint64_t projector_disables = 0;
    uint64_t gpio_errors = 0;
};

class SarProcessor final : public ModeProcessor {
public:
    SarProcessor() = default;
    ~SarProcessor() override;
    SarProcessor(const SarProcessor&) = delete;
    SarProcessor& operator=(const SarProcessor&) = delete;

    bool configure(
        const Config& config, const CameraInfo& camera, const ProcessorContext& context, std::string* why) override;
    void start() override;
    void process(int64_t frame_index, const Capture& capture) override;
    void stop() override;
    StageTimings stage_timings() const override;
    nlohmann::json results() const override;
    std::string status_text() const override;

    const std::vector<SarFrameResult>& frames() const { return frames_; }
    // The newest frame's result (also when frames() is full), its tracked features and the projection
    // image (projector-sized BGR, valid when that frame had a pose): frame thread only, until the next
    // process().
    const SarFrameResult& last() const { return last_; }
    const sar::PlanarTracker& tracker() const { return tracker_; }
    const cv::Mat& projection() const { return renderer_.image(); }
    double object_width_m() const { return object_width_m_; }
    const SarCounters& counters() const { return counters_; }
    const SarGeometry& geometry() const { return geometry_; }
    uint64_t digest() const;
    // The projector output and the enable line (nullptr when not configured), for tests and the status.
    const Display* display() const { return display_ ? &display_->display() : nullptr; }
    GpioLines* gpio() const { return gpio_.get(); }
    int projector_line() const { return projector_line_; }
    bool projector_on() const { return projector_on_; }

private:
    // The detection step's input: a header onto snapshot_ (one detection is in flight at most: the
    // tracker starts the next only after the result of the last one arrived).
    struct DetectJob {
        int64_t tracker_frame = -1;
        cv::Mat grey;
        std::array<cv::Point2f, 4> quad {};
        int quad_points = 0;
    };

    void set_projector(bool on);
    void show_black();
    void take_display_counters();

    ProcessorContext context_;
    std::string threshold_method_;
    std::string display_backend_;
    SarGeometry geometry_;
    cv::Mat content_; // BGR, what is projected onto the object
    sar::ObjectModel model_;
    sar::Detector detector_; // worker thread only, once started
    sar::PlanarTracker tracker_;
    sar::ProjectionRenderer renderer_;
    std::unique_ptr<SlowStage<DetectJob, sar::DetectionResult>> detect_stage_;
    cv::Mat snapshot_; // the grey frame a detection runs on
    std::unique_ptr<DisplayWorker> display_; // its own thread live, the frame thread in replay
    std::unique_ptr<GpioLines> gpio_;
    int projector_line_ = -1;
    bool projector_on_ = false;
    bool showing_ = false; // the display shows a projection (not black)
    bool was_tracking_ = false;
    LatencyRecorder track_ms_; // LK and the transfer of new features
    LatencyRecorder filter_ms_; // outlier filter and threshold decision
    LatencyRecorder pnp_ms_;
    LatencyRecorder render_ms_;
    SarCounters counters_;
    std::vector<SarFrameResult> frames_;
    SarFrameResult last_;
    double object_width_m_ = 0;
    std::size_t capacity_ = 0;
    uint64_t frames_seen_ = 0;
    std::string last_error_;
};

} // namespace ocellus
