#pragma once
// ReplayCamera: the host double of the Camera interface. Replays
//   - an EuRoC/ASL recording folder (see recording/asl.h): mono (cam0) or stereo (cam0 + cam1, paired
//     by equal timestamps). A real EuRoC sequence folder works as is, with or without its mav0/ level;
//   - a video file (anything OpenCV's FFmpeg backend opens; GStreamer is not tried, so a bad file
//     fails fast and quietly); timestamps are frame index / the file's fps
//     (ReplayOptions::rate_hz when the file has none), starting at 0;
//   - a folder of image pairs left<S>.png|jpg + right<S>.png|jpg (sorted by name); timestamps are
//     synthetic at ReplayOptions::rate_hz, starting at 0.
//
// Frames are decoded into the camera's own fixed pool of `buffers` buffers per sensor
// (Grey8 for grey images, Grey16 for 16-bit grey PNGs, Bgr8 for colour; geometry and format are those
// of the first frame) and handed out as zero-copy Frame handles. A buffer returns to the pool when its
// last handle drops. Replay never drops a frame for want of a buffer: next() waits (on a condition
// variable) until one is recycled, up to timeout_ms, then returns -EAGAIN and the same frame is
// delivered by the following call. Without `realtime` captures come as fast as they are decoded; with
// it they are paced at the recorded timestamps: the first capture after start() comes at once and
// the others at their recorded offsets from it. With `preload` everything is decoded at open so next()
// does no decoding and no allocation (copy into a pool buffer only); a preload larger than 2 GiB is
// refused (cap it with max_frames).
//
// Corrupt input policy. Corrupt means: an index line that does not parse, a timestamp that is not
// strictly increasing (backwards or duplicate), an image that is missing, truncated or undecodable, an
// image whose size differs from the first frame's. With skip_corrupt (the default) the capture is
// skipped, counted in counters().skipped, and the reason, naming the file and the index line
// ("…/cam0/data.csv:12: …"), is kept in last_error(); replay goes on. Without skip_corrupt next()
// returns -EIO with the same message in last_error() and the camera goes to Faulted (every later
// next() returns -EIO). A stereo frame without its partner (equal timestamp missing in the other
// camera, or an unpaired left image) is not corruption: it is counted in counters().drops and leaves a
// gap in Capture::sequence. A sensor.yaml that does not parse is ignored with skip_corrupt (reason in
// last_error()) and fails open() without it. Left-over *.png.tmp files of a crashed writer are not
// named in any index and so are never read. Nothing here throws or crashes on bad input.
//
// Errors follow the drivers' convention (camera.h). start(), next() and stop() are called from one
// thread; frames may be released on any thread. Every handle must be dropped before the camera is
// destroyed (as for FramePool, that is checked and aborts).

#include "camera/camera.h"

#include <cstdint>
#include <memory>
#include <string>

namespace ocellus {

struct ReplayOptions {
    std::string input; // ASL folder, video file or image-pair folder
    bool realtime = false; // pace captures at their recorded timestamps
    bool loop = false; // start over at the end (timestamps keep increasing)
    int64_t max_frames = 0; // stop after this many captures (all loops together); 0 = no limit
    bool skip_corrupt = true; // see the corrupt input policy above
    bool preload = false; // decode everything at open
    int buffers = 4; // pool buffers per sensor
    double rate_hz = 30.0; // for inputs without timestamps (image pairs, videos without fps)
};

enum class ReplayInput : uint8_t { Asl, Video, ImagePairs };

class ReplayCamera final : public Camera {
public:
    // Use open_replay_camera().
    struct Impl;
    explicit ReplayCamera(std::unique_ptr<Impl> impl);
    ~ReplayCamera() override;
    ReplayCamera(const ReplayCamera&) = delete;
    ReplayCamera& operator=(const ReplayCamera&) = delete;

    const CameraInfo& info() const override;
    DeviceState state() const override;
    int start() override;
    int next(Capture& out, int timeout_ms) override;
    void stop() override;
    CameraCounters counters() const override;
    const std::string& last_error() const override;

    ReplayInput input_kind() const;
    // Captures a full replay delivers: one pass (index entries that pair, minus lines already known to
    // be bad), capped at max_frames; with loop and max_frames it is max_frames. An upper bound: images
    // found corrupt only when decoded are skipped. For a video it is the container's frame count.
    int64_t capture_count() const;

    // Pool introspection (tests and diagnostics).
    int pool_size() const; // buffers per sensor
    int pool_free(int camera) const; // free buffers of sensor `camera`
    const uint8_t* pool_buffer(int camera, int index) const; // pixel memory of a buffer

private:
    std::unique_ptr<Impl> impl_;
};

// Opens any of the inputs above, in state Configured. nullptr with a message naming the path (and the
// file and line at fault) in *why when the input does not exist, is of no known kind, has no readable
// frame, or (without skip_corrupt) a sensor.yaml that does not parse.
std::unique_ptr<Camera> open_replay_camera(const ReplayOptions& options, std::string* why);

// ReplayCamera::capture_count() of a replay camera, -1 for any other camera.
int64_t replay_capture_count(const Camera& camera);

} // namespace ocellus
