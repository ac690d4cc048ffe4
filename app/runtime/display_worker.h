#pragma once
// DisplayWorker: a Display driven from a thread of its own, so that a page flip (which waits for the
// next vertical blank, up to a frame period) never holds up the frame thread. The frame thread
// acquire()s an XRGB8888 buffer of the frame size, writes the frame into it and submit()s it; the worker
// shows the newest submitted buffer. A buffer submitted while an older one still waits replaces it
// (counted as dropped): the projector shows the newest image, never a queue of old ones. Three buffers,
// allocated at construction: one being shown, one waiting, one being written; no allocation afterwards.
//
// With `synchronous` (deterministic replay) there is no thread: submit() shows the buffer at once on
// the caller's thread, so results do not depend on thread timing.

#include "core/latency.h"
#include "display/display.h"

#include <opencv2/core/mat.hpp>

#include <array>
#include <atomic>
#include <condition_variable>
#include <cstdint>
#include <memory>
#include <mutex>
#include <string>
#include <thread>

namespace ocellus {

struct DisplayWorkerCounters {
    uint64_t submitted = 0;
    uint64_t shown = 0; // show() returned 0
    uint64_t dropped = 0; // replaced by a newer frame before the worker took it
    uint64_t errors = 0; // show() failed
};

class DisplayWorker {
public:
    // Takes the display (open, Configured). Buffers are width x height (at most the display's mode,
    // which centres a smaller frame on black).
    DisplayWorker(std::unique_ptr<Display> display, int width, int height, bool synchronous);
    ~DisplayWorker();
    DisplayWorker(const DisplayWorker&) = delete;
    DisplayWorker& operator=(const DisplayWorker&) = delete;

    void start();
    // Shows what is waiting, then stops the thread. Idempotent.
    void stop();

    // A buffer (CV_8UC4, the display's size) the caller may write until it submit()s it. Frame thread only.
    cv::Mat& acquire();
    // Hands the acquired buffer to the worker. Returns the result of show() in synchronous mode (0 or a
    // negative errno); live, that of the last show() the worker finished (so a failing display is
    // known one frame late).
    int submit();

    const Display& display() const { return *display_; }
    DisplayWorkerCounters counters() const;
    std::string last_error() const;
    // show() durations, recorded by the worker (count() and last_ms() may be read meanwhile).
    const LatencyRecorder& show_ms() const { return show_ms_; }

private:
    void run();
    int show(int buffer);

    static constexpr int kBuffers = 3;
    std::unique_ptr<Display> display_;
    const bool synchronous_;
    std::array<cv::Mat, kBuffers> buffers_;
    int writing_ = 0; // frame thread's buffer
    mutable std::mutex mutex_;
    std::condition_variable wake_;
    int queued_ = -1;
    int showing_ = -1;
    bool stopping_ = false;
    bool running_ = false;
    int last_rc_ = 0;
    DisplayWorkerCounters counters_;
    std::string last_error_;
    LatencyRecorder show_ms_;
    std::thread thread_;
};

} // namespace ocellus
