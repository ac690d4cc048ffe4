#pragma once
// The operator surface: an HTTP server on the running pipeline (see README "Operator surface").
//
//   GET  /                 status page (embedded HTML/JS/CSS), live preview per camera
//   GET  /stream.mjpg?camera=N   multipart/x-mixed-replace MJPEG, at most http.stream_fps
//   GET  /snapshot.jpg?camera=N  the latest preview image
//   GET  /metrics          Prometheus text format 0.0.4
//   GET  /api/status       mode, fps, counters, stage latencies, recording, recent log lines (JSON)
//   GET  /api/results      the mode's latest results (JSON)
//   GET  /api/latency      the most recent frame-path latencies in ms (JSON)
//   POST /api/record/start, /api/record/stop, /api/<mode action>   need the token
//
// Threads: the frame thread calls frame_processed() (the FrameObserver hook); the preview encoder,
// the recorder and the server's worker threads do everything else. The server threads run at a lower
// CPU priority than the frame path (nice +kServerNice), so load on the surface yields to frames.

#include "config/config.h"
#include "http/metrics.h"
#include "runtime/pipeline.h"

#include <memory>
#include <string>

namespace ocellus {

class OperatorSurface : public FrameObserver {
public:
    // Binds the listening socket (so a busy port is an error here, not later); nullptr with the reason.
    static std::unique_ptr<OperatorSurface> create(
        const Config& config, const CameraInfo& camera, ModeProcessor& processor, std::string* why);
    ~OperatorSurface() override = default;

    // Starts the encoder and the server threads / stops and joins them (also stops a recording).
    virtual void start() = 0;
    virtual void stop() = 0;
    // The port actually bound (http.port, or the kernel's choice when it is 0).
    virtual int port() const = 0;
    // Where other parts (drivers' counters) register their metrics; before start().
    virtual MetricsRegistry& metrics() = 0;
};

// Constant-time equality of two secrets: the time taken depends on the lengths only.
bool secrets_equal(const std::string& given, const std::string& expected);

} // namespace ocellus
