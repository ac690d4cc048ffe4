// Stereo SLAM: noise filter, delayed initialisation, validated update, loop closure; see stereo_slam.h.

#include "slam/stereo_slam.h"

#include "core/latency.h"

#include <Eigen/Cholesky>
#include <opencv2/core.hpp>
#include <opencv2/video/tracking.hpp>

#include <chrono>
#include <cmath>
#include <cstdint>

namespace ocellus::slam {

namespace {

bool fail(std::string* why, const char* message)
{
    if (why) {
        *why = message;
    }
    return false;
}

constexpr int kLkIterations = 30;
constexpr double kLkEpsilon = 0.01;
constexpr double kBoundSigmas = 3.0;

} // namespace

const char* to_string(SlamMethod m)
{
    switch (m) {
    case SlamMethod::Odometry: return "odometry";
    case SlamMethod::Batch: return "slam3d_batch";
    case SlamMethod::Validated: return "slam3d";
    }
    return "?";
}

bool MatWindows::window(float u_px, float v_px, int size, cv::Mat* out)
{
    const int half = size / 2;
    const int x = static_cast<int>(std::lround(u_px)) - half;
    const int y = static_cast<int>(std::lround(v_px)) - half;
    if (x < 0 || y < 0 || x + size > grey_.cols || y + size > grey_.rows || grey_.type() != CV_8UC1) {
        return false;
    }
    grey_(cv::Rect(x, y, size, size)).copyTo(*out);
    return true;
}

bool LoopClosureParams::valid(std::string* why) const
{
    if (patch_px < 7 || patch_px % 2 == 0 || lk_window_px < 5 || lk_window_px % 2 == 0 || lk_window_px >= patch_px ||
        search_px % 2 == 0 || search_px <= patch_px) {
        return fail(
            why, "loop closure: patch_px, lk_window_px, search_px odd with lk_window_px < patch_px < search_px");
    }
    if (min_unseen_frames < 1 || !(bound_m > 0) || !(max_dissimilarity > 0) || !(max_shift_px > 0)) {
        return fail(why, "loop closure: min_unseen_frames >= 1, bound_m, max_dissimilarity, max_shift_px > 0");
    }
    return true;
}

bool StereoSlamParams::valid(std::string* why) const
{
    if (!camera.valid(why) || !noise.valid(why) || !ekf.valid(why) || !loop.valid(why)) {
        return false;
    }
    if (!(max_depth_std_m > 0) || !(max_depth_m > 0) || !(min_disparity_px > 0)) {
        return fail(why, "slam: max_depth_std_m, max_depth_m and min_disparity_px must be > 0");
    }
    if (init_frames < 1 || init_frames > 100 || !(init_chi2 > 0)) {
        return fail(why, "slam: init_frames must be 1..100 and init_chi2 > 0");
    }
    if (retire_min_observations < 0 || retire_min_observations > 1000 || !(retire_rejected_fraction >= 0) ||
        retire_rejected_fraction >= 1) {
        return fail(why, "slam: retire_min_observations must be 0..1000 and retire_rejected_fraction in [0, 1)");
    }
    if (recycle_unseen_frames < 0 || recycle_unseen_frames > 1000000) {
        return fail(why, "slam: recycle_unseen_frames must be 0..1000000");
    }
    return true;
}

bool StereoSlam::configure(const StereoSlamParams& params, std::string* why)
{
    if (!params.valid(why) || !ekf_.configure(params.ekf, why)) {
        return false;
    }
    params_ = params;
    const auto n = static_cast<std::size_t>(params.ekf.max_observations);
    const auto nl = static_cast<std::size_t>(params.ekf.max_landmarks);
    tracks_.reserve(2 * n);
    next_tracks_.reserve(2 * n);
    obs_.reserve(2 * n);
    obs_track_.reserve(2 * n);
    accepted_.resize(2 * n);
    to_init_.reserve(2 * n);
    init_z_.reserve(2 * n);
    init_R_.reserve(2 * n);
    last_seen_.assign(nl, 0);
    attempts_.assign(nl, 0);
    rejections_.assign(nl, 0);
    retired_.assign(nl, 0);
    observations_.assign(nl, 0);
    held_.assign(nl, 0);
    has_patch_.assign(nl, 0);
    patches_.assign(nl, cv::Mat());
    for (cv::Mat& p : patches_) {
        p.create(params.loop.patch_px, params.loop.patch_px, CV_8UC1);
    }
    search_.create(params.loop.search_px, params.loop.search_px, CV_8UC1);
    canvas_.create(params.loop.search_px, params.loop.search_px, CV_8UC1);
    lk_in_.resize(1);
    lk_out_.resize(1);
    reset(Vec3::Zero(), Mat3::Identity() * 1e-6);
    return true;
}

void StereoSlam::reset(const Vec3& pose, const Mat3& P_pose)
{
    ekf_.reset(pose, P_pose);
    frame_ = 0;
    loop_closures_ = 0;
    tracks_.clear();
    std::fill(has_patch_.begin(), has_patch_.end(), uint8_t {0});
    std::fill(attempts_.begin(), attempts_.end(), uint16_t {0});
    std::fill(rejections_.begin(), rejections_.end(), uint16_t {0});
    std::fill(retired_.begin(), retired_.end(), uint8_t {0});
    std::fill(observations_.begin(), observations_.end(), uint16_t {0});
    retired_count_ = 0;
    recycled_count_ = 0;
}

int StereoSlam::recycle_slot() const
{
    if (params_.recycle_unseen_frames <= 0) {
        return -1;
    }
    int best = -1;
    for (int i = 0; i < ekf_.num_landmarks(); ++i) {
        const auto ui = static_cast<std::size_t>(i);
        if (held_[ui]) {
            continue;
        }
        if (retired_[ui]) {
            return i;
        }
        if (frame_ - last_seen_[ui] < params_.recycle_unseen_frames) {
            continue;
        }
        const auto b = static_cast<std::size_t>(best);
        if (best < 0 || observations_[ui] < observations_[b] ||
            (observations_[ui] == observations_[b] && last_seen_[ui] < last_seen_[b])) {
            best = i;
        }
    }
    return best;
}

void StereoSlam::store_patch(int landmark, const StereoFeature& f, ImageWindows* windows)
{
    if (!windows || !params_.loop.enabled) {
        return;
    }
    const auto i = static_cast<std::size_t>(landmark);
    has_patch_[i] = windows->window(f.u_px, f.v_px, params_.loop.patch_px, &patches_[i]) ? 1 : 0;
}

bool StereoSlam::try_loop_closure(const StereoFeature& f, const Vec3& z, const Mat3& R, ImageWindows* windows)
{
    if (!windows || !params_.loop.enabled) {
        return false;
    }
    if (!windows->window(f.u_px, f.v_px, params_.loop.search_px, &search_)) {
        return false;
    }
    Mat3 Gx;
    Mat3 Gz;
    const Vec3 pose = ekf_.pose();
    const Vec3 l_new = landmark_from(pose, z, &Gx, &Gz);
    const Mat3 P_new = Gx * ekf_.pose_covariance() * Gx.transpose() + Gz * R * Gz.transpose();
    const int centre_px = params_.loop.search_px / 2; // the middle pixel of the (odd) window
    const int patch_centre_px = params_.loop.patch_px / 2;
    const auto centre = static_cast<float>(centre_px);
    const auto patch_centre = static_cast<float>(patch_centre_px);
    const cv::Size win(params_.loop.lk_window_px, params_.loop.lk_window_px);
    const cv::TermCriteria term(cv::TermCriteria::COUNT | cv::TermCriteria::EPS, kLkIterations, kLkEpsilon);
    int match = -1;
    int matches = 0;
    for (int i = 0; i < ekf_.num_landmarks(); ++i) {
        const auto ui = static_cast<std::size_t>(i);
        if (!has_patch_[ui] || retired_[ui] || frame_ - last_seen_[ui] < params_.loop.min_unseen_frames) {
            continue;
        }
        const Vec3 diff = ekf_.landmark(i) - l_new;
        const double spread = std::sqrt((P_new + ekf_.landmark_covariance(i)).trace());
        if (diff.norm() > params_.loop.bound_m + kBoundSigmas * spread) {
            continue;
        }
        // The KLT dissimilarity with the search window placed at the hypothesised location: the patch's
        // centre starts on the new feature's pixel.
        // (LK wants images of one size: the patch is centred on a canvas of the search window's size.)
        const int pad = (params_.loop.search_px - params_.loop.patch_px) / 2;
        cv::copyMakeBorder(patches_[ui], canvas_, pad, pad, pad, pad, cv::BORDER_REPLICATE);
        lk_in_[0] = cv::Point2f(patch_centre + static_cast<float>(pad), patch_centre + static_cast<float>(pad));
        lk_out_[0] = cv::Point2f(centre, centre);
        cv::calcOpticalFlowPyrLK(
            canvas_, search_, lk_in_, lk_out_, lk_status_, lk_err_, win, 0, term, cv::OPTFLOW_USE_INITIAL_FLOW);
        const cv::Point2f shift = lk_out_[0] - cv::Point2f(centre, centre);
        if (lk_status_[0] && lk_err_[0] <= params_.loop.max_dissimilarity &&
            shift.dot(shift) <= params_.loop.max_shift_px * params_.loop.max_shift_px) {
            match = i;
            ++matches;
        }
    }
    if (matches != 1) {
        return false;
    }
    Track t;
    t.id = f.track_id;
    t.landmark = match;
    next_tracks_.push_back(t);
    LandmarkObservation o;
    o.landmark = match;
    o.z_robot_m = z;
    o.R_robot_m2 = R;
    obs_.push_back(o);
    obs_track_.push_back(static_cast<int>(next_tracks_.size()) - 1);
    ++stats_.loop_closures;
    ++loop_closures_;
    return true;
}

const SlamStepStats& StereoSlam::update(const StereoFeature* features, int n, ImageWindows* windows)
{
    ++frame_;
    stats_ = SlamStepStats {};
    stats_.features = n;
    next_tracks_.clear();
    obs_.clear();
    obs_track_.clear();
    to_init_.clear();
    init_z_.clear();
    init_R_.clear();
    const double max_obs = static_cast<double>(params_.ekf.max_observations);
    for (int k = 0; k < n; ++k) {
        const StereoFeature& f = features[k];
        const Track* old = nullptr;
        for (const Track& t : tracks_) {
            if (t.id == f.track_id) {
                old = &t;
                break;
            }
        }
        const double depth_m = f.d_px > 0 ? params_.camera.f_px * params_.camera.baseline_m / f.d_px : 0.0;
        const bool passes = f.d_px >= params_.min_disparity_px && depth_m <= params_.max_depth_m &&
            f.depth_std_m <= params_.max_depth_std_m;
        if (!passes) {
            ++stats_.rejected_noise;
            if (old && old->landmark >= 0) {
                next_tracks_.push_back(*old); // keeps its landmark, not observed this frame
            }
            continue;
        }
        Vec3 z;
        Mat3 R;
        robot_point(params_.camera, params_.noise, f.u_px, f.v_px, f.d_px, &z, &R);
        if (old && old->landmark >= 0) {
            if (static_cast<double>(obs_.size()) >= max_obs || retired_[static_cast<std::size_t>(old->landmark)]) {
                next_tracks_.push_back(*old);
                continue;
            }
            next_tracks_.push_back(*old);
            LandmarkObservation o;
            o.landmark = old->landmark;
            o.z_robot_m = z;
            o.R_robot_m2 = R;
            obs_.push_back(o);
            obs_track_.push_back(static_cast<int>(next_tracks_.size()) - 1);
            continue;
        }
        // Pending: delayed initialisation with consistent world positions.
        Mat3 Gz;
        const Vec3 l = landmark_from(ekf_.pose(), z, nullptr, &Gz);
        Track t;
        t.id = f.track_id;
        if (old) {
            t = *old;
            const Mat3 C = Gz * R * Gz.transpose() * 2.0;
            const Vec3 e = l - t.first_world;
            const Eigen::LLT<Mat3> llt(C);
            if (llt.info() == Eigen::Success && e.dot(llt.solve(e)) <= params_.init_chi2) {
                ++t.good_frames;
            } else {
                t.good_frames = 1;
                t.first_world = l;
            }
        } else {
            t.good_frames = 1;
            t.first_world = l;
        }
        if (t.good_frames >= params_.init_frames && params_.method != SlamMethod::Odometry) {
            if (static_cast<double>(obs_.size()) < max_obs && try_loop_closure(f, z, R, windows)) {
                continue;
            }
            t.landmark = -2; // initialise after the update
            to_init_.push_back(k);
            init_z_.push_back(z);
            init_R_.push_back(R);
        }
        next_tracks_.push_back(t);
    }
    stats_.observed = static_cast<int>(obs_.size());
    const auto t0 = std::chrono::steady_clock::now();
    if (!obs_.empty()) {
        const int m = static_cast<int>(obs_.size());
        switch (params_.method) {
        case SlamMethod::Batch: stats_.used = ekf_.update_gated(obs_.data(), m, accepted_.data()); break;
        case SlamMethod::Validated: stats_.used = ekf_.update_validated(obs_.data(), m, accepted_.data()); break;
        case SlamMethod::Odometry: break;
        }
    }
    stats_.update_ms = ms_since(t0);
    const int min_attempts = params_.retire_min_observations;
    for (std::size_t i = 0; i < obs_.size(); ++i) {
        const auto l = static_cast<std::size_t>(obs_[i].landmark);
        last_seen_[l] = frame_;
        observations_[l] = static_cast<uint16_t>(std::min<int>(observations_[l] + 1, UINT16_MAX));
        if (params_.method == SlamMethod::Validated && min_attempts > 0) {
            attempts_[l] = static_cast<uint16_t>(std::min<int>(attempts_[l] + 1, UINT16_MAX));
            rejections_[l] = static_cast<uint16_t>(std::min<int>(rejections_[l] + (accepted_[i] ? 0 : 1), UINT16_MAX));
            if (!retired_[l] && attempts_[l] >= min_attempts &&
                rejections_[l] > params_.retire_rejected_fraction * attempts_[l]) {
                retired_[l] = 1;
                ++retired_count_;
            }
        }
    }
    // New landmarks from the updated pose.
    std::fill(held_.begin(), held_.end(), uint8_t {0});
    for (const Track& t : next_tracks_) {
        if (t.landmark >= 0) {
            held_[static_cast<std::size_t>(t.landmark)] = 1;
        }
    }
    std::size_t ii = 0;
    for (Track& t : next_tracks_) {
        if (t.landmark != -2) {
            continue;
        }
        int l = ekf_.add_landmark(init_z_[ii], init_R_[ii]);
        if (l < 0) {
            const int slot = recycle_slot();
            l = slot >= 0 ? ekf_.replace_landmark(slot, init_z_[ii], init_R_[ii]) : -1;
            if (l >= 0) {
                const auto ul = static_cast<std::size_t>(l);
                retired_count_ -= retired_[ul];
                retired_[ul] = 0;
                attempts_[ul] = 0;
                rejections_[ul] = 0;
                ++recycled_count_;
                ++stats_.recycled;
            }
        }
        t.landmark = l;
        if (l >= 0) {
            const auto ul = static_cast<std::size_t>(l);
            last_seen_[ul] = frame_;
            observations_[ul] = 0;
            held_[ul] = 1;
            store_patch(l, features[to_init_[ii]], windows);
            ++stats_.initialised;
        } else {
            t.landmark = -1;
            t.good_frames = 0; // map full: stays pending
        }
        ++ii;
    }
    std::swap(tracks_, next_tracks_);
    return stats_;
}

} // namespace ocellus::slam
