#include "panorama_scene.h"

#include <opencv2/core.hpp>
#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>

#include <cmath>
#include <filesystem>
#include <numbers>

namespace ocellus::sar::synth {

namespace {

constexpr const char* kImages[] = {"building.jpg", "graf1.png", "starry_night.jpg"};

} // namespace

bool have_pan_images()
{
    for (const char* name : kImages) {
        if (!std::filesystem::exists(PanSpec{}.data_dir + "/" + name)) {
            return false;
        }
    }
    return true;
}

bool PanRenderer::configure(const PanSpec& spec, std::string* why)
{
    if (spec.width < 32 || spec.height < 32 || spec.frames < 2 || !(spec.wall_height_px >= 64) ||
        !(spec.view_fraction > 0 && spec.view_fraction <= 1) || !(spec.noise_sigma >= 0)) {
        *why = "pan spec: size >= 32x32, frames >= 2, wall height >= 64, view fraction in (0, 1]";
        return false;
    }
    spec_ = spec;
    std::vector<cv::Mat> parts;
    for (const char* name : kImages) {
        const std::string path = spec.data_dir + "/" + name;
        cv::Mat im = cv::imread(path, cv::IMREAD_COLOR);
        if (im.empty()) {
            *why = path + ": cannot read (install opencv-doc)";
            return false;
        }
        const double s = spec.wall_height_px / im.rows;
        cv::resize(im, im, cv::Size(static_cast<int>(std::lround(im.cols * s)), static_cast<int>(spec.wall_height_px)), 0,
            0, cv::INTER_AREA);
        parts.push_back(im);
    }
    cv::hconcat(parts, wall_);
    return true;
}

cv::Matx33d PanRenderer::H_cam_from_wall(int i) const
{
    const PanSpec& s = spec_;
    const double u = static_cast<double>(i) / (s.frames - 1); // 0..1 along the pan
    const double view_h = s.view_fraction * wall_.rows;
    const double scale = s.height / view_h * (1.0 + s.zoom * std::sin(2 * std::numbers::pi * u));
    const double roll = s.roll_deg * std::numbers::pi / 180.0 * std::sin(3 * std::numbers::pi * u);
    // The view's centre on the wall: from a quarter frame in from the left edge to the right.
    const double x0 = 0.5 * s.width / scale + 0.02 * wall_.cols;
    const double cx = x0 + s.pan_fraction * wall_.cols * u;
    const double cy = 0.5 * wall_.rows + 0.03 * wall_.rows * std::sin(2 * std::numbers::pi * u);
    const cv::Matx33d to_centre(1, 0, -cx, 0, 1, -cy, 0, 0, 1);
    const double c = std::cos(roll) * scale;
    const double sn = std::sin(roll) * scale;
    const cv::Matx33d similarity(c, -sn, 0.5 * s.width, sn, c, 0.5 * s.height, 0, 0, 1);
    const double p = s.perspective * std::sin(2 * std::numbers::pi * u + 0.7);
    const cv::Matx33d keystone(1, 0, 0, 0, 1, 0, p, 0.5 * p, 1);
    // The projective part about the image centre, so the centre stays put.
    const cv::Matx33d about(1, 0, -0.5 * s.width, 0, 1, -0.5 * s.height, 0, 0, 1);
    return about.inv() * keystone * about * similarity * to_centre;
}

void PanRenderer::render(int i, cv::Mat& bgr)
{
    cv::warpPerspective(wall_, bgr, H_cam_from_wall(i), cv::Size(spec_.width, spec_.height), cv::INTER_LINEAR,
        cv::BORDER_REFLECT_101);
    const double g = i < static_cast<int>(spec_.gain.size()) ? spec_.gain[static_cast<std::size_t>(i)] : 1.0;
    if (g != 1.0) {
        bgr.convertTo(bgr, CV_8UC3, g);
    }
    if (spec_.noise_sigma > 0) {
        cv::RNG rng(spec_.seed * 7919 + static_cast<uint64_t>(i));
        noise_.create(bgr.size(), CV_16SC3);
        rng.fill(noise_, cv::RNG::NORMAL, 0, spec_.noise_sigma);
        cv::Mat sum;
        bgr.convertTo(sum, CV_16SC3);
        sum += noise_;
        sum.convertTo(bgr, CV_8UC3);
    }
}

} // namespace ocellus::sar::synth
