#pragma once
// The `mot` mode: multi-target tracking of Cai, de Freitas and Little on every colour frame.
//
//   frame thread:  frame -> MultiTargetTracker (one particle filter per target, AR(2) dynamics on the
//                  ground plane, association in ground coordinates, colour model + mean-shift) -> tracks
//   worker thread: SlowStage running the person detector (HOG or a cascade, algorithms/mot/detector.h)
//                  on every mot.detect_every-th frame; its detections reach the tracker when they are
//                  ready (live) or exactly detect_delay_frames later (deterministic replay)
//   or, with mot.detector = "file", a MOTChallenge det.txt read at configure, frame n's detections
//   at frame n (no worker).
//
// The ground plane: image coordinates unless mot.ground_homography gives the image-to-ground
// homography (row-major h11..h33). Results: per frame the detections used and every track (id and box);
// the digest covers them all, so two replays can be compared by one number.

#include "mot/detector.h"
#include "mot/metrics.h"
#include "mot/tracker.h"
#include "runtime/pipeline.h"
#include "runtime/slow_stage.h"

#include <memory>
#include <span>
#include <vector>

namespace ocellus {

struct MotTrackRecord {
    int id = 0;
    float left_px = 0, top_px = 0, width_px = 0, height_px = 0;
};

struct MotFrameResult {
    int64_t t_ns = 0;
    int64_t frame = 0;
    int detections = 0; // given to the tracker at this frame
    int tracks = 0;
    std::size_t first_track = 0; // into MotProcessor::track_records()
};

class MotProcessor final : public ModeProcessor {
public:
    bool configure(
        const Config& config, const CameraInfo& camera, const ProcessorContext& context, std::string* why) override;
    void start() override;
    void process(int64_t frame_index, const Capture& capture) override;
    void stop() override;
    StageTimings stage_timings() const override;
    nlohmann::json results() const override;
    std::string status_text() const override;

    const std::vector<MotFrameResult>& frames() const { return frames_; }
    const std::vector<MotTrackRecord>& track_records() const { return records_; }
    // The tracks and detections of the newest frame (frame thread only, until the next process()).
    std::span<const mot::TrackOutput> last_tracks() const
    {
        return {tracker_.tracks(), static_cast<std::size_t>(tracker_.track_count())};
    }
    std::span<const mot::Detection> last_detections() const { return {current_.data(), current_count_}; }
    uint64_t frames_seen() const { return frames_seen_; }
    uint64_t digest() const;
    // The tracks of every kept frame as MOTChallenge result lines (frame,id,left,top,w,h,-1,-1,-1,-1).
    std::vector<mot::MotBox> result_boxes() const;

private:
    ProcessorContext context_;
    mot::TrackerParams params_;
    mot::MultiTargetTracker tracker_;
    mot::PersonDetector detector_;
    std::unique_ptr<SlowStage<Frame, std::vector<mot::Detection>>> detect_stage_;
    bool from_file_ = false;
    std::vector<mot::MotBox> file_detections_; // sorted by frame
    std::size_t file_next_ = 0;
    int detect_every_ = 1;
    std::vector<mot::Detection> current_; // detections for this frame, sized at configure
    std::size_t current_count_ = 0;
    LatencyRecorder track_ms_;
    std::vector<MotFrameResult> frames_;
    std::vector<MotTrackRecord> records_;
    std::size_t capacity_ = 0;
    uint64_t frames_seen_ = 0;
    uint64_t failed_frames_ = 0;
    uint64_t detections_total_ = 0;
    int max_id_ = 0;
    std::string last_error_;
};

} // namespace ocellus
