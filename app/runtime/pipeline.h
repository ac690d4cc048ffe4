#pragma once
// The pipeline runtime: a capture thread feeding a frame loop, and the mode's processor.
//
//   capture thread:  Camera::next() -> Capture (zero-copy frame handles) -> LatestValue queue
//   frame thread:    queue -> ModeProcessor::process() -> results, watchdog, status
//   worker threads:  owned by the processor (SlowStage), for detectors off the frame path
//
// Live sources use a latest-value queue that drops the older frame (counted) when the frame loop
// falls behind. Replay as fast as possible blocks the capture thread instead, so every recorded
// frame is processed and slow stages run in deterministic mode: two replays give identical results.

#include "camera/camera.h"
#include "config/config.h"
#include "core/latency.h"
#include "runtime/notify.h"

#include <nlohmann/json.hpp>

#include <cstdint>
#include <string>
#include <utility>
#include <vector>

namespace ocellus {

struct ProcessorContext {
    bool deterministic = false; // replay as fast as possible
    int detect_delay_frames = 2; // deterministic slow-stage delay
    int64_t expected_frames = 0; // for reserving result buffers; 0 when unknown (live)
};

using StageTimings = std::vector<std::pair<std::string, const LatencyRecorder*>>;

// What a mode does with each capture. Called from the frame thread only, except where noted.
class ModeProcessor {
public:
    virtual ~ModeProcessor() = default;
    virtual bool configure(
        const Config& config, const CameraInfo& camera, const ProcessorContext& context, std::string* why) = 0;
    virtual void start() { } // start worker threads
    virtual void process(int64_t frame_index, const Capture& capture) = 0;
    virtual void stop() { } // join worker threads; results stay readable
    virtual StageTimings stage_timings() const = 0;
    virtual nlohmann::json results() const = 0;
    virtual std::string status_text() const = 0; // a few words for systemd's STATUS= line
};

// What the frame loop knows right after the mode processed a capture.
struct FrameObservation {
    int64_t frame_index = 0;
    const Capture* capture = nullptr; // still holding its frames; share() one to keep it
    double process_ms = 0.0; // ModeProcessor::process() for this capture
    uint64_t frames_processed = 0; // including this one
    uint64_t queue_drops = 0;
    int queue_depth = 0; // captures waiting for the frame loop
    uint64_t stalls = 0;
    CameraCounters camera;
};

// Sees every processed frame, on the frame thread, before its buffers go back to the camera.
// frame_processed() must neither allocate nor block: hand frames to other threads through a
// LatestValue (runtime/queue.h). Its time counts in PipelineResult::frame_ms.
class FrameObserver {
public:
    virtual ~FrameObserver() = default;
    virtual void frame_processed(const FrameObservation& observation, const ModeProcessor& processor) = 0;
};

struct PipelineOptions {
    bool deterministic = false;
    FrameObserver* observer = nullptr; // optional, not owned
    int64_t max_frames = 0; // 0: until the input ends or a stop is requested
    int timeout_ms = 1000; // a capture wait longer than this is a stall
};

struct PipelineResult {
    bool ok = true;
    std::string error; // why the run ended early, when !ok
    uint64_t frames_in = 0; // captures delivered by the camera
    uint64_t frames_processed = 0;
    uint64_t frames_dropped = 0; // camera drops + frames replaced in the queue
    uint64_t queue_drops = 0;
    uint64_t stalls = 0;
    double wall_s = 0.0;
    double fps = 0.0; // processed frames per wall-clock second
    CameraCounters camera;
    LatencyRecorder capture_ms; // time spent in Camera::next()
    LatencyRecorder frame_ms; // whole frame-loop iteration
};

// Runs until the input ends, max_frames are processed, a stop is requested, or the camera fails.
void run_pipeline(Camera& camera, ModeProcessor& processor, const PipelineOptions& options, Notifier& notifier,
    PipelineResult* result);

// The replay report: frames_in, frames_processed, frames_dropped, stages, camera counters and the
// mode's results.
nlohmann::json make_report(
    const PipelineResult& result, const ModeProcessor& processor, const CameraInfo& info, const std::string& mode);

} // namespace ocellus
