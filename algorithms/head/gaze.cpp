#include "head/gaze.h"

#include <algorithm>

namespace ocellus::head {

namespace {
constexpr double kNsToS = 1e-9;
}

bool GazeParams::valid(std::string* why) const
{
    if (!(fx_px > 0 && fy_px > 0 && std::isfinite(cx_px) && std::isfinite(cy_px))) {
        *why = "gaze needs positive focal lengths and a finite principal point";
        return false;
    }
    if (!(saccade_threshold_rad > 0 && saccade_refractory_s >= 0 && pursuit_gain >= 0 && max_velocity_radps > 0)) {
        *why = "gaze thresholds, gains and the velocity limit must be positive";
        return false;
    }
    if (!(alpha > 0 && alpha <= 1 && beta >= 0 && beta < 2)) {
        *why = "gaze filter gains need 0 < alpha <= 1 and 0 <= beta < 2";
        return false;
    }
    if (!(command_latency_s >= 0 && command_latency_s < 1 && vergence_gain >= 0 && lost_frames >= 1)) {
        *why = "gaze latency must be in [0, 1) s, vergence gain non-negative, lost_frames at least 1";
        return false;
    }
    return true;
}

bool GazeController::configure(const GazeParams& params, std::string* why)
{
    if (!params.valid(why)) {
        return false;
    }
    params_ = params;
    reset();
    return true;
}

void GazeController::reset()
{
    pan_ = {};
    tilt_ = {};
    vergence_ = {};
    vergence_velocity_ = 0.0;
    last_capture_ns_ = -1;
    last_saccade_ns_ = -1;
    missed_ = 0;
    counters_ = {};
}

void GazeController::AlphaBeta::update(double measured, double dt_s, double a, double b)
{
    if (!primed || dt_s <= 0.0) {
        if (!primed) {
            angle = measured;
            rate = 0.0;
            primed = true;
        }
        return;
    }
    angle += rate * dt_s;
    const double r = measured - angle;
    angle += a * r;
    rate += b * r / dt_s;
}

bool GazeController::set_intrinsics(double fx_px, double fy_px, double cx_px, double cy_px)
{
    if (!(fx_px > 0 && fy_px > 0 && std::isfinite(fx_px) && std::isfinite(fy_px) && std::isfinite(cx_px) &&
            std::isfinite(cy_px))) {
        return false;
    }
    params_.fx_px = fx_px;
    params_.fy_px = fy_px;
    params_.cx_px = cx_px;
    params_.cy_px = cy_px;
    return true;
}

GazeCommand GazeController::update(const GazeObservation& obs, int64_t now_ns, double now_pan, double now_tilt)
{
    using K = GazeCommand::Kind;
    ++counters_.frames;
    GazeCommand c;
    if (!obs.target_valid || !std::isfinite(obs.u_px) || !std::isfinite(obs.v_px)) {
        ++counters_.lost;
        if (++missed_ >= params_.lost_frames) {
            pan_.primed = tilt_.primed = false;
            c.kind = K::Hold;
        }
        return c;
    }
    missed_ = 0;
    const double dt = last_capture_ns_ < 0 ? 0.0 : static_cast<double>(obs.t_capture_ns - last_capture_ns_) * kNsToS;
    last_capture_ns_ = obs.t_capture_ns;
    // With a disparity the direction is the cyclopean one (the mean of the two image points), which the
    // symmetric vergence leaves unchanged; the dominant camera's alone would mix vergence into version.
    const double u_px = std::isfinite(obs.disparity_px) ? obs.u_px - 0.5 * obs.disparity_px : obs.u_px;
    const double pan_meas = obs.pan_rad - std::atan((u_px - params_.cx_px) / params_.fx_px);
    const double tilt_meas = obs.tilt_rad + std::atan((params_.cy_px - obs.v_px) / params_.fy_px);
    pan_.update(pan_meas, dt, params_.alpha, params_.beta);
    tilt_.update(tilt_meas, dt, params_.alpha, params_.beta);

    const double lead_s = params_.compensate_latency
        ? std::max(0.0, static_cast<double>(now_ns - obs.t_capture_ns) * kNsToS) + params_.command_latency_s
        : 0.0;
    c.predicted_pan = pan_.angle + pan_.rate * lead_s;
    c.predicted_tilt = tilt_.angle + tilt_.rate * lead_s;
    const double e_pan = c.predicted_pan - now_pan;
    const double e_tilt = c.predicted_tilt - now_tilt;
    const bool refractory =
        last_saccade_ns_ >= 0 && static_cast<double>(now_ns - last_saccade_ns_) * kNsToS < params_.saccade_refractory_s;
    if (std::hypot(e_pan, e_tilt) > params_.saccade_threshold_rad && !refractory) {
        c.kind = K::Saccade;
        // Land where the target will be when the move ends (about the refractory time).
        c.pan = c.predicted_pan + pan_.rate * params_.saccade_refractory_s;
        c.tilt = c.predicted_tilt + tilt_.rate * params_.saccade_refractory_s;
        last_saccade_ns_ = now_ns;
        ++counters_.saccades;
    } else if (refractory) {
        c.kind = K::None; // let the saccade land
    } else {
        c.kind = K::Pursuit;
        const double lim = params_.max_velocity_radps;
        c.pan = std::clamp(pan_.rate + params_.pursuit_gain * e_pan, -lim, lim);
        c.tilt = std::clamp(tilt_.rate + params_.pursuit_gain * e_tilt, -lim, lim);
        ++counters_.pursuit;
    }
    if (std::isfinite(obs.disparity_px)) {
        const double wanted = obs.vergence_rad + std::atan(obs.disparity_px / params_.fx_px); // d > 0: converge
        vergence_.update(wanted, dt, params_.alpha, params_.beta);
        const double since_capture_s = std::max(0.0, static_cast<double>(now_ns - obs.t_capture_ns) * kNsToS);
        const double now_vergence = obs.vergence_rad + vergence_velocity_ * since_capture_s;
        const double error = vergence_.angle + vergence_.rate * lead_s - now_vergence;
        const double lim = params_.max_velocity_radps;
        vergence_velocity_ = std::clamp(vergence_.rate + params_.vergence_gain * error, -lim, lim);
        c.vergence = true;
        c.left_pan_velocity = -0.5 * vergence_velocity_;
        c.right_pan_velocity = 0.5 * vergence_velocity_;
    } else {
        vergence_.primed = false;
        vergence_velocity_ = 0.0;
    }
    return c;
}

} // namespace ocellus::head
