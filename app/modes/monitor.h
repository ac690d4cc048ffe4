#pragma once
// The `monitor` mode: image health of the (first) camera on every frame — mean level, under- and
// over-exposure, focus — and, off the frame path, the share of textured tiles a tracker could use.
// It is the embedded default: it exercises the whole runtime on a recording with real work per
// frame, and its report is what a person checks first when a camera is mounted.

#include "core/frame_stats.h"
#include "runtime/pipeline.h"
#include "runtime/slow_stage.h"

#include <memory>
#include <vector>

namespace ocellus {

struct MonitorFrameResult {
    int64_t t_ns = 0;
    FrameStatsResult stats;
    int textured_tiles = -1; // the newest texture result in effect at this frame, -1 before the first
    int tiles = 0;
};

class MonitorProcessor final : public ModeProcessor {
public:
    bool configure(
        const Config& config, const CameraInfo& camera, const ProcessorContext& context, std::string* why) override;
    void start() override;
    void process(int64_t frame_index, const Capture& capture) override;
    void stop() override;
    StageTimings stage_timings() const override;
    nlohmann::json results() const override;
    std::string status_text() const override;

    const std::vector<MonitorFrameResult>& frames() const { return frames_; }
    // The result of the newest processed frame (frame thread only).
    const MonitorFrameResult& last() const { return last_; }
    uint64_t frames_seen() const { return frames_seen_; }
    // FNV-1a over every per-frame result: equal digests mean identical results.
    uint64_t digest() const;

private:
    FrameStats stats_;
    TextureTiles texture_;
    ProcessorContext context_;
    int texture_every_ = 5;
    std::unique_ptr<SlowStage<Frame, TextureTilesResult>> texture_stage_;
    LatencyRecorder stats_ms_;
    TextureTilesResult latest_texture_;
    bool have_texture_ = false;
    std::vector<MonitorFrameResult> frames_; // reserved at configure; kept up to its capacity
    std::size_t capacity_ = 0;
    uint64_t frames_seen_ = 0;
    MonitorFrameResult last_;
};

} // namespace ocellus
