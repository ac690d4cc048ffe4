// KLT stereo front end; see front_end.h.

#include "slam/front_end.h"

#include "stereo/stereo_matcher.h"

#include <opencv2/calib3d.hpp>
#include <opencv2/imgproc.hpp>
#include <opencv2/video/tracking.hpp>

#include <cmath>
#include <limits>

namespace ocellus::slam {

namespace {

bool fail(std::string* why, const std::string& message)
{
    if (why) {
        *why = message;
    }
    return false;
}

constexpr double kLkEpsilon = 0.01;
constexpr int kLkIterations = 30;
constexpr int kCornerBlockSize = 3;
constexpr int kCandidatesPerSlot = 4; // corners asked of the detector per missing feature

class CensusDisparity final : public DisparitySource {
public:
    bool init(const StereoParams& params, int width, int height, std::string* why)
    {
        return matcher_.configure(params, width, height, why);
    }
    bool compute(const cv::Mat& left, const cv::Mat& right, cv::Mat* disparity_px, std::string* why) override
    {
        if (!matcher_.compute(view_of(left, 0), view_of(right, 0), why)) {
            return false;
        }
        matcher_.disparity_q4().convertTo(*disparity_px, CV_32F, 1.0 / 16.0);
        return true;
    }
    const char* name() const override { return "census_sgm"; }

private:
    StereoMatcher matcher_;
};

class SgbmDisparity final : public DisparitySource {
public:
    SgbmDisparity(int num_disparities, int block_size) :
        sgbm_(cv::StereoSGBM::create(0, num_disparities, block_size, 8 * block_size * block_size,
            32 * block_size * block_size, 1, 0, 10, 100, 2, cv::StereoSGBM::MODE_SGBM))
    {
    }
    bool compute(const cv::Mat& left, const cv::Mat& right, cv::Mat* disparity_px, std::string* why) override
    {
        if (left.type() != CV_8UC1 || right.type() != CV_8UC1 || left.size() != right.size()) {
            return fail(why, "sgbm: wants two grey images of one size");
        }
        sgbm_->compute(left, right, q4_);
        q4_.convertTo(*disparity_px, CV_32F, 1.0 / 16.0);
        return true;
    }
    const char* name() const override { return "cv_sgbm"; }

private:
    cv::Ptr<cv::StereoSGBM> sgbm_;
    cv::Mat q4_;
};

} // namespace

std::unique_ptr<DisparitySource> make_census_disparity(
    const StereoParams& params, int width, int height, std::string* why)
{
    auto d = std::make_unique<CensusDisparity>();
    if (!d->init(params, width, height, why)) {
        return nullptr;
    }
    return d;
}

std::unique_ptr<DisparitySource> make_sgbm_disparity(int num_disparities, int block_size)
{
    return std::make_unique<SgbmDisparity>(num_disparities, block_size);
}

bool FrontEndParams::valid(std::string* why) const
{
    if (features < 1 || features > 512) {
        return fail(why, "front end: features must be 1..512");
    }
    if (!(quality > 0) || quality >= 1) {
        return fail(why, "front end: quality must be in (0, 1)");
    }
    if (lk_window_px < 5 || lk_window_px % 2 == 0 || lk_levels < 0 || lk_levels > 6) {
        return fail(why, "front end: lk_window_px must be odd >= 5, lk_levels 0..6");
    }
    if (!(min_distance_px >= 0) || !(max_fb_error_px > 0) || border_px < 2) {
        return fail(why, "front end: min_distance_px >= 0, max_fb_error_px > 0, border_px >= 2");
    }
    if (!(f_px > 0) || !(baseline_m > 0)) {
        return fail(why, "front end: f_px and baseline_m must be > 0");
    }
    if (!(max_depth_std_m >= 0) || drop_rejected_frames < 0) {
        return fail(why, "front end: max_depth_std_m and drop_rejected_frames must be >= 0");
    }
    return true;
}

float sample_disparity(const cv::Mat& disparity_px, float u_px, float v_px)
{
    const int x0 = static_cast<int>(std::floor(u_px));
    const int y0 = static_cast<int>(std::floor(v_px));
    if (x0 < 0 || y0 < 0 || x0 + 1 >= disparity_px.cols || y0 + 1 >= disparity_px.rows) {
        return -1.0f;
    }
    const float fx = u_px - static_cast<float>(x0);
    const float fy = v_px - static_cast<float>(y0);
    float sum = 0;
    float wsum = 0;
    for (int dy = 0; dy < 2; ++dy) {
        for (int dx = 0; dx < 2; ++dx) {
            const float d = disparity_px.at<float>(y0 + dy, x0 + dx);
            const float w = (dx ? fx : 1 - fx) * (dy ? fy : 1 - fy);
            if (d > 0) {
                sum += w * d;
                wsum += w;
            }
        }
    }
    return wsum > 1e-3f ? sum / wsum : -1.0f;
}

float patch_depth_std(const cv::Mat& disparity_px, float u_px, float v_px, double f_px, double baseline_m)
{
    const int x = static_cast<int>(std::lround(u_px));
    const int y = static_cast<int>(std::lround(v_px));
    constexpr float kInf = std::numeric_limits<float>::infinity();
    if (x < 1 || y < 1 || x + 1 >= disparity_px.cols || y + 1 >= disparity_px.rows) {
        return kInf;
    }
    double sum = 0;
    double sum2 = 0;
    for (int dy = -1; dy <= 1; ++dy) {
        for (int dx = -1; dx <= 1; ++dx) {
            const float d = disparity_px.at<float>(y + dy, x + dx);
            if (!(d > 0)) {
                return kInf;
            }
            const double z = f_px * baseline_m / d;
            sum += z;
            sum2 += z * z;
        }
    }
    const double mean = sum / 9.0;
    return static_cast<float>(std::sqrt(std::max(0.0, sum2 / 9.0 - mean * mean)));
}

bool StereoFrontEnd::usable(const cv::Mat& disparity_px, const cv::Point2f& p) const
{
    return sample_disparity(disparity_px, p.x, p.y) > 0 &&
        patch_depth_std(disparity_px, p.x, p.y, params_.f_px, params_.baseline_m) <= params_.max_depth_std_m;
}

void StereoFrontEnd::add_track(const cv::Point2f& p, int rejected)
{
    points_.push_back(p);
    ids_.push_back(next_id_++);
    rejected_.push_back(rejected);
}

bool StereoFrontEnd::configure(const FrontEndParams& params, int width, int height, std::string* why)
{
    if (!params.valid(why)) {
        return false;
    }
    if (width < 4 * params.border_px || height < 4 * params.border_px) {
        return fail(why, "front end: image too small for its border");
    }
    params_ = params;
    width_ = width;
    height_ = height;
    const auto n = static_cast<std::size_t>(params.features);
    points_.reserve(n);
    ids_.reserve(n);
    rejected_.reserve(n);
    fallback_.reserve(kCandidatesPerSlot * n);
    next_.reserve(n);
    back_.reserve(n);
    status_.reserve(n);
    status_back_.reserve(n);
    err_.reserve(n);
    corners_.reserve(kCandidatesPerSlot * n);
    mask_.create(height, width, CV_8UC1);
    prev_.create(height, width, CV_8UC1);
    reset();
    return true;
}

void StereoFrontEnd::reset()
{
    points_.clear();
    ids_.clear();
    rejected_.clear();
    prev_pyr_.clear();
    next_id_ = 1;
}

bool StereoFrontEnd::process(
    const cv::Mat& left, const cv::Mat& disparity_px, std::vector<StereoFeature>* out, std::string* why)
{
    if (left.type() != CV_8UC1 || left.cols != width_ || left.rows != height_) {
        return fail(why, "front end: left image is not grey of the configured size");
    }
    if (disparity_px.type() != CV_32FC1 || disparity_px.size() != left.size()) {
        return fail(why, "front end: disparity is not CV_32FC1 of the image size");
    }
    const cv::Size win(params_.lk_window_px, params_.lk_window_px);
    cv::buildOpticalFlowPyramid(left, pyr_, win, params_.lk_levels);
    const cv::TermCriteria term(cv::TermCriteria::COUNT | cv::TermCriteria::EPS, kLkIterations, kLkEpsilon);
    if (!points_.empty() && !prev_pyr_.empty()) {
        cv::calcOpticalFlowPyrLK(prev_pyr_, pyr_, points_, next_, status_, err_, win, params_.lk_levels, term);
        cv::calcOpticalFlowPyrLK(pyr_, prev_pyr_, next_, back_, status_back_, err_, win, params_.lk_levels, term);
        std::size_t kept = 0;
        const auto b = static_cast<float>(params_.border_px);
        for (std::size_t i = 0; i < points_.size(); ++i) {
            const cv::Point2f& p = next_[i];
            const bool inside =
                p.x >= b && p.y >= b && p.x < static_cast<float>(width_) - b && p.y < static_cast<float>(height_) - b;
            const cv::Point2f fb = back_[i] - points_[i];
            if (!status_[i] || !status_back_[i] || !inside ||
                fb.dot(fb) > params_.max_fb_error_px * params_.max_fb_error_px) {
                continue;
            }
            int rejected = 0;
            if (params_.max_depth_std_m > 0) {
                rejected = usable(disparity_px, p) ? 0 : rejected_[i] + 1;
                if (params_.drop_rejected_frames > 0 && rejected >= params_.drop_rejected_frames) {
                    continue;
                }
            }
            points_[kept] = p;
            ids_[kept] = ids_[i];
            rejected_[kept] = rejected;
            ++kept;
        }
        points_.resize(kept);
        ids_.resize(kept);
        rejected_.resize(kept);
    }
    const int missing = params_.features - static_cast<int>(points_.size());
    if (missing > 0) {
        mask_.setTo(0);
        cv::rectangle(mask_,
            cv::Rect(
                params_.border_px, params_.border_px, width_ - 2 * params_.border_px, height_ - 2 * params_.border_px),
            cv::Scalar(255), cv::FILLED);
        const int r = static_cast<int>(std::ceil(params_.min_distance_px));
        for (const cv::Point2f& p : points_) {
            cv::circle(mask_, cv::Point(cvRound(p.x), cvRound(p.y)), r, cv::Scalar(0), cv::FILLED);
        }
        const bool prefer = params_.max_depth_std_m > 0;
        cv::goodFeaturesToTrack(left, corners_, prefer ? kCandidatesPerSlot * missing : missing, params_.quality,
            params_.min_distance_px, mask_, kCornerBlockSize, false);
        // Strongest first, those the noise filter passes before the others.
        fallback_.clear();
        int added = 0;
        for (const cv::Point2f& c : corners_) {
            if (added == missing) {
                break;
            }
            if (prefer && !usable(disparity_px, c)) {
                fallback_.push_back(c);
                continue;
            }
            add_track(c, 0);
            ++added;
        }
        for (std::size_t i = 0; added < missing && i < fallback_.size(); ++i, ++added) {
            add_track(fallback_[i], 1);
        }
    }
    std::swap(prev_pyr_, pyr_);
    out->resize(points_.size());
    for (std::size_t i = 0; i < points_.size(); ++i) {
        StereoFeature& f = (*out)[i];
        f.track_id = ids_[i];
        f.u_px = points_[i].x;
        f.v_px = points_[i].y;
        f.d_px = sample_disparity(disparity_px, f.u_px, f.v_px);
        f.depth_std_m = patch_depth_std(disparity_px, f.u_px, f.v_px, params_.f_px, params_.baseline_m);
    }
    return true;
}

} // namespace ocellus::slam
