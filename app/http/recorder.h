#pragma once
// Recording on request (POST /api/record/start|stop): the frames the pipeline processes are written
// as an ASL recording, on a thread of their own.
//
// While a recording runs, the frame thread shares each processed capture into a LatestValue slot
// (no copy, no allocation). The recorder thread copies the pixels into its own FramePool at once, so
// the camera gets its buffers back within a memcpy, then PNG-encodes and writes them with the same
// RecordingWriter as `ocellus record`. A recorder slower than the camera loses frames, counted in
// dropped(); the pipeline never waits for it.

#include "camera/camera.h"
#include "runtime/queue.h"

#include <atomic>
#include <memory>
#include <mutex>
#include <string>
#include <thread>

namespace ocellus {

class RecordingWriter;

struct RecorderStatus {
    bool active = false;
    std::string dir; // of the current or last recording
    uint64_t frames_written = 0;
    uint64_t dropped = 0;
    std::string error; // why the last recording stopped early, if it did
};

class ApiRecorder {
public:
    ApiRecorder(const CameraInfo& camera, bool fsync);
    ~ApiRecorder();
    ApiRecorder(const ApiRecorder&) = delete;
    ApiRecorder& operator=(const ApiRecorder&) = delete;

    // Creates the recording in `dir` (which must not exist or be empty) and starts writing.
    bool start(const std::string& dir, std::string* why);
    // Stops, flushes and closes; the status of the finished recording.
    RecorderStatus stop();
    RecorderStatus status() const;
    // Frames written by every recording so far.
    uint64_t total_written() const { return total_written_.load(std::memory_order_relaxed); }

    // Frame thread.
    void offer(const Capture& capture);

private:
    void run();

    CameraInfo camera_;
    bool fsync_ = false;
    std::atomic<bool> active_ {false};
    mutable std::mutex slot_mutex_; // held by offer() and while the slot is replaced: never contended in steady state
    std::unique_ptr<LatestValue<Capture>> slot_;
    std::unique_ptr<FramePool> pool_;
    std::unique_ptr<RecordingWriter> writer_;
    std::thread thread_;
    mutable std::mutex mutex_; // guards the fields below and start/stop
    std::mutex control_;
    std::string dir_;
    std::atomic<uint64_t> written_ {0};
    std::atomic<uint64_t> total_written_ {0};
    uint64_t dropped_before_ = 0;
    std::string error_;
};

} // namespace ocellus
