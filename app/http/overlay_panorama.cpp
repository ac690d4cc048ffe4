// panorama: the tracked features on the camera image, an inset of the live preview (the mosaic with the
// frame over it, what the display shows) in the lower right corner, and a band with the state, the
// mosaic's size and frames, and the captures. POST /api/panorama/capture blends the next frame into the
// mosaic (as the button does), POST /api/panorama/reset starts a new mosaic from the next frame.

#include "http/overlay_draw.h"
#include "http/overlay_modes.h"
#include "modes/panorama.h"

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

constexpr std::size_t kMaxPoints = 1024;
constexpr int kInsetWidthPx = 240;
constexpr int kPointRadiusPx = 2;
const cv::Scalar kPointColour(80, 220, 80);
const cv::Scalar kLostColour(60, 60, 230);

class PanoramaOverlay final : public ModeOverlay {
public:
    explicit PanoramaOverlay(PanoramaProcessor& panorama) : panorama_(panorama) { }

    // Frame thread: copies into fixed buffers only (the inset is sized at the first frame).
    void latch(const ModeProcessor& /*processor*/, const FrameObservation& observation) override
    {
        const std::span<const cv::Point2f> points = panorama_.tracker().points();
        const cv::Mat& preview = panorama_.preview();
        std::lock_guard lock(mutex_);
        last_ = panorama_.last();
        counters_ = panorama_.counters();
        const sar::Mosaic* m = panorama_.mosaic();
        mosaic_ = m != nullptr ? cv::Size(m->image.cols, m->image.rows) : cv::Size();
        mosaic_frames_ = m != nullptr ? m->frames : 0;
        const std::vector<PanoramaBlendRecord>& blends = panorama_.blends();
        have_blend_ = !blends.empty();
        if (have_blend_) {
            blend_ok_ = blends.back().ok;
            residual_ = blends.back().overlap_residual;
        }
        frame_index_ = observation.frame_index;
        point_count_ = last_.tracking ? std::min(points.size(), kMaxPoints) : 0;
        std::copy_n(points.begin(), point_count_, points_.begin());
        if (preview.empty() || preview.type() != CV_8UC3) {
            return;
        }
        if (inset_.empty()) {
            inset_.create(std::max(1, kInsetWidthPx * preview.rows / preview.cols), kInsetWidthPx, CV_8UC3);
        }
        overlay::subsample_into(preview, inset_);
    }

    void draw(int camera, cv::Mat& bgr) const override
    {
        if (camera != 0 || bgr.rows < 2 * kBandHeightPx || bgr.cols < 2 * kBandHeightPx) {
            return;
        }
        {
            std::lock_guard lock(mutex_);
            draw_r_ = last_;
            draw_counters_ = counters_;
            draw_frame_ = frame_index_;
            draw_points_count_ = point_count_;
            std::copy_n(points_.begin(), point_count_, draw_points_.begin());
            draw_mosaic_ = mosaic_;
            draw_mosaic_frames_ = mosaic_frames_;
            if (!inset_.empty()) {
                inset_.copyTo(draw_inset_);
            }
        }
        for (std::size_t i = 0; i < draw_points_count_; ++i) {
            cv::circle(bgr, draw_points_[i], kPointRadiusPx, kPointColour, cv::FILLED);
        }
        overlay::draw_inset(bgr, draw_inset_, "panorama");
        overlay::draw_band(bgr);
        const PanoramaFrameResult& r = draw_r_;
        char line[192];
        std::snprintf(line, sizeof line, "%lld %s  feat %d  mosaic %dx%d (%d)", static_cast<long long>(draw_frame_),
            r.tracking ? "tracking" : "LOST", r.features, draw_mosaic_.width, draw_mosaic_.height, draw_mosaic_frames_);
        overlay::put_line(bgr, line, kTextY1, r.tracking ? overlay::kTextColour : kLostColour);
        std::snprintf(line, sizeof line, "captures %llu  blended %llu  refused %llu  failed %llu",
            static_cast<unsigned long long>(draw_counters_.captures_requested),
            static_cast<unsigned long long>(draw_counters_.blends_applied),
            static_cast<unsigned long long>(draw_counters_.captures_refused),
            static_cast<unsigned long long>(draw_counters_.blends_failed));
        overlay::put_line(bgr, line, kTextY2);
    }

    nlohmann::json results() const override
    {
        std::lock_guard lock(mutex_);
        const PanoramaFrameResult& r = last_;
        const PanoramaCounters& k = counters_;
        nlohmann::json out = {{"frame_index", frame_index_}, {"t_ns", r.t_ns}, {"tracking", r.tracking},
            {"features", r.features},
            {"mosaic", {{"width", mosaic_.width}, {"height", mosaic_.height}, {"frames", mosaic_frames_}}},
            {"counters",
                {{"captures_requested", k.captures_requested}, {"captures_refused", k.captures_refused},
                    {"blends_applied", k.blends_applied}, {"blends_failed", k.blends_failed},
                    {"output_errors", k.output_errors}, {"resets", k.resets}, {"button_presses", k.button_presses},
                    {"frames_tracked", k.frames_tracked}, {"frames_lost", k.frames_lost}}}};
        if (have_blend_) {
            out["last_blend"] = {{"ok", blend_ok_}, {"overlap_residual", residual_}};
        }
        if (r.tracking) {
            nlohmann::json outline = nlohmann::json::array();
            for (const cv::Point2f& p : r.outline_px) {
                outline.push_back({p.x, p.y});
            }
            out["outline_px"] = outline;
        }
        return out;
    }

    std::vector<ModeAction> actions() override
    {
        return {{"panorama/capture",
                    "Blend the next frame into the mosaic (as the capture button does); refused while the mosaic is "
                    "not tracked or a blend is running (see the counters).",
                    [this](const nlohmann::json& /*request*/) -> ActionReply {
                        panorama_.request_capture();
                        std::lock_guard lock(mutex_);
                        return {202, {{"capture", "requested"}, {"tracking", last_.tracking}}};
                    }},
            {"panorama/reset", "Start a new mosaic from the next frame (the current one is dropped).",
                [this](const nlohmann::json& /*request*/) -> ActionReply {
                    panorama_.request_reset();
                    return {202, {{"reset", "requested"}}};
                }}};
    }

private:
    PanoramaProcessor& panorama_;
    mutable std::mutex mutex_;
    PanoramaFrameResult last_;
    PanoramaCounters counters_;
    cv::Size mosaic_;
    int mosaic_frames_ = 0;
    bool have_blend_ = false;
    bool blend_ok_ = false;
    double residual_ = 0;
    int64_t frame_index_ = -1;
    std::array<cv::Point2f, kMaxPoints> points_ {};
    std::size_t point_count_ = 0;
    cv::Mat inset_;
    // The encoder thread's copies.
    mutable PanoramaFrameResult draw_r_;
    mutable PanoramaCounters draw_counters_;
    mutable int64_t draw_frame_ = -1;
    mutable std::array<cv::Point2f, kMaxPoints> draw_points_ {};
    mutable std::size_t draw_points_count_ = 0;
    mutable cv::Size draw_mosaic_;
    mutable int draw_mosaic_frames_ = 0;
    mutable cv::Mat draw_inset_;
};

} // namespace

std::unique_ptr<ModeOverlay> make_panorama_overlay(PanoramaProcessor& panorama)
{
    return std::make_unique<PanoramaOverlay>(panorama);
}

} // namespace ocellus
