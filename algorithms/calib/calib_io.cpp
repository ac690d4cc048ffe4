#include "calib/calib_io.h"

#include "core/yaml_subset.h"

#include <opencv2/core.hpp>

#include <cmath>
#include <cstdio>
#include <fstream>
#include <sstream>

namespace ocellus::calib {

namespace {

constexpr int kDistortionTerms = 5; // k1 k2 p1 p2 k3
constexpr double kUnitQuaternionTolerance = 1e-3;

std::vector<double> padded(const std::vector<double>& d)
{
    std::vector<double> out = d;
    out.resize(std::max<std::size_t>(out.size(), kDistortionTerms), 0.0);
    return out;
}

} // namespace

bool CameraCalibration::valid(std::string* why) const
{
    const cv::Matx33d& K = camera_matrix;
    if (!(K(0, 0) > 0) || !(K(1, 1) > 0) || K(2, 2) != 1 || K(1, 0) != 0 || K(2, 0) != 0 || K(2, 1) != 0) {
        *why = "camera_matrix must be upper triangular with positive focal lengths and K(2,2) = 1";
        return false;
    }
    for (const double v : distortion) {
        if (!std::isfinite(v)) {
            *why = "distortion_coefficients must be finite";
            return false;
        }
    }
    if (image_width < 0 || image_height < 0) {
        *why = "image size must not be negative";
        return false;
    }
    return true;
}

CameraCalibration to_calibration(const Intrinsics& in, int image_width, int image_height, double rms_px)
{
    CameraCalibration c;
    c.image_width = image_width;
    c.image_height = image_height;
    c.camera_matrix = in.K();
    c.distortion = {in.k1, 0, 0, 0, 0};
    c.rms_px = rms_px;
    return c;
}

Intrinsics to_intrinsics(const CameraCalibration& c)
{
    return {c.camera_matrix(0, 0), c.camera_matrix(1, 1), c.camera_matrix(0, 2), c.camera_matrix(1, 2),
        c.distortion.empty() ? 0.0 : c.distortion[0]};
}

bool write_calibration_yaml(const std::string& path, const CameraCalibration& c, std::string* why)
{
    if (!c.valid(why)) {
        return false;
    }
    try {
        cv::FileStorage fs(path, cv::FileStorage::WRITE | cv::FileStorage::FORMAT_YAML);
        if (!fs.isOpened()) {
            *why = path + ": cannot open for writing";
            return false;
        }
        write_camera_keys(fs, c);
        fs.release();
    } catch (const cv::Exception& e) {
        *why = path + ": " + e.what();
        return false;
    }
    return true;
}

bool read_calibration_yaml(const std::string& path, CameraCalibration* c, std::string* why)
{
    try {
        cv::FileStorage fs;
        if (!yaml::open_file_storage(path, &fs, why)) {
            return false;
        }
        if (!read_camera_keys(fs, path, c, why)) {
            return false;
        }
    } catch (const std::exception& e) { // cv::Exception, or what OpenCV let through from its parser
        *why = path + ": " + e.what();
        return false;
    }
    return true;
}

void write_camera_keys(cv::FileStorage& fs, const CameraCalibration& c)
{
    fs << "image_width" << c.image_width << "image_height" << c.image_height;
    fs << "camera_matrix" << cv::Mat(c.camera_matrix);
    fs << "distortion_coefficients" << cv::Mat(padded(c.distortion), true).reshape(1, 1);
    fs << "avg_reprojection_error" << c.rms_px;
}

bool read_camera_keys(const cv::FileStorage& fs, const std::string& path, CameraCalibration* c, std::string* why)
{
    cv::Mat K;
    cv::Mat D;
    fs["camera_matrix"] >> K;
    fs["distortion_coefficients"] >> D;
    if (K.rows != 3 || K.cols != 3) {
        *why = path + ": camera_matrix missing or not 3x3";
        return false;
    }
    K.convertTo(K, CV_64F);
    c->camera_matrix = cv::Matx33d(K);
    c->distortion.clear();
    if (!D.empty()) {
        D.convertTo(D, CV_64F);
        D = D.reshape(1, 1);
        c->distortion.assign(D.ptr<double>(), D.ptr<double>() + D.cols);
    }
    c->image_width = fs["image_width"].empty() ? 0 : static_cast<int>(fs["image_width"]);
    c->image_height = fs["image_height"].empty() ? 0 : static_cast<int>(fs["image_height"]);
    c->rms_px = fs["avg_reprojection_error"].empty() ? 0.0 : static_cast<double>(fs["avg_reprojection_error"]);
    if (!c->valid(why)) {
        *why = path + ": " + *why;
        return false;
    }
    return true;
}

bool write_ros_camera_info(
    const std::string& path, const CameraCalibration& c, const std::string& camera_name, std::string* why)
{
    if (!c.valid(why)) {
        return false;
    }
    const cv::Matx33d& K = c.camera_matrix;
    const std::vector<double> d = padded(c.distortion);
    std::ofstream f(path);
    if (!f) {
        *why = path + ": cannot open for writing";
        return false;
    }
    char buf[512];
    f << "image_width: " << c.image_width << "\nimage_height: " << c.image_height << "\ncamera_name: " << camera_name
      << "\n";
    std::snprintf(buf, sizeof buf,
        "camera_matrix:\n  rows: 3\n  cols: 3\n  data: [%.10g, %.10g, %.10g, %.10g, %.10g, %.10g, %.10g, %.10g, %.10g]\n",
        K(0, 0), K(0, 1), K(0, 2), K(1, 0), K(1, 1), K(1, 2), K(2, 0), K(2, 1), K(2, 2));
    f << buf << "distortion_model: plumb_bob\n";
    std::snprintf(buf, sizeof buf, "distortion_coefficients:\n  rows: 1\n  cols: 5\n  data: [%.10g, %.10g, %.10g, %.10g, %.10g]\n",
        d[0], d[1], d[2], d[3], d[4]);
    f << buf << "rectification_matrix:\n  rows: 3\n  cols: 3\n  data: [1, 0, 0, 0, 1, 0, 0, 0, 1]\n";
    std::snprintf(buf, sizeof buf,
        "projection_matrix:\n  rows: 3\n  cols: 4\n  data: [%.10g, %.10g, %.10g, 0, %.10g, %.10g, %.10g, 0, 0, 0, 1, 0]\n",
        K(0, 0), K(0, 1), K(0, 2), K(1, 0), K(1, 1), K(1, 2));
    f << buf;
    f.flush();
    if (!f) {
        *why = path + ": write failed";
        return false;
    }
    return true;
}

bool read_rotations(const std::string& path, std::vector<RotationEntry>* out, std::string* why)
{
    std::ifstream f(path);
    if (!f) {
        *why = path + ": cannot open";
        return false;
    }
    out->clear();
    std::string line;
    int n = 0;
    while (std::getline(f, line)) {
        ++n;
        const std::size_t hash = line.find('#');
        if (hash != std::string::npos) {
            line.resize(hash);
        }
        std::istringstream in(line);
        RotationEntry e;
        if (!(in >> e.filename)) {
            continue; // blank
        }
        double w = 0;
        double x = 0;
        double y = 0;
        double z = 0;
        std::string extra;
        if (!(in >> w >> x >> y >> z) || (in >> extra)) {
            *why = path + ":" + std::to_string(n) + ": expected `filename qw qx qy qz`";
            return false;
        }
        e.q_world_from_camera = Eigen::Quaterniond(w, x, y, z);
        const double norm = e.q_world_from_camera.norm();
        if (!std::isfinite(norm) || std::abs(norm - 1) > kUnitQuaternionTolerance) {
            *why = path + ":" + std::to_string(n) + ": quaternion is not of unit length (" + std::to_string(norm) + ")";
            return false;
        }
        e.q_world_from_camera.normalize();
        out->push_back(e);
    }
    if (out->empty()) {
        *why = path + ": no rotations";
        return false;
    }
    return true;
}

bool write_rotations(const std::string& path, const std::vector<RotationEntry>& entries, std::string* why)
{
    std::ofstream f(path);
    if (!f) {
        *why = path + ": cannot open for writing";
        return false;
    }
    f << "# filename qw qx qy qz (camera orientation in a fixed frame)\n";
    char buf[256];
    for (const RotationEntry& e : entries) {
        const Eigen::Quaterniond& q = e.q_world_from_camera;
        std::snprintf(buf, sizeof buf, " %.12f %.12f %.12f %.12f\n", q.w(), q.x(), q.y(), q.z());
        f << e.filename << buf;
    }
    f.flush();
    if (!f) {
        *why = path + ": write failed";
        return false;
    }
    return true;
}

} // namespace ocellus::calib
