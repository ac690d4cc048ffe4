#include "runtime/pipeline.h"

#include "runtime/log.h"
#include "runtime/queue.h"
#include "runtime/signals.h"

#include <atomic>
#include <chrono>
#include <cinttypes>
#include <cstdio>
#include <thread>

namespace ocellus {

namespace {

using Clock = std::chrono::steady_clock;
constexpr auto kPollPeriod = std::chrono::milliseconds(100);

} // namespace

void run_pipeline(Camera& camera, ModeProcessor& processor, const PipelineOptions& options, Notifier& notifier,
    PipelineResult* result)
{
    LatestValue<Capture> queue(options.deterministic ? Backpressure::Block : Backpressure::DropOldest);
    std::atomic<bool> capture_failed {false};
    std::string capture_error;
    std::atomic<uint64_t> stalls {0};

    const auto start_time = Clock::now();
    if (int rc = camera.start(); rc < 0) {
        result->ok = false;
        result->error = "camera " + camera.info().name + " did not start: " + camera.last_error();
        return;
    }
    processor.start();

    // The capture thread polls with a short timeout so that it sees a stop request quickly; a
    // stall is a whole timeout_ms without a frame.
    std::thread capture_thread([&] {
        const int poll_ms = static_cast<int>(kPollPeriod.count());
        int waited_ms = 0;
        uint64_t delivered = 0;
        while (
            !stop_requested() && (options.max_frames == 0 || delivered < static_cast<uint64_t>(options.max_frames))) {
            Capture capture;
            const auto t0 = Clock::now();
            const int rc = camera.next(capture, poll_ms);
            if (rc == -EAGAIN) {
                waited_ms += poll_ms;
                if (waited_ms >= options.timeout_ms) {
                    stalls.fetch_add(1);
                    OCELLUS_LOG_WARNING("camera %s: no frame for %d ms", camera.info().name.c_str(), waited_ms);
                    waited_ms = 0;
                }
                continue;
            }
            waited_ms = 0;
            if (rc == -ENODATA) {
                break;
            }
            if (rc < 0) {
                capture_error = camera.last_error();
                capture_failed.store(true);
                break;
            }
            result->capture_ms.record(ms_since(t0));
            ++delivered;
            if (!queue.publish(std::move(capture))) {
                break;
            }
        }
        queue.close();
    });

    int64_t frame_index = 0;
    auto last_status = Clock::now();
    uint64_t frames_at_status = 0;
    while (true) {
        std::optional<Capture> capture = queue.take(kPollPeriod);
        if (!capture) {
            if (queue.closed() || stop_requested()) {
                break;
            }
            continue;
        }
        const auto t0 = Clock::now();
        processor.process(frame_index, *capture);
        if (options.observer != nullptr) {
            FrameObservation observation;
            observation.frame_index = frame_index;
            observation.capture = &*capture;
            observation.process_ms = ms_since(t0);
            observation.frames_processed = result->frames_processed + 1;
            observation.queue_drops = queue.dropped();
            observation.queue_depth = queue.depth();
            observation.stalls = stalls.load();
            observation.camera = camera.counters();
            options.observer->frame_processed(observation, processor);
        }
        capture->reset(); // return the buffers before waiting for the next capture
        result->frame_ms.record(ms_since(t0));
        ++frame_index;
        ++result->frames_processed;

        const auto now = Clock::now();
        notifier.ready();
        notifier.frame_processed(now);
        if (notifier.enabled() && now - last_status >= std::chrono::seconds(1)) {
            const double fps = static_cast<double>(result->frames_processed - frames_at_status) /
                std::chrono::duration<double>(now - last_status).count();
            char text[160];
            std::snprintf(text, sizeof text, "%.1f fps, %" PRIu64 " frames, %" PRIu64 " dropped, %s", fps,
                result->frames_processed, static_cast<uint64_t>(queue.dropped() + camera.counters().drops),
                processor.status_text().c_str());
            notifier.status(text, now, true);
            last_status = now;
            frames_at_status = result->frames_processed;
        }
        if (stop_requested()) {
            break;
        }
    }
    queue.close();
    capture_thread.join();
    camera.stop();
    processor.stop();

    result->wall_s = std::chrono::duration<double>(Clock::now() - start_time).count();
    result->fps = result->wall_s > 0 ? static_cast<double>(result->frames_processed) / result->wall_s : 0.0;
    result->camera = camera.counters();
    result->frames_in = result->camera.captures;
    result->queue_drops = queue.dropped();
    result->frames_dropped = result->queue_drops + result->camera.drops;
    result->stalls = stalls.load();
    if (capture_failed.load()) {
        result->ok = false;
        result->error = "camera " + camera.info().name + ": " + capture_error;
    }
}

namespace {
nlohmann::json stage_json(const LatencyRecorder& r)
{
    return {{"p50_ms", r.percentile(50)}, {"p99_ms", r.percentile(99)}, {"count", r.count()}};
}
} // namespace

nlohmann::json make_report(
    const PipelineResult& result, const ModeProcessor& processor, const CameraInfo& info, const std::string& mode)
{
    nlohmann::json report;
    report["mode"] = mode;
    report["input"] = info.name;
    report["ok"] = result.ok;
    if (!result.ok) {
        report["error"] = result.error;
    }
    report["frames_in"] = result.frames_in;
    report["frames_processed"] = result.frames_processed;
    report["frames_dropped"] = result.frames_dropped;
    report["wall_s"] = result.wall_s;
    report["fps"] = result.fps;
    nlohmann::json stages;
    stages["capture"] = stage_json(result.capture_ms);
    stages["frame"] = stage_json(result.frame_ms);
    for (const auto& [name, recorder] : processor.stage_timings()) {
        stages[name] = stage_json(*recorder);
    }
    report["stages"] = stages;
    report["counters"] = {
        {"camera",
            {{"captures", result.camera.captures}, {"drops", result.camera.drops}, {"skipped", result.camera.skipped},
                {"timeouts", result.camera.timeouts}, {"errors", result.camera.errors},
                {"reconnects", result.camera.reconnects}, {"reconnect_attempts", result.camera.reconnect_attempts},
                {"disconnects", result.camera.disconnects}, {"buffer_errors", result.camera.buffer_errors},
                {"clock_fallbacks", result.camera.clock_fallbacks}, {"decode_errors", result.camera.decode_errors},
                {"unpaired", result.camera.unpaired}, {"dmabuf_exports", result.camera.dmabuf_exports}}},
        {"pipeline", {{"queue_drops", result.queue_drops}, {"stalls", result.stalls}}}};
    report["camera"] = {{"cameras", info.cameras}, {"width", info.width}, {"height", info.height},
        {"format", std::string(to_string(info.format))}, {"rate_hz", info.rate_hz}};
    report["results"] = processor.results();
    return report;
}

} // namespace ocellus
