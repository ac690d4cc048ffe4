// mot: the detections of this frame (thin grey boxes), every track's box with its id in a colour of
// its own, and its trail (the foot point, the bottom centre of the box, over the last kTrailLength
// frames). A band with the frame, the tracks and the identities so far.

#include "http/overlay_draw.h"
#include "http/overlay_modes.h"
#include "modes/mot.h"

#include <opencv2/imgproc.hpp>

#include <algorithm>
#include <array>
#include <cstdio>
#include <mutex>

namespace ocellus {

namespace {

using overlay::kBandHeightPx;
using overlay::kTextY1;
using overlay::kTextY2;

constexpr std::size_t kMaxTracks = 64; // above mot.max_targets' range
constexpr std::size_t kMaxDetections = 128;
constexpr std::size_t kTrailLength = 48;
const cv::Scalar kDetectionColour(170, 170, 170);
// Well separated colours, one per id (id modulo the table).
const std::array<cv::Scalar, 10> kIdColours = {cv::Scalar(75, 25, 230), cv::Scalar(75, 180, 60),
    cv::Scalar(25, 225, 255), cv::Scalar(200, 130, 0), cv::Scalar(48, 130, 245), cv::Scalar(180, 30, 145),
    cv::Scalar(240, 240, 70), cv::Scalar(230, 50, 240), cv::Scalar(60, 245, 210), cv::Scalar(212, 190, 250)};

struct Box {
    int id = 0;
    float left = 0, top = 0, width = 0, height = 0;
    int age = 0;
    int missed = 0;
    float x_ground = 0, y_ground = 0;
};

// A track's recent foot points, a ring.
struct Trail {
    int id = 0; // 0: free
    int64_t last_frame = -1;
    std::array<cv::Point2f, kTrailLength> points {};
    std::size_t count = 0;
    std::size_t next = 0;
};

class MotOverlay final : public ModeOverlay {
public:
    explicit MotOverlay(MotProcessor& mot) : mot_(mot) { }

    // Frame thread: fixed buffers only.
    void latch(const ModeProcessor& /*processor*/, const FrameObservation& observation) override
    {
        const std::span<const mot::TrackOutput> tracks = mot_.last_tracks();
        const std::span<const mot::Detection> detections = mot_.last_detections();
        std::lock_guard lock(mutex_);
        frame_index_ = observation.frame_index;
        frames_seen_ = mot_.frames_seen();
        track_count_ = std::min(tracks.size(), kMaxTracks);
        for (std::size_t i = 0; i < track_count_; ++i) {
            const mot::TrackOutput& t = tracks[i];
            tracks_[i] = {t.id, static_cast<float>(t.left_px), static_cast<float>(t.top_px), static_cast<float>(t.width_px),
                static_cast<float>(t.height_px), t.age_frames, t.missed_frames, static_cast<float>(t.x_ground),
                static_cast<float>(t.y_ground)};
            max_id_ = std::max(max_id_, t.id);
            add_to_trail(tracks_[i], observation.frame_index);
        }
        detection_count_ = std::min(detections.size(), kMaxDetections);
        for (std::size_t i = 0; i < detection_count_; ++i) {
            const mot::Detection& d = detections[i];
            detections_[i] = cv::Rect2f(static_cast<float>(d.left_px), static_cast<float>(d.top_px),
                static_cast<float>(d.width_px), static_cast<float>(d.height_px));
        }
        // Trails of tracks gone for longer than a trail are freed.
        for (Trail& t : trails_) {
            if (t.id != 0 && observation.frame_index - t.last_frame > static_cast<int64_t>(kTrailLength)) {
                t = Trail {};
            }
        }
    }

    void draw(int camera, cv::Mat& bgr) const override
    {
        if (camera != 0 || bgr.rows < 2 * kBandHeightPx || bgr.cols < 2 * kBandHeightPx) {
            return;
        }
        int64_t frame_index = 0;
        int max_id = 0;
        {
            std::lock_guard lock(mutex_);
            frame_index = frame_index_;
            max_id = max_id_;
            draw_tracks_ = track_count_;
            std::copy_n(tracks_.begin(), track_count_, draw_boxes_.begin());
            draw_detections_ = detection_count_;
            std::copy_n(detections_.begin(), detection_count_, draw_detection_boxes_.begin());
            draw_trails_ = trails_;
        }
        for (std::size_t i = 0; i < draw_detections_; ++i) {
            cv::rectangle(bgr, draw_detection_boxes_[i], kDetectionColour, 1);
        }
        for (const Trail& t : draw_trails_) {
            if (t.id == 0 || t.count < 2) {
                continue;
            }
            const cv::Scalar& colour = colour_of(t.id);
            const std::size_t first = (t.next + kTrailLength - t.count) % kTrailLength;
            for (std::size_t k = 1; k < t.count; ++k) {
                const cv::Point2f& a = t.points[(first + k - 1) % kTrailLength];
                const cv::Point2f& b = t.points[(first + k) % kTrailLength];
                cv::line(bgr, a, b, colour, 2, cv::LINE_AA);
            }
        }
        char line[160];
        for (std::size_t i = 0; i < draw_tracks_; ++i) {
            const Box& b = draw_boxes_[i];
            const cv::Scalar& colour = colour_of(b.id);
            const cv::Rect2f box(b.left, b.top, b.width, b.height);
            cv::rectangle(bgr, box, colour, b.missed > 0 ? 1 : 2);
            std::snprintf(line, sizeof line, "%d", b.id);
            overlay::put_text(bgr, line, {static_cast<int>(b.left) + 2, std::max(static_cast<int>(b.top) - 4, kBandHeightPx + 12)},
                colour);
        }
        overlay::draw_band(bgr);
        std::snprintf(line, sizeof line, "%lld  tracks %zu  detections %zu", static_cast<long long>(frame_index),
            draw_tracks_, draw_detections_);
        overlay::put_line(bgr, line, kTextY1);
        std::snprintf(line, sizeof line, "identities so far %d", max_id);
        overlay::put_line(bgr, line, kTextY2);
    }

    nlohmann::json results() const override
    {
        std::lock_guard lock(mutex_);
        nlohmann::json tracks = nlohmann::json::array();
        for (std::size_t i = 0; i < track_count_; ++i) {
            const Box& b = tracks_[i];
            tracks.push_back({{"id", b.id}, {"box_px", {b.left, b.top, b.width, b.height}},
                {"ground", {b.x_ground, b.y_ground}}, {"age_frames", b.age}, {"missed_frames", b.missed}});
        }
        nlohmann::json detections = nlohmann::json::array();
        for (std::size_t i = 0; i < detection_count_; ++i) {
            const cv::Rect2f& d = detections_[i];
            detections.push_back({d.x, d.y, d.width, d.height});
        }
        return {{"frame_index", frame_index_}, {"frames_seen", frames_seen_}, {"tracks", tracks},
            {"detections_px", detections}, {"identities", max_id_}};
    }

private:
    static const cv::Scalar& colour_of(int id)
    {
        return kIdColours[static_cast<std::size_t>(std::max(id, 0)) % kIdColours.size()];
    }

    // Frame thread, under the lock.
    void add_to_trail(const Box& b, int64_t frame)
    {
        Trail* slot = nullptr;
        Trail* free_slot = nullptr;
        Trail* oldest = &trails_[0];
        for (Trail& t : trails_) {
            if (t.id == b.id) {
                slot = &t;
                break;
            }
            if (free_slot == nullptr && t.id == 0) {
                free_slot = &t;
            }
            if (t.last_frame < oldest->last_frame) {
                oldest = &t;
            }
        }
        if (slot == nullptr) {
            slot = free_slot != nullptr ? free_slot : oldest;
        }
        if (slot->id != b.id) {
            *slot = Trail {};
            slot->id = b.id;
        }
        slot->last_frame = frame;
        slot->points[slot->next] = cv::Point2f(b.left + 0.5f * b.width, b.top + b.height);
        slot->next = (slot->next + 1) % kTrailLength;
        slot->count = std::min(slot->count + 1, kTrailLength);
    }

    MotProcessor& mot_;
    mutable std::mutex mutex_;
    int64_t frame_index_ = -1;
    uint64_t frames_seen_ = 0;
    int max_id_ = 0;
    std::array<Box, kMaxTracks> tracks_ {};
    std::size_t track_count_ = 0;
    std::array<cv::Rect2f, kMaxDetections> detections_ {};
    std::size_t detection_count_ = 0;
    std::array<Trail, kMaxTracks> trails_ {};
    // The encoder thread's copies.
    mutable std::array<Box, kMaxTracks> draw_boxes_ {};
    mutable std::size_t draw_tracks_ = 0;
    mutable std::array<cv::Rect2f, kMaxDetections> draw_detection_boxes_ {};
    mutable std::size_t draw_detections_ = 0;
    mutable std::array<Trail, kMaxTracks> draw_trails_ {};
};

} // namespace

std::unique_ptr<ModeOverlay> make_mot_overlay(MotProcessor& mot)
{
    return std::make_unique<MotOverlay>(mot);
}

} // namespace ocellus
