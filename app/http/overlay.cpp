// The overlays of the modes this build has. Each is a small class next to the others so that a mode
// landing later adds its overlay here and nothing else in the server changes.

#include "http/overlay.h"

#include "modes/monitor.h"

#include <opencv2/imgproc.hpp>

#include <cstdio>
#include <mutex>

namespace ocellus {

namespace {

constexpr int kBandHeightPx = 44;
constexpr double kBandAlpha = 0.55;
constexpr double kFontScale = 0.5;
constexpr int kTextX = 8;
constexpr int kTextY1 = 17;
constexpr int kTextY2 = 36;
constexpr int kBarHeightPx = 6;
constexpr double kMaxLevel = 255.0;
const cv::Scalar kTextColour(255, 255, 255);
const cv::Scalar kLevelColour(80, 200, 80);
const cv::Scalar kDarkColour(200, 80, 40);
const cv::Scalar kBrightColour(40, 80, 230);

// monitor: a band at the top with level, exposure, focus and texture, and a bar under it whose green
// part is the mean level and whose blue (dark) and red (bright) ends are the clipped fractions.
class MonitorOverlay final : public ModeOverlay {
public:
    void latch(const ModeProcessor& processor, const FrameObservation& observation) override
    {
        const auto& monitor = static_cast<const MonitorProcessor&>(processor);
        std::lock_guard lock(mutex_);
        last_ = monitor.last();
        frame_index_ = observation.frame_index;
        frames_seen_ = monitor.frames_seen();
    }

    void draw(int camera, cv::Mat& bgr) const override
    {
        if (camera != 0 || bgr.rows < kBandHeightPx + kBarHeightPx || bgr.cols < kBandHeightPx) {
            return; // the monitor measures the first camera only
        }
        MonitorFrameResult r;
        int64_t frame_index = 0;
        {
            std::lock_guard lock(mutex_);
            r = last_;
            frame_index = frame_index_;
        }
        cv::Mat band = bgr(cv::Rect(0, 0, bgr.cols, kBandHeightPx));
        band.convertTo(band, -1, 1.0 - kBandAlpha, 0.0);
        char line[128];
        std::snprintf(line, sizeof line, "frame %lld  level %.0f  focus %.0f", static_cast<long long>(frame_index),
            r.stats.mean_level, r.stats.focus);
        cv::putText(bgr, line, {kTextX, kTextY1}, cv::FONT_HERSHEY_SIMPLEX, kFontScale, kTextColour, 1, cv::LINE_AA);
        std::snprintf(line, sizeof line, "dark %.1f%%  bright %.1f%%  texture %d/%d", 100.0 * r.stats.dark_fraction,
            100.0 * r.stats.bright_fraction, r.textured_tiles, r.tiles);
        cv::putText(bgr, line, {kTextX, kTextY2}, cv::FONT_HERSHEY_SIMPLEX, kFontScale, kTextColour, 1, cv::LINE_AA);

        const int y = kBandHeightPx;
        const int w = bgr.cols;
        const int level_px = static_cast<int>(w * std::clamp(r.stats.mean_level / kMaxLevel, 0.0, 1.0));
        const int dark_px = static_cast<int>(w * std::clamp(r.stats.dark_fraction, 0.0, 1.0));
        const int bright_px = static_cast<int>(w * std::clamp(r.stats.bright_fraction, 0.0, 1.0));
        cv::rectangle(bgr, cv::Rect(0, y, level_px, kBarHeightPx), kLevelColour, cv::FILLED);
        cv::rectangle(bgr, cv::Rect(0, y, dark_px, kBarHeightPx / 2), kDarkColour, cv::FILLED);
        cv::rectangle(bgr, cv::Rect(w - bright_px, y, bright_px, kBarHeightPx / 2), kBrightColour, cv::FILLED);
    }

    nlohmann::json results() const override
    {
        std::lock_guard lock(mutex_);
        return {{"frame_index", frame_index_}, {"frames_seen", frames_seen_}, {"t_ns", last_.t_ns},
            {"mean_level", last_.stats.mean_level}, {"dark_fraction", last_.stats.dark_fraction},
            {"bright_fraction", last_.stats.bright_fraction}, {"focus", last_.stats.focus},
            {"textured_tiles", last_.textured_tiles}, {"tiles", last_.tiles}};
    }

private:
    mutable std::mutex mutex_;
    MonitorFrameResult last_;
    int64_t frame_index_ = -1;
    uint64_t frames_seen_ = 0;
};

} // namespace

std::unique_ptr<ModeOverlay> make_overlay(const std::string& mode, const ModeProcessor& processor, std::string* why)
{
    if (mode == "monitor" && dynamic_cast<const MonitorProcessor*>(&processor) != nullptr) {
        return std::make_unique<MonitorOverlay>();
    }
    *why = "the operator surface has no overlay for the \"" + mode + "\" mode";
    return nullptr;
}

} // namespace ocellus
