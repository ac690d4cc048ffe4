// slam: on the left view the front end's features of this frame (green with a disparity, grey
// without); the right view is replaced by a top view of the map (x forward at the start pose up, y
// left): the occupancy grid (white free, black occupied, grey unknown), the landmarks (orange), the
// trajectory (blue) and the robot (a triangle at the pose with its 2-sigma position ellipse in red).
// The view follows the trajectory and the landmarks, at least kMinSpanM across. A band with the pose,
// its uncertainty, the map and the loop closures.

#include "http/overlay_draw.h"
#include "http/overlay_modes.h"
#include "modes/slam.h"

#include <Eigen/Eigenvalues>
#include <opencv2/imgproc.hpp>

#include <algorithm>
#include <array>
#include <cmath>
#include <cstdio>
#include <mutex>
#include <numbers>

namespace ocellus {

namespace {

using overlay::kBandHeightPx;
using overlay::kTextY1;
using overlay::kTextY2;

constexpr std::size_t kMaxFeatures = 1024;
constexpr std::size_t kMaxLandmarks = 2048;
constexpr std::size_t kMaxTrail = 2048; // trajectory points kept; halved (every other one) when full
constexpr int kGridEveryFrames = 5; // the grid is copied every this many frames
constexpr double kMinSpanM = 4.0;
constexpr double kMarginFraction = 0.15;
constexpr double kRobotSizeM = 0.25;
constexpr double kSigmaScale = 2.0;
const cv::Scalar kFeatureColour(80, 220, 80);
const cv::Scalar kNoDepthColour(160, 160, 160);
const cv::Scalar kLandmarkColour(40, 160, 255);
const cv::Scalar kTrailColour(230, 120, 40);
const cv::Scalar kRobotColour(40, 40, 230);
const cv::Vec3b kFreeColour(255, 255, 255);
const cv::Vec3b kOccupiedColour(0, 0, 0);
const cv::Vec3b kUnknownColour(128, 128, 128);

class SlamOverlay final : public ModeOverlay {
public:
    explicit SlamOverlay(SlamProcessor& slam) : slam_(slam)
    {
        const slam::OccupancyGrid& g = slam_.grid();
        grid_params_ = g.params();
        grid_w_ = g.width_cells();
        grid_h_ = g.height_cells();
        occupied_ = g.occupied_log_odds();
        free_ = g.free_log_odds();
        cells_.assign(g.cells().size(), 0.0f);
        draw_cells_.assign(g.cells().size(), 0.0f);
    }

    // Frame thread: copies into buffers sized at construction.
    void latch(const ModeProcessor& /*processor*/, const FrameObservation& observation) override
    {
        const SlamFrameResult& r = slam_.last();
        const std::vector<slam::StereoFeature>& features = slam_.features();
        const slam::EkfSlam& ekf = slam_.filter().ekf();
        std::lock_guard lock(mutex_);
        last_ = r;
        frame_index_ = observation.frame_index;
        loop_closures_ = slam_.loop_closures();
        feature_count_ = std::min(features.size(), kMaxFeatures);
        for (std::size_t i = 0; i < feature_count_; ++i) {
            features_[i] = {cv::Point2f(features[i].u_px, features[i].v_px), features[i].d_px > 0};
        }
        landmark_count_ = std::min(static_cast<std::size_t>(std::max(0, ekf.num_landmarks())), kMaxLandmarks);
        for (std::size_t i = 0; i < landmark_count_; ++i) {
            const slam::Vec3 p = ekf.landmark(static_cast<int>(i));
            landmarks_[i] = cv::Point2f(static_cast<float>(p.x()), static_cast<float>(p.y()));
        }
        add_trail_point(cv::Point2f(static_cast<float>(r.pose.x()), static_cast<float>(r.pose.y())));
        if (frames_latched_++ % kGridEveryFrames == 0) {
            const std::span<const float> cells = slam_.grid().cells();
            if (cells.size() == cells_.size()) {
                std::copy(cells.begin(), cells.end(), cells_.begin());
            }
        }
    }

    void draw(int camera, cv::Mat& bgr) const override
    {
        if (bgr.rows < 2 * kBandHeightPx || bgr.cols < 2 * kBandHeightPx) {
            return;
        }
        if (camera == 1) {
            draw_top_view(bgr);
            return;
        }
        if (camera != 0) {
            return;
        }
        SlamFrameResult r;
        int64_t frame_index = 0;
        int loops = 0;
        std::size_t n = 0;
        {
            std::lock_guard lock(mutex_);
            r = last_;
            frame_index = frame_index_;
            loops = loop_closures_;
            n = feature_count_;
            std::copy_n(features_.begin(), n, draw_features_.begin());
        }
        for (std::size_t i = 0; i < n; ++i) {
            const Feature& f = draw_features_[i];
            cv::circle(bgr, f.at, 3, f.has_depth ? kFeatureColour : kNoDepthColour, 1, cv::LINE_AA);
        }
        overlay::draw_band(bgr);
        char line[192];
        std::snprintf(line, sizeof line, "%lld  pose %.2f %.2f m %.0f deg  sigma %.2f m", static_cast<long long>(frame_index),
            r.pose.x(), r.pose.y(), r.pose.z() * 180.0 / std::numbers::pi,
            std::sqrt(std::max(0.0, r.P(0, 0) + r.P(1, 1))));
        overlay::put_line(bgr, line, kTextY1);
        std::snprintf(line, sizeof line, "features %d  used %d/%d  noise %d  landmarks %d  loops %d", r.features, r.used,
            r.observed, r.rejected_noise, r.landmarks, loops);
        overlay::put_line(bgr, line, kTextY2);
    }

    nlohmann::json results() const override
    {
        std::lock_guard lock(mutex_);
        const SlamFrameResult& r = last_;
        int occupied = 0;
        int free = 0;
        for (const float l : cells_) {
            occupied += l > occupied_ ? 1 : 0;
            free += l < free_ ? 1 : 0;
        }
        nlohmann::json landmarks = nlohmann::json::array();
        for (std::size_t i = 0; i < landmark_count_; ++i) {
            landmarks.push_back({landmarks_[i].x, landmarks_[i].y});
        }
        return {{"frame_index", frame_index_}, {"t_ns", r.t_ns},
            {"pose", {{"x_m", r.pose.x()}, {"y_m", r.pose.y()}, {"phi_rad", r.pose.z()}}},
            {"pose_sigma",
                {{"x_m", std::sqrt(std::max(0.0, r.P(0, 0)))}, {"y_m", std::sqrt(std::max(0.0, r.P(1, 1)))},
                    {"phi_rad", std::sqrt(std::max(0.0, r.P(2, 2)))}}},
            {"features", r.features}, {"rejected_noise", r.rejected_noise}, {"observed", r.observed}, {"used", r.used},
            {"initialised", r.initialised}, {"landmarks", r.landmarks}, {"loop_closures", loop_closures_},
            {"landmarks_xy_m", landmarks},
            {"grid", {{"occupied_cells", occupied}, {"free_cells", free}, {"width_cells", grid_w_},
                         {"height_cells", grid_h_}, {"resolution_m", grid_params_.resolution_m}}}};
    }

private:
    struct Feature {
        cv::Point2f at;
        bool has_depth = false;
    };

    // Frame thread, under the lock. The newest pose is drawn from last_, so a skipped point is not lost
    // from the picture.
    void add_trail_point(cv::Point2f p)
    {
        if (trail_count_ == kMaxTrail) {
            for (std::size_t i = 0; i < kMaxTrail / 2; ++i) {
                trail_[i] = trail_[2 * i];
            }
            trail_count_ = kMaxTrail / 2;
            trail_stride_ *= 2;
        }
        if (trail_skip_++ % trail_stride_ == 0) {
            trail_[trail_count_++] = p;
        }
    }

    // Encoder thread only (draw_ buffers).
    void draw_top_view(cv::Mat& bgr) const
    {
        SlamFrameResult r;
        std::size_t landmarks = 0;
        std::size_t trail = 0;
        {
            std::lock_guard lock(mutex_);
            r = last_;
            landmarks = landmark_count_;
            std::copy_n(landmarks_.begin(), landmarks, draw_landmarks_.begin());
            trail = trail_count_;
            std::copy_n(trail_.begin(), trail, draw_trail_.begin());
            std::copy(cells_.begin(), cells_.end(), draw_cells_.begin());
        }
        const cv::Point2d pose(r.pose.x(), r.pose.y());
        // The view: the trajectory, the landmarks and the robot, with a margin.
        double x0 = pose.x, x1 = pose.x, y0 = pose.y, y1 = pose.y;
        const auto grow = [&](cv::Point2f p) {
            x0 = std::min(x0, static_cast<double>(p.x));
            x1 = std::max(x1, static_cast<double>(p.x));
            y0 = std::min(y0, static_cast<double>(p.y));
            y1 = std::max(y1, static_cast<double>(p.y));
        };
        std::for_each_n(draw_trail_.begin(), trail, grow);
        std::for_each_n(draw_landmarks_.begin(), landmarks, grow);
        // Image up = +x, image left = +y: the image's width spans y, its height spans x.
        const double span_x = std::max(kMinSpanM, (x1 - x0) * (1.0 + 2.0 * kMarginFraction));
        const double span_y = std::max(kMinSpanM, (y1 - y0) * (1.0 + 2.0 * kMarginFraction));
        const double usable_rows = bgr.rows - kBandHeightPx;
        const double px_per_m = std::min(usable_rows / span_x, bgr.cols / span_y);
        const double cx = 0.5 * (x0 + x1);
        const double cy = 0.5 * (y0 + y1);
        if (!std::isfinite(px_per_m) || !(px_per_m > 0.0) || !std::isfinite(cx) || !std::isfinite(cy)) {
            overlay::draw_band(bgr);
            overlay::put_line(bgr, "top view: the pose is not finite", kTextY1);
            return;
        }
        const double row_mid = kBandHeightPx + 0.5 * usable_rows;
        const auto to_px = [&](double x, double y) {
            return cv::Point2d(0.5 * bgr.cols - (y - cy) * px_per_m, row_mid - (x - cx) * px_per_m);
        };
        // The grid, a nearest cell per pixel.
        const double res = grid_params_.resolution_m;
        for (int v = 0; v < bgr.rows; ++v) {
            auto* out = bgr.ptr<cv::Vec3b>(v);
            const double x = cx + (row_mid - v) / px_per_m;
            const double fx = std::floor((x - grid_params_.origin_x_m) / res);
            for (int u = 0; u < bgr.cols; ++u) {
                const double y = cy - (u - 0.5 * bgr.cols) / px_per_m;
                const double fy = std::floor((y - grid_params_.origin_y_m) / res);
                if (!(fx >= 0.0 && fx < grid_w_ && fy >= 0.0 && fy < grid_h_)) {
                    out[u] = kUnknownColour;
                    continue;
                }
                const int ix = static_cast<int>(fx);
                const int iy = static_cast<int>(fy);
                const float l = draw_cells_[static_cast<std::size_t>(iy) * static_cast<std::size_t>(grid_w_) +
                    static_cast<std::size_t>(ix)];
                out[u] = l > occupied_ ? kOccupiedColour : l < free_ ? kFreeColour : kUnknownColour;
            }
        }
        for (std::size_t i = 0; i < landmarks; ++i) {
            cv::circle(bgr, to_px(draw_landmarks_[i].x, draw_landmarks_[i].y), 2, kLandmarkColour, cv::FILLED);
        }
        for (std::size_t i = 1; i < trail; ++i) {
            cv::line(bgr, to_px(draw_trail_[i - 1].x, draw_trail_[i - 1].y), to_px(draw_trail_[i].x, draw_trail_[i].y),
                kTrailColour, 2, cv::LINE_AA);
        }
        if (trail > 0) {
            cv::line(bgr, to_px(draw_trail_[trail - 1].x, draw_trail_[trail - 1].y), to_px(pose.x, pose.y), kTrailColour,
                2, cv::LINE_AA);
        }
        // The robot: a triangle along its heading and the 2-sigma ellipse of its position.
        const double phi = r.pose.z();
        const double c = std::cos(phi);
        const double s = std::sin(phi);
        const std::array<cv::Point2d, 3> body = {cv::Point2d(kRobotSizeM, 0), cv::Point2d(-0.5 * kRobotSizeM, 0.5 * kRobotSizeM),
            cv::Point2d(-0.5 * kRobotSizeM, -0.5 * kRobotSizeM)};
        std::array<cv::Point, 3> tri;
        for (std::size_t i = 0; i < 3; ++i) {
            const cv::Point2d p = to_px(pose.x + c * body[i].x - s * body[i].y, pose.y + s * body[i].x + c * body[i].y);
            tri[i] = cv::Point(cvRound(p.x), cvRound(p.y));
        }
        cv::fillConvexPoly(bgr, tri, kRobotColour, cv::LINE_AA);
        const Eigen::Matrix2d P = r.P.topLeftCorner<2, 2>();
        const Eigen::SelfAdjointEigenSolver<Eigen::Matrix2d> eig(P);
        if (eig.info() == Eigen::Success) {
            const Eigen::Vector2d ev = eig.eigenvalues().cwiseMax(0.0);
            const Eigen::Vector2d major = eig.eigenvectors().col(1);
            // Image angle of the major axis: image x = -y, image y = -x.
            const double angle = std::atan2(-major.x(), -major.y()) * 180.0 / std::numbers::pi;
            const cv::Size2d axes(kSigmaScale * std::sqrt(ev(1)) * px_per_m, kSigmaScale * std::sqrt(ev(0)) * px_per_m);
            const cv::Point2d centre = to_px(pose.x, pose.y);
            if (axes.width >= 1.0 && axes.width < 4.0 * bgr.cols) {
                cv::ellipse(bgr, cv::RotatedRect(centre, cv::Size2f(2.0f * static_cast<float>(axes.width),
                                                            2.0f * static_cast<float>(axes.height)), static_cast<float>(angle)),
                    kRobotColour, 1, cv::LINE_AA);
            }
        }
        overlay::draw_band(bgr);
        char line[160];
        std::snprintf(line, sizeof line, "top view  %.1f m across  landmarks %zu", bgr.cols / px_per_m, landmarks);
        overlay::put_line(bgr, line, kTextY1);
        overlay::put_line(bgr, "grid: white free, black occupied", kTextY2);
    }

    SlamProcessor& slam_;
    slam::OccupancyGridParams grid_params_;
    int grid_w_ = 0;
    int grid_h_ = 0;
    float occupied_ = 0;
    float free_ = 0;
    mutable std::mutex mutex_;
    SlamFrameResult last_;
    int64_t frame_index_ = -1;
    int loop_closures_ = 0;
    uint64_t frames_latched_ = 0;
    std::array<Feature, kMaxFeatures> features_ {};
    std::size_t feature_count_ = 0;
    std::array<cv::Point2f, kMaxLandmarks> landmarks_ {};
    std::size_t landmark_count_ = 0;
    std::array<cv::Point2f, kMaxTrail> trail_ {};
    std::size_t trail_count_ = 0;
    std::size_t trail_stride_ = 1;
    std::size_t trail_skip_ = 0;
    std::vector<float> cells_;
    // The encoder thread's copies.
    mutable std::array<Feature, kMaxFeatures> draw_features_ {};
    mutable std::array<cv::Point2f, kMaxLandmarks> draw_landmarks_ {};
    mutable std::array<cv::Point2f, kMaxTrail> draw_trail_ {};
    mutable std::vector<float> draw_cells_;
};

} // namespace

std::unique_ptr<ModeOverlay> make_slam_overlay(SlamProcessor& slam)
{
    return std::make_unique<SlamOverlay>(slam);
}

} // namespace ocellus
