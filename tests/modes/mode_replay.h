#pragma once
// Deterministic replay of a mode's processor over its configured recording, for the mode tests: the
// pipeline as `ocellus replay` runs it, returning the run's result, the mode's results and its digest;
// and the committed expected output those results are compared with.

#include "camera/replay_camera.h"
#include "config/config.h"
#include "runtime/pipeline.h"
#include "runtime/signals.h"

#include <doctest/doctest.h>
#include <nlohmann/json.hpp>

#include <algorithm>
#include <cstdint>
#include <cstdlib>
#include <fstream>
#include <memory>
#include <string>
#include <vector>

namespace ocellus::test {

struct ModeRun {
    PipelineResult result;
    nlohmann::json results;
    uint64_t digest = 0;
};

// The configuration file at `path`, which the test requires to load.
inline Config load_mode_config(const std::string& path)
{
    Config config;
    std::vector<ConfigError> errors;
    const bool ok = load_config(path, &config, &errors);
    REQUIRE_MESSAGE(ok, path << ": " << (errors.empty() ? std::string("?") : errors.front().to_string()));
    return config;
}

// The first error of a configuration text that the test requires to be refused.
inline ConfigError refused_config(const std::string& text, const std::string& name = "x.toml")
{
    std::vector<ConfigError> errors;
    CHECK_FALSE(parse_config(text, name, nullptr, &errors));
    REQUIRE(!errors.empty());
    return errors.front();
}

// The committed expected output at `path`. With OCELLUS_UPDATE_EXPECTED set in the environment,
// `results` are written there first (to re-create it after an intended change).
inline nlohmann::json expected_output(const std::string& path, const nlohmann::json& results)
{
    if (std::getenv("OCELLUS_UPDATE_EXPECTED") != nullptr) {
        std::ofstream(path) << results.dump(1) << '\n';
        MESSAGE("wrote " << path);
    }
    std::ifstream in(path);
    REQUIRE_MESSAGE(in.good(), "missing " << path << " (run with OCELLUS_UPDATE_EXPECTED=1 to create it)");
    return nlohmann::json::parse(in);
}

// config.camera.input opened for a deterministic replay of at most max_frames captures (0: all), and
// `processor` configured for it.
inline std::unique_ptr<Camera> open_mode_replay(const Config& config, int64_t max_frames, ModeProcessor& processor)
{
    clear_stop_request();
    ReplayOptions options;
    options.input = config.camera.input;
    options.max_frames = max_frames;
    std::string why;
    std::unique_ptr<Camera> camera = open_replay_camera(options, &why);
    REQUIRE_MESSAGE(camera, why);
    ProcessorContext context;
    context.deterministic = true;
    context.expected_frames = max_frames > 0 ? max_frames : std::max<int64_t>(0, replay_capture_count(*camera));
    REQUIRE_MESSAGE(processor.configure(config, camera->info(), context, &why), why);
    return camera;
}

// Replays config.camera.input (at most max_frames captures, 0: all) through a fresh Processor.
template <class Processor>
ModeRun replay_mode(const Config& config, int64_t max_frames = 0)
{
    Processor processor;
    std::unique_ptr<Camera> camera = open_mode_replay(config, max_frames, processor);
    PipelineOptions po;
    po.deterministic = true;
    Notifier notifier;
    ModeRun run;
    run_pipeline(*camera, processor, po, notifier, &run.result);
    run.results = processor.results();
    run.digest = processor.digest();
    return run;
}

} // namespace ocellus::test
