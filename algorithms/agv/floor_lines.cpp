// Inverse perspective mapping, Sobel and Hough for painted floor lines; see floor_lines.h.

#include "agv/floor_lines.h"

#include <opencv2/imgproc.hpp>

#include <algorithm>
#include <cmath>
#include <numbers>

namespace ocellus::agv {

namespace {

constexpr double kPi = std::numbers::pi;
constexpr int kMaxTopViewPx = 4096;

double wrap_half_pi(double a)
{
    // to (-pi/4, pi/4]
    const double q = 0.5 * kPi;
    a = std::fmod(a, q);
    if (a <= -0.25 * kPi) {
        a += q;
    } else if (a > 0.25 * kPi) {
        a -= q;
    }
    return a;
}

} // namespace

bool FloorLineParams::valid(std::string* why) const
{
    auto fail = [&](const char* msg) {
        if (why) {
            *why = msg;
        }
        return false;
    };
    if (!(near_m > 0.0 && far_m > near_m) || !(half_width_m > 0.0) || !(resolution_m > 0.0)) {
        return fail("lines: need 0 < near_m < far_m, half_width_m > 0 and resolution_m > 0");
    }
    if ((far_m - near_m) / resolution_m > kMaxTopViewPx || 2.0 * half_width_m / resolution_m > kMaxTopViewPx) {
        return fail("lines: the top view would exceed 4096 pixels a side; raise resolution_m");
    }
    if (edge_threshold < 1 || min_votes < 1 || max_lines < 1) {
        return fail("lines: edge_threshold, min_votes and max_lines must be positive");
    }
    if (!(theta_step_deg > 0.0 && theta_step_deg <= 10.0) || !(gradient_window_deg >= 0.0)
        || !(suppress_deg >= 0.0)) {
        return fail("lines: theta_step_deg must be within (0, 10], the windows not negative");
    }
    if (floor_tolerance_px < 0.0 || floor_tolerance_rel < 0.0) {
        return fail("lines: floor tolerances must not be negative");
    }
    return true;
}

cv::Vec2d FloorLineDetector::top_view_to_vehicle(double col, double row) const
{
    return {p_.far_m - (row + 0.5) * p_.resolution_m, p_.half_width_m - (col + 0.5) * p_.resolution_m};
}

bool FloorLineDetector::configure(const StereoCamera& cam, const FloorLineParams& params, std::string* why)
{
    if (!cam.valid(why) || !params.valid(why)) {
        return false;
    }
    cam_ = cam;
    p_ = params;
    const int rows = static_cast<int>(std::lround((p_.far_m - p_.near_m) / p_.resolution_m));
    const int cols = static_cast<int>(std::lround(2.0 * p_.half_width_m / p_.resolution_m));
    map_x_.create(rows, cols, CV_32FC1);
    map_y_.create(rows, cols, CV_32FC1);
    cv::Mat inside(rows, cols, CV_8UC1);
    const cv::Matx33d H = cam.floor_to_image();
    for (int r = 0; r < rows; ++r) {
        for (int c = 0; c < cols; ++c) {
            const cv::Vec2d p = top_view_to_vehicle(c, r);
            const cv::Vec3d q = H * cv::Vec3d(p[0], p[1], 1.0);
            float u = -1.0F;
            float v = -1.0F;
            if (q[2] > 0.0) {
                u = static_cast<float>(q[0] / q[2]);
                v = static_cast<float>(q[1] / q[2]);
            }
            map_x_.at<float>(r, c) = u;
            map_y_.at<float>(r, c) = v;
            inside.at<uint8_t>(r, c) = (u >= 1.0F && v >= 1.0F && u < cam.width_px - 2 && v < cam.height_px - 2) ? 1 : 0;
        }
    }
    // The Sobel window of a pixel must lie inside too, or the image border becomes an edge.
    cv::erode(inside, inside_, cv::Mat(), cv::Point(-1, -1), 2);
    top_.create(rows, cols, CV_8UC1);
    gx_.create(rows, cols, CV_16SC1);
    gy_.create(rows, cols, CV_16SC1);
    gx_.setTo(0);
    gy_.setTo(0);
    n_theta_ = static_cast<int>(std::lround(180.0 / p_.theta_step_deg));
    rho_offset_ = std::ceil(std::hypot(rows, cols)) + 1.0;
    n_rho_ = static_cast<int>(2.0 * rho_offset_) + 1;
    acc_.assign(static_cast<std::size_t>(n_theta_) * static_cast<std::size_t>(n_rho_), 0);
    cos_.resize(static_cast<std::size_t>(n_theta_));
    sin_.resize(static_cast<std::size_t>(n_theta_));
    for (int t = 0; t < n_theta_; ++t) {
        const double th = (t + 0.5) * kPi / n_theta_;
        cos_[static_cast<std::size_t>(t)] = static_cast<float>(std::cos(th));
        sin_[static_cast<std::size_t>(t)] = static_cast<float>(std::sin(th));
    }
    lines_.clear();
    lines_.reserve(static_cast<std::size_t>(p_.max_lines));
    return true;
}

FloorLineResult FloorLineDetector::process(const cv::Mat& left, const cv::Mat& disparity_q4, const cv::Mat& valid,
    const FloorFit* floor)
{
    lines_.clear();
    FloorLineResult res;
    if (left.type() != CV_8UC1 || left.cols != cam_.width_px || left.rows != cam_.height_px) {
        return res;
    }
    // Bilinear resampling through the precomputed map (cv::remap would allocate its buffers per call).
    for (int r = 0; r < top_.rows; ++r) {
        const float* mx = map_x_.ptr<float>(r);
        const float* my = map_y_.ptr<float>(r);
        uint8_t* t = top_.ptr<uint8_t>(r);
        for (int c = 0; c < top_.cols; ++c) {
            const float u = mx[c];
            const float v = my[c];
            if (u < 0.0F || v < 0.0F || u >= static_cast<float>(left.cols - 1) || v >= static_cast<float>(left.rows - 1)) {
                t[c] = 0;
                continue;
            }
            const int ui = static_cast<int>(u);
            const int vi = static_cast<int>(v);
            const float a = u - static_cast<float>(ui);
            const float b = v - static_cast<float>(vi);
            const uint8_t* p0 = left.ptr<uint8_t>(vi) + ui;
            const uint8_t* p1 = p0 + left.step[0];
            const float top = (1.0F - a) * p0[0] + a * p0[1];
            const float bottom = (1.0F - a) * p1[0] + a * p1[1];
            t[c] = static_cast<uint8_t>(std::lround((1.0F - b) * top + b * bottom));
        }
    }
    // 3x3 Sobel; the border rows and columns are outside `inside_` anyway.
    for (int r = 1; r + 1 < top_.rows; ++r) {
        const uint8_t* a = top_.ptr<uint8_t>(r - 1);
        const uint8_t* m = top_.ptr<uint8_t>(r);
        const uint8_t* b = top_.ptr<uint8_t>(r + 1);
        int16_t* gx = gx_.ptr<int16_t>(r);
        int16_t* gy = gy_.ptr<int16_t>(r);
        for (int c = 1; c + 1 < top_.cols; ++c) {
            gx[c] = static_cast<int16_t>((a[c + 1] + 2 * m[c + 1] + b[c + 1]) - (a[c - 1] + 2 * m[c - 1] + b[c - 1]));
            gy[c] = static_cast<int16_t>((b[c - 1] + 2 * b[c] + b[c + 1]) - (a[c - 1] + 2 * a[c] + a[c + 1]));
        }
    }
    std::fill(acc_.begin(), acc_.end(), 0);
    const int window = static_cast<int>(std::ceil(p_.gradient_window_deg / p_.theta_step_deg));
    const bool check_floor = floor != nullptr && disparity_q4.type() == CV_16SC1 && disparity_q4.size() == left.size()
        && valid.type() == CV_8UC1 && valid.size() == left.size();
    auto on_floor = [&](int r, int c) {
        const int u = static_cast<int>(std::lround(map_x_.at<float>(r, c)));
        const int v = static_cast<int>(std::lround(map_y_.at<float>(r, c)));
        if (!valid.at<uint8_t>(v, u)) {
            return true; // unknown: let it vote
        }
        const double d = disparity_q4.at<int16_t>(v, u) / 16.0;
        const double df = floor->disparity_px(v);
        return std::abs(d - df) <= p_.floor_tolerance_px + p_.floor_tolerance_rel * df;
    };
    for (int r = 0; r < top_.rows; ++r) {
        const int16_t* gx = gx_.ptr<int16_t>(r);
        const int16_t* gy = gy_.ptr<int16_t>(r);
        const uint8_t* in = inside_.ptr<uint8_t>(r);
        for (int c = 0; c < top_.cols; ++c) {
            if (!in[c] || std::abs(gx[c]) + std::abs(gy[c]) < p_.edge_threshold || (check_floor && !on_floor(r, c))) {
                continue;
            }
            double th = std::atan2(static_cast<double>(gy[c]), static_cast<double>(gx[c]));
            if (th < 0.0) {
                th += kPi;
            }
            const int t0 = static_cast<int>(th / kPi * n_theta_);
            for (int k = -window; k <= window; ++k) {
                const int t = ((t0 + k) % n_theta_ + n_theta_) % n_theta_;
                // Orientations wrapped across pi flip the sign of rho.
                const float rho = static_cast<float>(c) * cos_[static_cast<std::size_t>(t)]
                    + static_cast<float>(r) * sin_[static_cast<std::size_t>(t)];
                const int rb = static_cast<int>(std::lround(rho + rho_offset_));
                ++acc_[static_cast<std::size_t>(t) * static_cast<std::size_t>(n_rho_) + static_cast<std::size_t>(rb)];
            }
        }
    }
    const int suppress = static_cast<int>(std::lround(p_.suppress_deg / p_.theta_step_deg));
    for (int l = 0; l < p_.max_lines; ++l) {
        int best = 0;
        std::size_t best_i = 0;
        for (std::size_t i = 0; i < acc_.size(); ++i) {
            if (acc_[i] > best) {
                best = acc_[i];
                best_i = i;
            }
        }
        if (best < p_.min_votes) {
            break;
        }
        const int t = static_cast<int>(best_i / static_cast<std::size_t>(n_rho_));
        const int rb = static_cast<int>(best_i % static_cast<std::size_t>(n_rho_));
        FloorLine line;
        line.theta_rad = (t + 0.5) * kPi / n_theta_;
        line.rho_px = rb - rho_offset_;
        line.votes = best;
        // Top-view normal (cos, sin) over (col, row) is (-sin, -cos) over (x, y) of the vehicle; the line
        // runs at -theta there.
        double dir = -line.theta_rad;
        while (dir < 0.0) {
            dir += kPi;
        }
        line.direction_vehicle_rad = dir;
        lines_.push_back(line);
        // Suppress the orientations near this line (all rho): parallel edges of one painted strip, and
        // parallel lines, say the same about the heading.
        for (int k = -suppress; k <= suppress; ++k) {
            const int tt = ((t + k) % n_theta_ + n_theta_) % n_theta_;
            std::fill_n(acc_.begin() + static_cast<std::ptrdiff_t>(tt) * n_rho_, n_rho_, 0);
        }
    }
    res.lines = lines_;
    if (!lines_.empty()) {
        res.found = true;
        // World direction yaw + dir must be a multiple of pi/2, so yaw = -dir (mod pi/2).
        res.yaw_mod_quarter_rad = wrap_half_pi(-lines_.front().direction_vehicle_rad);
    }
    return res;
}

double yaw_from_lines(double yaw_mod_quarter_rad, double predicted_yaw_rad)
{
    const double q = 0.5 * kPi;
    const double k = std::round((predicted_yaw_rad - yaw_mod_quarter_rad) / q);
    return wrap_angle_rad(yaw_mod_quarter_rad + k * q);
}

} // namespace ocellus::agv
