// Proves that the replay pipeline allocates nothing on the heap per frame in steady state, on any of
// its threads (capture, frame loop, slow-stage worker): every operator new is counted while the
// frame loop is past its warm-up.

#include "alloc_counter.h"
#include "camera/replay_camera.h"
#include "modes/monitor.h"
#include "runtime/pipeline.h"
#include "runtime/signals.h"

#include <doctest/doctest.h>

using namespace ocellus;

namespace {

// Wraps the monitor processor and switches counting on after the warm-up frames and off before the
// last frames (whose end-of-input handling is not steady state).
class CountingProcessor final : public ModeProcessor {
public:
    CountingProcessor(int64_t from, int64_t to) : from_(from), to_(to) { }
    bool configure(const Config& c, const CameraInfo& i, const ProcessorContext& x, std::string* why) override
    {
        return inner_.configure(c, i, x, why);
    }
    void start() override { inner_.start(); }
    void stop() override { inner_.stop(); }
    void process(int64_t frame_index, const Capture& capture) override
    {
        test::set_allocation_counting(frame_index >= from_ && frame_index < to_);
        inner_.process(frame_index, capture);
        counted_frames_ += frame_index >= from_ && frame_index < to_;
    }
    StageTimings stage_timings() const override { return inner_.stage_timings(); }
    nlohmann::json results() const override { return inner_.results(); }
    std::string status_text() const override { return {}; }
    int64_t counted_frames() const { return counted_frames_; }

private:
    MonitorProcessor inner_;
    int64_t from_;
    int64_t to_;
    int64_t counted_frames_ = 0;
};

} // namespace

namespace {
uint64_t count_steady_state_allocations(bool preload)
{
    clear_stop_request();
    test::reset_allocation_count();
    ReplayOptions options;
    options.input = std::string(OCELLUS_TEST_DATA) + "/recordings/default";
    // Preloaded frames are decoded up front, so the source behaves like a camera's mmap buffers.
    options.preload = preload;
    std::string why;
    std::unique_ptr<Camera> camera = open_replay_camera(options, &why);
    REQUIRE_MESSAGE(camera, why);
    const int64_t frames = std::max<int64_t>(0, replay_capture_count(*camera));
    REQUIRE(frames >= 20);

    ProcessorContext context;
    context.deterministic = true;
    context.expected_frames = frames;
    CountingProcessor processor(10, frames - 3);
    REQUIRE(processor.configure(Config {}, camera->info(), context, &why));
    PipelineOptions po;
    po.deterministic = true;
    Notifier notifier;
    PipelineResult result;
    run_pipeline(*camera, processor, po, notifier, &result);
    test::set_allocation_counting(false);

    REQUIRE(result.ok);
    CHECK(result.frames_processed == static_cast<uint64_t>(frames));
    CHECK(processor.counted_frames() == frames - 13);
    return test::allocation_count();
}
} // namespace

TEST_CASE("the replay pipeline makes no heap allocation per frame after warm-up")
{
    CHECK(count_steady_state_allocations(/*preload=*/true) == 0);
}

TEST_CASE("the allocation counter sees allocations: decoding PNGs per frame allocates")
{
    CHECK(count_steady_state_allocations(/*preload=*/false) > 0);
}
