// sar: the tracked features (inliers green, the outlier filter's rejects of this frame red), the
// object's outline (green while tracked), the pose axes at the object's centre (x red, y green, z blue
// out of the object towards the camera, each half the object's width long), and an inset of the
// projection image in the lower right corner (what the projector shows; black while the object is
// lost). A band with the state, the features, the adaptive threshold, the projector and the pose.

#include "http/overlay_draw.h"
#include "http/overlay_modes.h"
#include "modes/sar.h"

#include <opencv2/calib3d.hpp>
#include <opencv2/imgproc.hpp>

#include <array>
#include <cmath>
#include <cstdio>
#include <mutex>

namespace ocellus {

namespace {

using overlay::kBandHeightPx;
using overlay::kTextY1;
using overlay::kTextY2;

constexpr std::size_t kMaxPoints = 1024; // features drawn (sar.max_features is 600 by default)
constexpr int kInsetWidthPx = 160;
constexpr int kPointRadiusPx = 2;
const cv::Scalar kInlierColour(80, 220, 80);
const cv::Scalar kOutlierColour(60, 60, 230);
const cv::Scalar kOutlineColour(80, 220, 80);
const cv::Scalar kLostColour(60, 60, 230);
const std::array<cv::Scalar, 3> kAxisColours = {cv::Scalar(40, 40, 230), cv::Scalar(40, 200, 40), cv::Scalar(230, 120, 40)};

class SarOverlay final : public ModeOverlay {
public:
    explicit SarOverlay(SarProcessor& sar) : sar_(sar)
    {
        const SarGeometry& g = sar_.geometry();
        K_ = g.K_cam;
        dist_ = g.dist_cam;
        axis_m_ = 0.5 * sar_.object_width_m();
        if (g.projector_width > 0 && g.projector_height > 0) {
            const int h = std::max(1, kInsetWidthPx * g.projector_height / g.projector_width);
            inset_.create(h, kInsetWidthPx, CV_8UC3);
            inset_.setTo(cv::Scalar::all(0));
        }
    }

    // Frame thread: copies into fixed buffers only (the inset is a nearest-pixel subsample).
    void latch(const ModeProcessor& /*processor*/, const FrameObservation& observation) override
    {
        const sar::PlanarTracker& tracker = sar_.tracker();
        const std::span<const cv::Point2f> inliers = tracker.points();
        const std::span<const cv::Point2f> outliers = tracker.outlier_points();
        const SarFrameResult& r = sar_.last();
        std::lock_guard lock(mutex_);
        last_ = r;
        counters_ = sar_.counters();
        frame_index_ = observation.frame_index;
        inlier_count_ = std::min(inliers.size(), kMaxPoints);
        std::copy_n(inliers.begin(), inlier_count_, inliers_.begin());
        outlier_count_ = std::min(outliers.size(), kMaxPoints);
        std::copy_n(outliers.begin(), outlier_count_, outliers_.begin());
        outliers_total_ = outliers.size();
        if (inset_.empty()) {
            return;
        }
        const cv::Mat& projection = sar_.projection();
        if (!r.pose_ok || projection.empty() || projection.type() != CV_8UC3) {
            inset_.setTo(cv::Scalar::all(0));
            return;
        }
        overlay::subsample_into(projection, inset_);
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
            draw_inliers_ = inlier_count_;
            draw_outliers_ = outlier_count_;
            std::copy_n(inliers_.begin(), inlier_count_, draw_points_.begin());
            std::copy_n(outliers_.begin(), outlier_count_, draw_points_.begin() + static_cast<std::ptrdiff_t>(kMaxPoints));
            if (!inset_.empty()) {
                inset_.copyTo(draw_inset_);
            }
        }
        const SarFrameResult& r = draw_r_;
        for (std::size_t i = 0; i < draw_outliers_; ++i) {
            cv::circle(bgr, draw_points_[kMaxPoints + i], kPointRadiusPx, kOutlierColour, cv::FILLED);
        }
        for (std::size_t i = 0; i < draw_inliers_; ++i) {
            cv::circle(bgr, draw_points_[i], kPointRadiusPx, kInlierColour, cv::FILLED);
        }
        if (r.tracking) {
            std::array<cv::Point, 4> outline;
            for (std::size_t i = 0; i < 4; ++i) {
                outline[i] = cv::Point(cvRound(r.corners_px[i].x), cvRound(r.corners_px[i].y));
            }
            cv::polylines(bgr, outline, true, kOutlineColour, 2, cv::LINE_AA);
        }
        if (r.pose_ok) {
            draw_axes(bgr, r.T_cam_from_world);
        }
        overlay::draw_inset(bgr, draw_inset_, "projection");
        overlay::draw_band(bgr);
        char line[192];
        std::snprintf(line, sizeof line, "%lld %s  features %d (+%d)  outliers %zu  thr %.1f px  projector %s",
            static_cast<long long>(draw_frame_), r.tracking ? "tracking" : "LOST", r.features, r.added, draw_outliers_,
            r.threshold_px, r.projector_on ? "on" : "off");
        overlay::put_line(bgr, line, kTextY1, r.tracking ? overlay::kTextColour : kLostColour);
        if (r.pose_ok) {
            const cv::Vec3d& t = r.T_cam_from_world.t;
            std::snprintf(line, sizeof line, "object at %.3f %.3f %.3f m  losses %llu  detections %llu/%llu", t[0],
                t[1], t[2], static_cast<unsigned long long>(draw_counters_.losses),
                static_cast<unsigned long long>(draw_counters_.detections_applied),
                static_cast<unsigned long long>(draw_counters_.detections_run));
        } else {
            std::snprintf(line, sizeof line, "no pose  losses %llu  detections %llu/%llu",
                static_cast<unsigned long long>(draw_counters_.losses),
                static_cast<unsigned long long>(draw_counters_.detections_applied),
                static_cast<unsigned long long>(draw_counters_.detections_run));
        }
        overlay::put_line(bgr, line, kTextY2);
    }

    nlohmann::json results() const override
    {
        std::lock_guard lock(mutex_);
        const SarFrameResult& r = last_;
        nlohmann::json out = {{"frame_index", frame_index_}, {"t_ns", r.t_ns}, {"tracking", r.tracking},
            {"pose_ok", r.pose_ok}, {"projector_on", r.projector_on}, {"features", r.features},
            {"outliers", outliers_total_}, {"added", r.added}, {"threshold_px", r.threshold_px}, {"t_nor", r.t_nor},
            {"counters",
                {{"frames_tracked", counters_.frames_tracked}, {"frames_lost", counters_.frames_lost},
                    {"losses", counters_.losses}, {"detections_run", counters_.detections_run},
                    {"detections_applied", counters_.detections_applied},
                    {"display_frames", counters_.display_frames}, {"display_errors", counters_.display_errors}}}};
        if (r.tracking) {
            nlohmann::json corners = nlohmann::json::array();
            for (const cv::Point2f& p : r.corners_px) {
                corners.push_back({p.x, p.y});
            }
            out["corners_px"] = corners;
        }
        if (r.pose_ok) {
            cv::Vec3d rvec;
            cv::Rodrigues(r.T_cam_from_world.R, rvec);
            const cv::Vec3d& t = r.T_cam_from_world.t;
            out["pose"] = {{"t_m", {t[0], t[1], t[2]}}, {"r_rad", {rvec[0], rvec[1], rvec[2]}}};
        }
        return out;
    }

private:
    // Encoder thread only (draw_ buffers).
    void draw_axes(cv::Mat& bgr, const sar::RigidTransform& T) const
    {
        const double a = axis_m_;
        const std::array<cv::Point3d, 4> world = {cv::Point3d(0, 0, 0), cv::Point3d(a, 0, 0), cv::Point3d(0, a, 0),
            cv::Point3d(0, 0, -a)}; // -z: out of the object, towards the camera
        cv::Vec3d rvec;
        cv::Rodrigues(T.R, rvec);
        std::vector<cv::Point2d> image;
        cv::projectPoints(world, rvec, T.t, K_, dist_, image);
        if (image.size() != world.size()) {
            return;
        }
        for (const cv::Point2d& p : image) {
            if (!std::isfinite(p.x) || !std::isfinite(p.y)) {
                return;
            }
        }
        for (std::size_t i = 1; i < 4; ++i) {
            cv::arrowedLine(bgr, image[0], image[i], kAxisColours[i - 1], 2, cv::LINE_AA, 0, 0.15);
        }
    }

    SarProcessor& sar_;
    cv::Matx33d K_;
    std::vector<double> dist_;
    double axis_m_ = 0;
    mutable std::mutex mutex_;
    SarFrameResult last_;
    SarCounters counters_;
    int64_t frame_index_ = -1;
    std::array<cv::Point2f, kMaxPoints> inliers_ {};
    std::array<cv::Point2f, kMaxPoints> outliers_ {};
    std::size_t inlier_count_ = 0;
    std::size_t outlier_count_ = 0;
    std::size_t outliers_total_ = 0;
    cv::Mat inset_; // projector aspect, kInsetWidthPx wide
    // The encoder thread's copies.
    mutable SarFrameResult draw_r_;
    mutable SarCounters draw_counters_;
    mutable int64_t draw_frame_ = -1;
    mutable std::size_t draw_inliers_ = 0;
    mutable std::size_t draw_outliers_ = 0;
    mutable std::array<cv::Point2f, 2 * kMaxPoints> draw_points_ {};
    mutable cv::Mat draw_inset_;
};

} // namespace

std::unique_ptr<ModeOverlay> make_sar_overlay(SarProcessor& sar)
{
    return std::make_unique<SarOverlay>(sar);
}

} // namespace ocellus
