// Proves that the replay pipeline allocates nothing on the heap per frame in steady state, on any of
// its threads (capture, frame loop, slow-stage worker): every operator new is counted while the
// frame loop is past its warm-up.

#include "camera/replay_camera.h"
#include "modes/monitor.h"
#include "runtime/pipeline.h"
#include "runtime/signals.h"

#include <doctest/doctest.h>

#include <atomic>
#include <cstdlib>
#include <new>

namespace {
std::atomic<bool> g_counting {false};
std::atomic<uint64_t> g_allocations {0};
} // namespace

void* operator new(std::size_t size)
{
    if (g_counting.load(std::memory_order_relaxed)) {
        g_allocations.fetch_add(1, std::memory_order_relaxed);
    }
    if (void* p = std::malloc(size == 0 ? 1 : size)) {
        return p;
    }
    throw std::bad_alloc();
}
void* operator new[](std::size_t size)
{
    return operator new(size);
}
void* operator new(std::size_t size, const std::nothrow_t&) noexcept
{
    if (g_counting.load(std::memory_order_relaxed)) {
        g_allocations.fetch_add(1, std::memory_order_relaxed);
    }
    return std::malloc(size == 0 ? 1 : size);
}
void* operator new[](std::size_t size, const std::nothrow_t& tag) noexcept
{
    return operator new(size, tag);
}
void operator delete(void* p, const std::nothrow_t&) noexcept
{
    std::free(p);
}
void operator delete[](void* p, const std::nothrow_t&) noexcept
{
    std::free(p);
}
void operator delete(void* p) noexcept
{
    std::free(p);
}
void operator delete[](void* p) noexcept
{
    std::free(p);
}
void operator delete(void* p, std::size_t) noexcept
{
    std::free(p);
}
void operator delete[](void* p, std::size_t) noexcept
{
    std::free(p);
}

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
        g_counting.store(frame_index >= from_ && frame_index < to_);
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
    g_allocations.store(0);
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
    g_counting.store(false);

    REQUIRE(result.ok);
    CHECK(result.frames_processed == static_cast<uint64_t>(frames));
    CHECK(processor.counted_frames() == frames - 13);
    return g_allocations.load();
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
