#include "modes/monitor.h"

#include "core/latency.h"
#include "modes/mode_util.h"

#include <cstdio>
#include <algorithm>

namespace ocellus {

namespace {
// Results kept for the report when the length of the input is unknown (live): the last hour at 30 fps
// would be too much for a report, so keep the first few minutes and summarise the rest.
constexpr std::size_t kLiveResultCapacity = 10000;

} // namespace

bool MonitorProcessor::configure(
    const Config& config, const CameraInfo& /*camera*/, const ProcessorContext& context, std::string* why)
{
    FrameStatsParams sp;
    sp.dark_level = config.monitor.dark_level;
    sp.bright_level = config.monitor.bright_level;
    TextureTilesParams tp;
    tp.tile_px = config.monitor.tile_px;
    tp.min_eigenvalue = config.monitor.min_eigenvalue;
    if (!stats_.configure(sp, why) || !texture_.configure(tp, why)) {
        return false;
    }
    context_ = context;
    texture_every_ = std::max(1, config.monitor.texture_every);
    capacity_ = context.expected_frames > 0 ? static_cast<std::size_t>(context.expected_frames) : kLiveResultCapacity;
    frames_.reserve(capacity_);
    texture_stage_ = std::make_unique<SlowStage<Frame, TextureTilesResult>>(
        context.deterministic ? StageMode::Deterministic : StageMode::Live, context.detect_delay_frames,
        [this](const Frame& frame) { return texture_.process(frame.view()); });
    return true;
}

void MonitorProcessor::start()
{
    texture_stage_->start();
}

void MonitorProcessor::stop()
{
    texture_stage_->stop();
}

void MonitorProcessor::process(int64_t frame_index, const Capture& capture)
{
    const Frame& frame = capture.frames[0];
    const auto t0 = std::chrono::steady_clock::now();
    MonitorFrameResult r;
    r.t_ns = capture.t_ns;
    r.stats = stats_.process(frame.view());
    stats_ms_.record(ms_since(t0));

    if (frame_index % texture_every_ == 0) {
        texture_stage_->submit(frame_index, frame.share());
    }
    if (std::optional<TextureTilesResult> t = texture_stage_->collect(frame_index)) {
        latest_texture_ = *t;
        have_texture_ = true;
    }
    if (have_texture_) {
        r.textured_tiles = latest_texture_.textured_tiles;
        r.tiles = latest_texture_.tiles;
    }
    ++frames_seen_;
    last_ = r;
    if (frames_.size() < capacity_) {
        frames_.push_back(r);
    }
}

StageTimings MonitorProcessor::stage_timings() const
{
    return {{"stats", &stats_ms_}, {"texture", &texture_stage_->timing()}};
}

uint64_t MonitorProcessor::digest() const
{
    uint64_t h = kFnvOffset;
    for (const MonitorFrameResult& r : frames_) {
        const double values[] = {r.stats.mean_level, r.stats.dark_fraction, r.stats.bright_fraction, r.stats.focus};
        fnv1a(&h, &r.t_ns, sizeof r.t_ns);
        fnv1a(&h, values, sizeof values);
        fnv1a(&h, &r.textured_tiles, sizeof r.textured_tiles);
        fnv1a(&h, &r.tiles, sizeof r.tiles);
    }
    return h;
}

nlohmann::json MonitorProcessor::results() const
{
    nlohmann::json frames = nlohmann::json::array();
    for (const MonitorFrameResult& r : frames_) {
        frames.push_back({{"t_ns", r.t_ns}, {"mean_level", r.stats.mean_level},
            {"dark_fraction", r.stats.dark_fraction}, {"bright_fraction", r.stats.bright_fraction},
            {"focus", r.stats.focus}, {"textured_tiles", r.textured_tiles}, {"tiles", r.tiles}});
    }
    char digest_text[17];
    std::snprintf(digest_text, sizeof digest_text, "%016llx", static_cast<unsigned long long>(digest()));
    return {{"frames_seen", frames_seen_}, {"frames_kept", frames_.size()},
        {"texture_skipped", texture_stage_ ? texture_stage_->skipped() : 0},
        {"texture_delay_frames", context_.deterministic ? context_.detect_delay_frames : -1}, {"digest", digest_text},
        {"frames", frames}};
}

std::string MonitorProcessor::status_text() const
{
    char text[96];
    std::snprintf(text, sizeof text, "level %.0f, focus %.0f, texture %d/%d", last_.stats.mean_level, last_.stats.focus,
        last_.textured_tiles, last_.tiles);
    return text;
}

} // namespace ocellus
