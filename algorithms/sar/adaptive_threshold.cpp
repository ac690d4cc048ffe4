// Adaptive RANSAC distance threshold (Lee and Jang 2018, Table 3); see adaptive_threshold.h.

#include "sar/adaptive_threshold.h"

#include <algorithm>
#include <cmath>

namespace ocellus::sar {

bool AdaptiveThresholdParams::valid(std::string* why) const
{
    if (!histogram.valid(why)) {
        return false;
    }
    if (interval_frames < 1) {
        *why = "threshold interval must be at least 1 frame";
        return false;
    }
    if (!(impulse_factor > 1.0)) {
        *why = "impulse factor must exceed 1";
        return false;
    }
    if (!(initial_fraction > 0.0 && initial_fraction < 1.0)) {
        *why = "initial threshold fraction must be in (0, 1)";
        return false;
    }
    if (!(min_threshold_px >= 0.0) || !(max_factor >= 1.0)) {
        *why = "threshold clamp needs min_threshold_px >= 0 and max_factor >= 1";
        return false;
    }
    if (min_features < 2 || max_features < min_features) {
        *why = "threshold needs 2 <= min_features <= max_features";
        return false;
    }
    return true;
}

bool AdaptiveThreshold::configure(const AdaptiveThresholdParams& params, std::string* why)
{
    if (!params.valid(why)) {
        return false;
    }
    params_ = params;
    sum_.assign(static_cast<std::size_t>(params.max_features), 0.0);
    count_.assign(static_cast<std::size_t>(params.max_features), 0);
    means_.reserve(static_cast<std::size_t>(params.max_features));
    scratch_.reserve(params.histogram.bins);
    reset();
    return true;
}

void AdaptiveThreshold::reset()
{
    std::fill(sum_.begin(), sum_.end(), 0.0);
    std::fill(count_.begin(), count_.end(), 0);
    t_nor_ = params_.initial_fraction;
    last_t1_px_ = 0;
    frame_ = 0;
    updates_ = 0;
}

void AdaptiveThreshold::forget(int slot)
{
    if (slot >= 0 && slot < static_cast<int>(sum_.size())) {
        sum_[static_cast<std::size_t>(slot)] = 0;
        count_[static_cast<std::size_t>(slot)] = 0;
    }
}

void AdaptiveThreshold::add(int slot, double distance_px)
{
    if (slot >= 0 && slot < static_cast<int>(sum_.size()) && std::isfinite(distance_px)) {
        sum_[static_cast<std::size_t>(slot)] += distance_px;
        ++count_[static_cast<std::size_t>(slot)];
    }
}

bool AdaptiveThreshold::end_frame(double s_px)
{
    if (++frame_ < params_.interval_frames) {
        return false;
    }
    frame_ = 0;
    means_.clear();
    double mean_of_means = 0;
    for (std::size_t j = 0; j < sum_.size(); ++j) {
        if (count_[j] > 0) {
            means_.push_back(sum_[j] / count_[j]);
            mean_of_means += means_.back();
        }
        sum_[j] = 0;
        count_[j] = 0;
    }
    if (static_cast<int>(means_.size()) < params_.min_features || !(s_px > 0)) {
        return false;
    }
    mean_of_means /= static_cast<double>(means_.size());
    // Step 4: impulse errors out.
    const double limit = params_.impulse_factor * mean_of_means;
    means_.erase(std::remove_if(means_.begin(), means_.end(), [limit](double m) { return m > limit; }),
        means_.end());
    if (static_cast<int>(means_.size()) < params_.min_features) {
        return false;
    }
    const double t1 = histogram_threshold(means_, params_.histogram, scratch_);
    if (!(t1 > 0)) {
        return false;
    }
    const double t0 = params_.initial_fraction * s_px;
    last_t1_px_ = std::clamp(t1, params_.min_threshold_px, std::max(params_.min_threshold_px, params_.max_factor * t0));
    t_nor_ = last_t1_px_ / s_px;
    ++updates_;
    return true;
}

} // namespace ocellus::sar
