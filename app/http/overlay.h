#pragma once
// The per-mode part of the operator surface. Each mode that wants its state on the preview and in
// GET /api/results implements a ModeOverlay; make_overlay() below is the registry. Three threads touch
// it, each through one method:
//   frame thread    latch(): copy the little the overlay and the results need from the processor,
//                   right after it processed the frame. Must neither allocate nor block for long
//                   (a short lock of the overlay's own mutex is fine); it runs on the frame path.
//   encoder thread  draw(): paint onto the BGR preview of one camera (frame geometry).
//   HTTP threads    results(): the latest results as JSON.
// Modes with control endpoints (panorama capture, head home/move, drive reset) list them in
// actions(); the server routes POST /api/<name> to them behind the token. Modes whose drivers count
// things (CAN frames, drive faults, e-stop trips) add them to /metrics in register_metrics(), before
// the server starts; the readers run on HTTP threads and must be thread-safe.

#include "http/metrics.h"
#include "runtime/pipeline.h"

#include <nlohmann/json.hpp>
#include <opencv2/core/mat.hpp>

#include <functional>
#include <memory>
#include <string>
#include <vector>

namespace ocellus {

// The answer of a control action: an HTTP status (2xx done, 4xx refused) and a JSON body.
struct ActionReply {
    int status = 200;
    nlohmann::json body;
};

struct ModeAction {
    std::string name; // path below /api/, e.g. "head/home"
    std::string doc; // one line for GET /api/status
    std::function<ActionReply(const nlohmann::json& request)> run; // called on an HTTP thread
};

class ModeOverlay {
public:
    virtual ~ModeOverlay() = default;
    virtual void latch(const ModeProcessor& processor, const FrameObservation& observation) = 0;
    virtual void draw(int camera, cv::Mat& bgr) const = 0;
    virtual nlohmann::json results() const = 0;
    virtual std::vector<ModeAction> actions() { return {}; }
    virtual void register_metrics(MetricsRegistry& /*registry*/) { }
};

// The overlay of `mode` for `processor` (which must be that mode's processor). A mode without an
// overlay of its own gets a plain one (mode, frame and the processor's status line on the preview).
// nullptr with the reason when `processor` is not the processor of `mode`.
std::unique_ptr<ModeOverlay> make_overlay(const std::string& mode, ModeProcessor& processor, std::string* why);

} // namespace ocellus
