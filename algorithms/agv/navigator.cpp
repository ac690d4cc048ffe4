// Per-frame AGV step: obstacles every frame, landmarks and lines interleaved, odometry fusion; see
// navigator.h.

#include "agv/navigator.h"

#include <algorithm>

namespace ocellus::agv {

bool AgvParams::valid(std::string* why) const
{
    return camera.valid(why) && floor.valid(why) && obstacles.valid(why) && collision.valid(why)
        && lines.valid(why) && landmarks.valid(why) && stereo_error.valid(why) && pose.valid(why);
}

bool AgvNavigator::configure(const AgvParams& params, const AgvMap& map, std::string* why)
{
    if (!params.valid(why) || !map.valid(why)) {
        return false;
    }
    p_ = params;
    p_.landmarks.design = map.design;
    map_ = map;
    if (!obstacles_.configure(p_.camera, p_.floor, p_.obstacles, why) || !collision_.configure(p_.collision, why)
        || !lines_.configure(p_.camera, p_.lines, why) || !landmarks_.configure(p_.camera, p_.landmarks, why)
        || !pose_.configure(p_.pose, why)) {
        return false;
    }
    fixes_.clear();
    fixes_.reserve(static_cast<std::size_t>(p_.landmarks.max_landmarks));
    frame_ = 0;
    return true;
}

void AgvNavigator::reset_pose(const Pose2D& pose, int64_t t_ns)
{
    pose_.reset(pose, t_ns);
    collision_.reset();
}

bool AgvNavigator::process(int64_t t_ns, const cv::Mat& left, const cv::Mat& disparity_q4, const cv::Mat& valid,
    std::span<const OdometrySample> odometry, AgvOutput* out, std::string* why)
{
    const cv::Size size(p_.camera.width_px, p_.camera.height_px);
    if (left.type() != CV_8UC1 || left.size() != size || disparity_q4.type() != CV_16SC1
        || disparity_q4.size() != size || valid.type() != CV_8UC1 || valid.size() != size) {
        if (why) {
            *why = "agv: need left CV_8UC1, disparity CV_16SC1 and valid CV_8UC1 of "
                + std::to_string(size.width) + "x" + std::to_string(size.height);
        }
        return false;
    }
    for (const OdometrySample& s : odometry) {
        pose_.predict(s);
    }
    AgvOutput& o = *out;
    o = AgvOutput{};
    o.t_ns = t_ns;
    o.obstacles = obstacles_.process(disparity_q4, valid);
    o.floor = obstacles_.floor();
    o.collision = collision_.process(t_ns, o.obstacles, pose_.speed_mps());
    o.command = o.collision.command;
    const bool frame_a = (frame_ % 2) == 0;
    ++frame_;
    o.kind = frame_a ? FrameKind::A_Landmarks : FrameKind::B_Lines;
    const int rejected_before = pose_.rejected();
    if (frame_a || !p_.interleave) {
        o.landmarks = landmarks_.process(left, disparity_q4, valid);
        fixes_.clear();
        for (const LandmarkDetection& d : o.landmarks) {
            if (d.range_m > 0.0 && map_.find(d.id)) {
                const double depth = p_.camera.depth_m(d.disparity_px);
                fixes_.push_back({d.id, d.range_m, d.bearing_rad, depth});
            }
        }
        if (p_.correct_pose && !fixes_.empty()) {
            Pose2D fix;
            double rms = 0.0;
            if (fixes_.size() >= 3 && pose_from_landmarks(fixes_, map_, &fix, &rms)) {
                // The farthest landmark bounds the error of a trilateration.
                double far_depth = 0.0;
                for (const LandmarkFix& f : fixes_) {
                    far_depth = std::max(far_depth, f.depth_m);
                }
                o.position_corrected = pose_.correct_position({fix.x_m, fix.y_m},
                    p_.stereo_error.position_sigma_m(p_.camera, far_depth));
                if (o.position_corrected) {
                    o.yaw_corrected = pose_.correct_yaw(fix.yaw_rad);
                }
            } else {
                // One landmark (the nearest, most precise) with the current yaw.
                const LandmarkFix* best = &fixes_.front();
                for (const LandmarkFix& f : fixes_) {
                    if (f.depth_m < best->depth_m) {
                        best = &f;
                    }
                }
                if (pose_from_landmark_and_yaw(*best, map_, pose_.pose().yaw_rad, &fix)) {
                    o.position_corrected = pose_.correct_position({fix.x_m, fix.y_m},
                        p_.stereo_error.position_sigma_m(p_.camera, best->depth_m));
                }
            }
        }
    }
    if (!frame_a || !p_.interleave) {
        o.lines = lines_.process(left, disparity_q4, valid, &o.floor);
        if (p_.correct_pose && o.lines.found) {
            o.yaw_corrected = pose_.correct_yaw(yaw_from_lines(o.lines.yaw_mod_quarter_rad, pose_.pose().yaw_rad))
                || o.yaw_corrected;
        }
    }
    o.corrections_rejected = pose_.rejected() - rejected_before;
    o.pose = pose_.pose();
    return true;
}

} // namespace ocellus::agv
