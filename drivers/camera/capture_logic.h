#pragma once
// The parts of live capture that need no device, as pure functions and small state machines so that
// host tests cover them: pixel-format negotiation, sequence-gap drop counting, the reconnect backoff
// schedule, the controls list of the config, and stereo pairing of two streams by timestamp.

#include "core/image.h"

#include <cstdint>
#include <optional>
#include <string>
#include <string_view>
#include <vector>

namespace ocellus {

// A V4L2 fourcc as a number, e.g. fourcc("YUYV").
constexpr uint32_t fourcc(const char (&code)[5])
{
    return static_cast<uint32_t>(static_cast<uint8_t>(code[0])) |
        (static_cast<uint32_t>(static_cast<uint8_t>(code[1])) << 8) |
        (static_cast<uint32_t>(static_cast<uint8_t>(code[2])) << 16) |
        (static_cast<uint32_t>(static_cast<uint8_t>(code[3])) << 24);
}
std::string fourcc_name(uint32_t code);

// The pixel formats Ocellus captures, in order of preference when the config asks for "auto":
// formats that need no conversion first, MJPG (decoded on the CPU) last.
struct CaptureFormat {
    uint32_t fourcc = 0;
    PixelFormat delivered = PixelFormat::Grey8; // what the frames hold after capture (MJPG: decoded)
    bool compressed = false;
};
const std::vector<CaptureFormat>& capture_formats();

// Picks the format to request. `wanted` is a fourcc name ("GREY", "Y16", "YUYV", "NV12", "MJPG") or
// "auto"; `offered` are the fourccs the device enumerates. Returns nullopt with `why` naming the
// wanted format and what the device offers instead.
std::optional<CaptureFormat> negotiate_format(
    std::string_view wanted, const std::vector<uint32_t>& offered, std::string* why);

// Counts frames lost between deliveries from the driver's sequence numbers. The first frame (and
// the first after reset(), e.g. after a reconnect) starts the count afresh.
class SequenceTracker {
public:
    // Returns the number of frames missing before `sequence` (0 for consecutive frames). A sequence
    // that goes backwards (driver restarted the count) is not a drop; it restarts the tracking.
    uint64_t update(uint32_t sequence);
    void reset() { started_ = false; }
    uint64_t drops() const { return drops_; }
    uint64_t restarts() const { return restarts_; }

private:
    bool started_ = false;
    uint32_t last_ = 0;
    uint64_t drops_ = 0;
    uint64_t restarts_ = 0;
};

// Exponential backoff between reconnect attempts: initial, 2x, 4x ... capped at max.
struct Backoff {
    int initial_ms = 100;
    int max_ms = 5000;
    // Delay before attempt number `attempt` (0 is the first retry).
    int delay_ms(int attempt) const;
};

// One control of the config list "name=value, name=value"; names are the driver's control names
// lower-cased with non-alphanumerics turned into '_' (as v4l2-ctl prints them: exposure_time_absolute,
// gain, auto_exposure) or a numeric id (decimal or 0x hex).
struct ControlSetting {
    std::string name; // empty when given by id
    uint32_t id = 0; // 0 when given by name
    int64_t value = 0;
};
// Parses the list; false with `why` naming the bad entry.
bool parse_controls(std::string_view text, std::vector<ControlSetting>* out, std::string* why);
// The v4l2-ctl style name of a driver control name ("Exposure Time, Absolute" -> exposure_time_absolute).
std::string control_key(std::string_view driver_name);

// Pairs frames of two free-running cameras by timestamp. Each side pushes its frame timestamps in
// order; a pair is formed when the oldest frames of both sides are within max_skew_ns. A frame
// that can no longer find a partner (the other side already has a newer frame that is closer to
// something else, or it is older than the partner by more than the skew) is dropped and counted.
// Works on slot indices so that the caller keeps the frames; capacity is fixed at construction.
class StereoPairer {
public:
    StereoPairer(int capacity, int64_t max_skew_ns);

    struct Pair {
        int left = -1;
        int right = -1;
        int64_t skew_ns = 0; // right - left
    };
    // Pushes a frame of side 0 (left) or 1 (right). When that side's queue is full its oldest frame
    // is dropped to make room and reported through pop_unpaired().
    void push(int side, int slot, int64_t t_ns);
    // Pairs what it can. Returns true with `pair` set when a pair is ready.
    bool pop_pair(Pair* pair);
    // Slots dropped for want of a partner, to be released by the caller. Returns -1 when none.
    int pop_unpaired(int* side);

    uint64_t paired() const { return paired_; }
    uint64_t unpaired() const { return unpaired_; }
    int64_t max_skew_ns() const { return max_skew_ns_; }

private:
    struct Entry {
        int slot;
        int64_t t_ns;
    };
    struct Ring {
        std::vector<Entry> entries;
        int head = 0;
        int count = 0;
        bool push(Entry e);
        Entry front() const { return entries[static_cast<size_t>(head)]; }
        Entry pop();
    };
    void drop_front(int side);

    Ring sides_[2];
    Ring dropped_[2];
    int64_t max_skew_ns_;
    uint64_t paired_ = 0;
    uint64_t unpaired_ = 0;
};

// The left and right halves of one side-by-side frame as two views over the same memory.
// Returns false when the width is odd or the format cannot be split by columns (NV12 can: both
// planes split at the same column; YUYV needs the half width to be even).
bool split_side_by_side(const ImageView& whole, ImageView* left, ImageView* right);

} // namespace ocellus
