#pragma once
// The `panorama` mode: panorama stitching with a real-time preview on the SAR tracker (Lee and Jang,
// ETRI Journal 40(2), 2018, section IV.3, Fig. 9; the algorithms in algorithms/sar/panorama.h).
//
//   frame thread:    frame -> PlanarTracker tracking the mosaic as its object (the sar.* tracker keys)
//                    -> live homography H_mosaic_from_cam -> PanoramaPreview (the mosaic with the live
//                    frame over it, every frame) -> Display (file sink or DRM)
//   detect worker:   the detection step against the current mosaic's model, as in the sar mode
//   blend worker:    on a capture (panorama.capture_every in replays, POST /api/panorama/capture, the
//                    button on gpio.panorama_line), blend_frame() of a copy of the frame by the live
//                    homography (seam, gain, multi-band), the new mosaic's model and detector, and the
//                    mosaic's PNG (panorama.output, written aside and renamed); the first frame starts the
//                    mosaic the same way. When the blend is back, the tracker is rebased onto the new
//                    mosaic and keeps tracking; a detection still running against the old one is void.
//   In replay a blend takes effect exactly panorama.blend_delay_frames after its capture and a detection
//   sar.detect_delay_frames after it started (results are reproducible); live, as soon as they finish.
//   A capture is refused (counted, with the reason in last_error) while nothing is tracked, while a
//   blend is running, and when blend_frame() refuses the frame (canvas limit, no match over the
//   overlap): the mosaic is never replaced by a worse one. POST /api/panorama/reset starts over from the
//   next frame. Known limit: blends, models and the mosaic's PNG allocate (on the blend worker; the
//   frame thread only swaps a pointer and frees the old mosaic).

#include "display/display.h"
#include "gpio/gpio.h"
#include "runtime/display_worker.h"
#include "runtime/pipeline.h"
#include "runtime/slow_stage.h"
#include "sar/detection.h"
#include "sar/panorama.h"
#include "sar/planar_tracker.h"

#include <opencv2/core/mat.hpp>

#include <array>
#include <atomic>
#include <cstdint>
#include <memory>
#include <string>
#include <vector>

namespace ocellus {

struct PanoramaFrameResult {
    int64_t t_ns = 0;
    int64_t frame = 0;
    bool tracking = false;
    int features = 0;
    bool capture = false; // a capture was asked for on this frame
    bool blend_started = false; // ... and handed to the blend worker
    bool blend_applied = false; // a finished blend became the mosaic on this frame
    int mosaic_frames = 0; // frames in the mosaic after this frame
    std::array<cv::Point2f, 4> outline_px {}; // the frame's outline in the mosaic, valid when tracking
};

struct PanoramaBlendRecord {
    int64_t captured_frame = -1;
    int64_t applied_frame = -1;
    bool ok = false;
    std::string error; // why the blend was refused
    int mosaic_width = 0;
    int mosaic_height = 0;
    int mosaic_frames = 0;
    cv::Point shift_px; // new mosaic pixel = old mosaic pixel + shift_px
    double overlap_fraction = 0;
    double overlap_residual = 0;
    double gain = 1;
    double blend_ms = 0; // the whole blend job (blend, model, PNG)
};

struct PanoramaCounters {
    uint64_t frames_tracked = 0;
    uint64_t frames_lost = 0;
    uint64_t captures_requested = 0;
    uint64_t captures_refused = 0; // not tracking, or a blend was running
    uint64_t blends_applied = 0;
    uint64_t blends_failed = 0; // refused by blend_frame() or the model
    uint64_t output_errors = 0; // the mosaic's PNG could not be written
    uint64_t resets = 0;
    uint64_t detections_run = 0;
    uint64_t detections_skipped = 0;
    uint64_t detections_void = 0; // finished against a mosaic that had been replaced
    uint64_t display_frames = 0;
    uint64_t display_errors = 0;
    uint64_t display_dropped = 0;
    uint64_t button_presses = 0;
    uint64_t gpio_errors = 0;
};

class PanoramaProcessor final : public ModeProcessor {
public:
    PanoramaProcessor() = default;
    ~PanoramaProcessor() override;
    PanoramaProcessor(const PanoramaProcessor&) = delete;
    PanoramaProcessor& operator=(const PanoramaProcessor&) = delete;

    bool configure(
        const Config& config, const CameraInfo& camera, const ProcessorContext& context, std::string* why) override;
    void start() override;
    void process(int64_t frame_index, const Capture& capture) override;
    void stop() override;
    StageTimings stage_timings() const override;
    nlohmann::json results() const override;
    std::string status_text() const override;

    // Any thread: a capture or a restart at the next frame.
    void request_capture() { capture_requests_.fetch_add(1, std::memory_order_relaxed); }
    void request_reset() { reset_requests_.fetch_add(1, std::memory_order_relaxed); }

    // Frame thread only, until the next process().
    const std::vector<PanoramaFrameResult>& frames() const { return frames_; }
    const PanoramaFrameResult& last() const { return last_; }
    const cv::Mat& preview() const { return preview_image_; }
    const sar::PlanarTracker& tracker() const { return tracker_; }
    const std::vector<PanoramaBlendRecord>& blends() const { return blends_; }
    const PanoramaCounters& counters() const { return counters_; }
    // The current mosaic (nullptr before the first frame's mosaic is made).
    const sar::Mosaic* mosaic() const { return current_ ? &current_->mosaic : nullptr; }
    uint64_t digest() const;
    GpioLines* gpio() const { return gpio_.get(); }
    const Display* display() const { return display_ ? &display_->display() : nullptr; }
    const std::string& last_error() const { return last_error_; }

private:
    void latch_display_counters(); // the display worker's counters into counters_ (display_ set)
    // A mosaic and what tracks it. The detector is used by the detection worker only (one detection in
    // flight at most per mosaic).
    struct MosaicModel {
        sar::Mosaic mosaic;
        sar::ObjectModel model;
        sar::Detector detector;
        uint64_t generation = 0;
    };
    struct BlendJob {
        int64_t frame = -1;
        bool start = false; // the frame starts a new mosaic
        cv::Mat frame_bgr;
        cv::Matx33d H_mosaic_from_frame = cv::Matx33d::eye();
        std::shared_ptr<const MosaicModel> base;
        uint64_t generation = 0; // of the result
        uint64_t epoch = 0; // resets before the capture
    };
    struct BlendDone {
        int64_t frame = -1;
        bool start = false;
        uint64_t epoch = 0;
        bool ok = false;
        std::string error;
        std::string output_error;
        std::shared_ptr<MosaicModel> next;
        sar::BlendOutcome outcome; // its mosaic moved into next
        double job_ms = 0;
    };
    struct DetectJob {
        int64_t tracker_frame = -1;
        cv::Mat grey;
        std::array<cv::Point2f, 4> quad {};
        int quad_points = 0;
        std::shared_ptr<MosaicModel> model;
    };
    struct DetectDone {
        sar::DetectionResult result;
        uint64_t generation = 0;
    };

    BlendDone run_blend(const BlendJob& job) const;
    void apply_blend(int64_t frame_index, BlendDone& done, PanoramaFrameResult* rec);
    bool poll_button();
    void show_preview();

    ProcessorContext context_;
    CameraInfo camera_;
    sar::DetectorParams detector_params_;
    sar::PlanarTrackerParams tracker_params_;
    sar::PanoramaParams panorama_params_;
    std::string output_path_;
    int capture_every_ = 0;
    int blend_delay_frames_ = 1;
    std::string display_backend_;
    std::shared_ptr<MosaicModel> current_;
    uint64_t next_generation_ = 1;
    uint64_t epoch_ = 0; // resets so far
    bool blend_in_flight_ = false;
    bool tracker_ready_ = false; // configured on the current mosaic
    sar::PlanarTracker tracker_;
    sar::PanoramaPreview preview_;
    cv::Mat bgr_; // this frame in colour
    cv::Mat preview_image_;
    cv::Mat snapshot_;
    std::unique_ptr<SlowStage<BlendJob, BlendDone>> blend_stage_;
    std::unique_ptr<SlowStage<DetectJob, DetectDone>> detect_stage_;
    std::unique_ptr<DisplayWorker> display_;
    std::unique_ptr<GpioLines> gpio_;
    int button_line_ = -1;
    std::atomic<uint32_t> capture_requests_ {0};
    std::atomic<uint32_t> reset_requests_ {0};
    uint32_t captures_taken_ = 0;
    uint32_t resets_taken_ = 0;
    LatencyRecorder track_ms_;
    LatencyRecorder preview_ms_;
    LatencyRecorder blend_ms_;
    PanoramaCounters counters_;
    std::vector<PanoramaFrameResult> frames_;
    std::vector<PanoramaBlendRecord> blends_;
    PanoramaFrameResult last_;
    std::size_t capacity_ = 0;
    uint64_t frames_seen_ = 0;
    std::string last_error_;
};

} // namespace ocellus
