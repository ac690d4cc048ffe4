// The operator surface's frame hook allocates nothing: after a warm-up, FrameObserver::frame_processed()
// on the monitor mode runs 200 frames without a heap allocation on the frame thread (the preview offer
// is rate-limited out of the counted window; the encoder thread, which does allocate, is not counted).

#include "alloc_counter.h"
#include "http/surface.h"
#include "modes/monitor.h"

#include <doctest/doctest.h>
#include <opencv2/core.hpp>

#include <chrono>
#include <thread>

using namespace ocellus;

TEST_CASE("the surface's frame hook does not allocate")
{
    constexpr int kWidth = 640;
    constexpr int kHeight = 480;
    Config config;
    config.http.enabled = true;
    config.http.port = 0; // any free port
    config.http.stream_fps = 0.1; // one preview offer in the warm-up, none in the counted window
    CameraInfo info;
    info.name = "pattern";
    info.width = kWidth;
    info.height = kHeight;
    info.format = PixelFormat::Grey8;
    info.rate_hz = 30;
    ProcessorContext context;
    context.deterministic = true;
    context.expected_frames = 400;
    MonitorProcessor processor;
    std::string why;
    REQUIRE_MESSAGE(processor.configure(config, info, context, &why), why);
    std::unique_ptr<OperatorSurface> surface = OperatorSurface::create(config, info, processor, &why);
    REQUIRE_MESSAGE(surface, why);
    CHECK(surface->port() > 0);
    surface->start();
    processor.start();

    FramePool pool(4, kWidth, kHeight, PixelFormat::Grey8);
    cv::RNG rng(7);
    auto run_frame = [&](int64_t i) {
        cv::Mat pixels;
        Capture capture;
        capture.frames[0] = pool.acquire(&pixels, static_cast<uint64_t>(i), i * 33333333);
        REQUIRE(capture.frames[0]);
        pixels.setTo(static_cast<int>(i % 200));
        capture.cameras = 1;
        capture.sequence = static_cast<uint64_t>(i);
        capture.t_ns = i * 33333333;
        processor.process(i, capture);
        FrameObservation o;
        o.frame_index = i;
        o.capture = &capture;
        o.process_ms = 1.0;
        o.frames_processed = static_cast<uint64_t>(i + 1);
        // Counting on: only the hook, not the fill or the mode, and only on this (the frame) thread:
        // the encoder and HTTP threads may allocate, and under emulation the warm-up's preview can
        // still be encoding.
        test::set_thread_allocation_counting(true);
        surface->frame_processed(o, processor);
        test::set_thread_allocation_counting(false);
    };
    for (int64_t i = 0; i < 20; ++i) {
        run_frame(i);
    }
    std::this_thread::sleep_for(std::chrono::milliseconds(300)); // the one preview is encoded by now
    test::reset_allocation_count();
    for (int64_t i = 20; i < 220; ++i) {
        run_frame(i);
    }
    CHECK(test::allocation_count() == 0);

    // Control: the counter sees an allocation in the same window.
    test::set_thread_allocation_counting(true);
    int* volatile probe = new int(1); // volatile: the pair may not be elided
    test::set_thread_allocation_counting(false);
    delete probe;
    CHECK(test::allocation_count() == 1);
    processor.stop();
    surface->stop();
}
