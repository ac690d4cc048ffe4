#pragma once
// A stereo camera made of two free-running V4L2 devices: frames of the left and right device are
// paired by their kernel timestamps when they are at most max_skew_ns apart (StereoPairer); frames
// that find no partner are released and counted as unpaired. Each side reconnects on its own after
// a disconnect (see V4l2Camera); while one side is away no pairs are delivered.
//
// For one sensor that delivers both views side by side in one frame, use V4l2Camera with
// V4l2Options::side_by_side instead: it hands out the two halves as two views of the same buffer.

#include "camera/v4l2_camera.h"

#include <array>
#include <atomic>
#include <memory>
#include <string>
#include <vector>

namespace ocellus {

class V4l2StereoCamera final : public Camera {
public:
    // Both devices must deliver the same size and format. nullptr with `why` naming the side.
    static std::unique_ptr<V4l2StereoCamera> open(
        const V4l2Options& left, const V4l2Options& right, int64_t max_skew_ns, std::string* why);
    ~V4l2StereoCamera() override;
    V4l2StereoCamera(const V4l2StereoCamera&) = delete;
    V4l2StereoCamera& operator=(const V4l2StereoCamera&) = delete;

    const CameraInfo& info() const override { return info_; }
    DeviceState state() const override;
    int start() override;
    int next(Capture& out, int timeout_ms) override;
    void stop() override;
    CameraCounters counters() const override;
    const std::string& last_error() const override { return error_; }

    V4l2Camera& side(int index) { return *sides_[static_cast<size_t>(index)]; }

private:
    // Frames held while waiting for a partner per side; one more than the pairer keeps.
    static constexpr int kPending = 2;

    V4l2StereoCamera(std::unique_ptr<V4l2Camera> left, std::unique_ptr<V4l2Camera> right, int64_t max_skew_ns);
    void release_unpaired();
    int take(int side);
    int next_pair(Capture& out, int timeout_ms);

    std::array<std::unique_ptr<V4l2Camera>, 2> sides_;
    StereoPairer pairer_;
    std::array<std::array<Capture, kPending + 1>, 2> pending_;
    CameraInfo info_;
    std::string error_;
    std::atomic<uint64_t> captures_ {0};
    std::atomic<uint64_t> timeouts_ {0};
    std::atomic<uint64_t> unpaired_ {0};
};

} // namespace ocellus
