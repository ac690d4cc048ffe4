// Replay tests of the pipeline runtime on the bundled recording: determinism, the committed expected
// output, lossless replay, and shutdown latency.

#include "camera/replay_camera.h"
#include "modes/monitor.h"
#include "runtime/pipeline.h"
#include "runtime/signals.h"

#include <doctest/doctest.h>
#include <nlohmann/json.hpp>

#include <atomic>
#include <chrono>
#include <cstdlib>
#include <fstream>
#include <thread>

using namespace ocellus;

namespace {

const std::string kDefaultRecording = std::string(OCELLUS_TEST_DATA) + "/recordings/default";
const std::string kExpected = std::string(OCELLUS_TEST_DATA) + "/expected/monitor_default.json";

struct Run {
    PipelineResult result;
    nlohmann::json results;
    uint64_t digest = 0;
};

// Counts processed frames where another thread can see them.
class CountingMonitor final : public ModeProcessor {
public:
    bool configure(const Config& c, const CameraInfo& i, const ProcessorContext& x, std::string* why) override
    {
        return inner.configure(c, i, x, why);
    }
    void start() override { inner.start(); }
    void stop() override { inner.stop(); }
    void process(int64_t frame_index, const Capture& capture) override
    {
        inner.process(frame_index, capture);
        processed.fetch_add(1);
    }
    StageTimings stage_timings() const override { return inner.stage_timings(); }
    nlohmann::json results() const override { return inner.results(); }
    std::string status_text() const override { return {}; }

    MonitorProcessor inner;
    std::atomic<int64_t> processed {0};
};

std::atomic<std::atomic<int64_t>*> g_processed {nullptr};

Run replay_default(bool realtime = false, bool loop = false, int delay = 2)
{
    ReplayOptions options;
    options.input = kDefaultRecording;
    options.realtime = realtime;
    options.loop = loop;
    std::string why;
    std::unique_ptr<Camera> camera = open_replay_camera(options, &why);
    REQUIRE_MESSAGE(camera, why);
    Config config;
    ProcessorContext context;
    context.deterministic = !realtime;
    context.detect_delay_frames = delay;
    context.expected_frames = std::max<int64_t>(0, replay_capture_count(*camera));
    CountingMonitor processor;
    g_processed.store(&processor.processed);
    REQUIRE_MESSAGE(processor.configure(config, camera->info(), context, &why), why);
    PipelineOptions po;
    po.deterministic = !realtime;
    Notifier notifier;
    Run run;
    run_pipeline(*camera, processor, po, notifier, &run.result);
    g_processed.store(nullptr);
    run.results = processor.results();
    run.digest = processor.inner.digest();
    return run;
}

} // namespace

TEST_CASE("replay processes every recorded frame, twice with identical results")
{
    clear_stop_request();
    const Run a = replay_default();
    const Run b = replay_default();
    REQUIRE(a.result.ok);
    CHECK(a.result.frames_in > 0);
    CHECK(a.result.frames_processed == a.result.frames_in);
    CHECK(a.result.frames_dropped == 0);
    CHECK(a.digest == b.digest);
    CHECK(a.results == b.results);
    // The texture stage ran on its own thread, yet its results took effect exactly 2 frames late.
    const auto& frames = a.results["frames"];
    CHECK(frames[0]["textured_tiles"] == -1);
    CHECK(frames[1]["textured_tiles"] == -1);
    CHECK(frames[2]["textured_tiles"].get<int>() >= 0);
}

TEST_CASE("replay output matches the committed expected output")
{
    clear_stop_request();
    const Run run = replay_default();
    REQUIRE(run.result.ok);
    if (std::getenv("OCELLUS_UPDATE_EXPECTED") != nullptr) {
        std::ofstream(kExpected) << run.results.dump(1) << '\n';
        MESSAGE("wrote " << kExpected);
    }
    std::ifstream in(kExpected);
    REQUIRE_MESSAGE(in.good(), "missing " << kExpected << " (run with OCELLUS_UPDATE_EXPECTED=1 to create it)");
    const nlohmann::json expected = nlohmann::json::parse(in);
    const auto& got = run.results["frames"];
    const auto& want = expected["frames"];
    REQUIRE(got.size() == want.size());
    for (std::size_t i = 0; i < got.size(); ++i) {
        CAPTURE(i);
        CHECK(got[i]["t_ns"] == want[i]["t_ns"]);
        CHECK(got[i]["textured_tiles"] == want[i]["textured_tiles"]);
        for (const char* key : {"mean_level", "dark_fraction", "bright_fraction", "focus"}) {
            CAPTURE(key);
            CHECK(got[i][key].get<double>() == doctest::Approx(want[i][key].get<double>()).epsilon(1e-9));
        }
    }
}

TEST_CASE("a different slow-stage delay changes when results take effect, deterministically")
{
    clear_stop_request();
    const Run d0a = replay_default(false, false, 0);
    const Run d0b = replay_default(false, false, 0);
    CHECK(d0a.digest == d0b.digest);
    CHECK(d0a.results["frames"][0]["textured_tiles"].get<int>() >= 0);
}

TEST_CASE("a stop request ends a live replay within one second")
{
    clear_stop_request();
    std::chrono::steady_clock::time_point requested;
    std::thread stopper([&] {
        // Stop once frames flow (start-up time depends on the build and the machine's load).
        std::atomic<int64_t>* processed = nullptr;
        while ((processed = g_processed.load()) == nullptr || processed->load() < 5) {
            std::this_thread::sleep_for(std::chrono::milliseconds(5));
        }
        requested = std::chrono::steady_clock::now();
        request_stop();
    });
    const Run run = replay_default(/*realtime=*/true, /*loop=*/true);
    const auto stopped = std::chrono::steady_clock::now();
    stopper.join();
    clear_stop_request();
    const double stop_ms = std::chrono::duration<double, std::milli>(stopped - requested).count();
    MESSAGE("stop took " << stop_ms << " ms");
    CHECK(run.result.ok);
    CHECK(run.result.frames_processed > 3);
    CHECK(stop_ms < 1000.0);
}
