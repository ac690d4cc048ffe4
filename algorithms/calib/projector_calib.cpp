#include "calib/projector_calib.h"

#include "core/yaml_subset.h"

#include <opencv2/calib3d.hpp>
#include <opencv2/core.hpp>
#include <opencv2/imgproc.hpp>
#include <opencv2/structured_light/graycodepattern.hpp>

#include <algorithm>
#include <cmath>

namespace ocellus::calib {

namespace {

constexpr int kDistortionTerms = 5; // k1 k2 p1 p2 k3
constexpr int kMaxProjectorSide = 8192; // as sar.projector_calibration accepts
constexpr int kMaxThreshold = 255;
constexpr double kRigidTolerance = 1e-3; // |R^T R - I| and |det R - 1|: hand-written files have a few digits

cv::Ptr<cv::structured_light::GrayCodePattern> gray_code(cv::Size projector)
{
    cv::structured_light::GrayCodePattern::Params p;
    p.width = projector.width;
    p.height = projector.height;
    return cv::structured_light::GrayCodePattern::create(p);
}

bool projector_size_valid(cv::Size s, std::string* why)
{
    if (s.width < 2 || s.height < 2 || s.width > kMaxProjectorSide || s.height > kMaxProjectorSide) {
        *why = "projector size " + std::to_string(s.width) + "x" + std::to_string(s.height) + " outside 2.." +
            std::to_string(kMaxProjectorSide);
        return false;
    }
    return true;
}

std::vector<cv::Point3f> board_points(const ChessboardParams& b)
{
    std::vector<cv::Point3f> out;
    for (int r = 0; r < b.inner_corners.height; ++r) {
        for (int c = 0; c < b.inner_corners.width; ++c) {
            out.emplace_back(static_cast<float>(c * b.square_size_m), static_cast<float>(r * b.square_size_m), 0.0f);
        }
    }
    return out;
}

std::vector<double> row_of(const cv::Mat& m)
{
    cv::Mat d;
    m.convertTo(d, CV_64F);
    d = d.reshape(1, 1);
    std::vector<double> out(d.ptr<double>(), d.ptr<double>() + d.cols);
    out.resize(std::max<std::size_t>(out.size(), kDistortionTerms), 0.0);
    return out;
}

bool intrinsics_valid(const cv::Matx33d& K, const std::vector<double>& distortion, const char* name, std::string* why)
{
    if (!(K(0, 0) > 0) || !(K(1, 1) > 0) || K(2, 2) != 1 || K(1, 0) != 0 || K(2, 0) != 0 || K(2, 1) != 0) {
        *why = std::string(name) + " needs positive focal lengths, no skew and a last row 0 0 1";
        return false;
    }
    if (!std::all_of(distortion.begin(), distortion.end(), [](double v) { return std::isfinite(v); })) {
        *why = std::string(name) + ": distortion must be finite";
        return false;
    }
    return true;
}

} // namespace

int projector_pattern_count(cv::Size projector)
{
    return kFirstGrayPattern + static_cast<int>(gray_code(projector)->getNumberOfPatternImages());
}

bool make_projector_patterns(cv::Size projector, std::vector<cv::Mat>* patterns, std::string* why)
{
    if (!projector_size_valid(projector, why)) {
        return false;
    }
    const cv::Ptr<cv::structured_light::GrayCodePattern> g = gray_code(projector);
    std::vector<cv::Mat> gray;
    if (!g->generate(gray)) {
        *why = "GrayCodePattern::generate failed";
        return false;
    }
    cv::Mat black;
    cv::Mat white;
    g->getImagesForShadowMasks(black, white);
    patterns->clear();
    patterns->push_back(white);
    patterns->push_back(black);
    patterns->insert(patterns->end(), gray.begin(), gray.end());
    return true;
}

bool ProjectorCalibParams::valid(std::string* why) const
{
    if (!projector_size_valid(projector_size, why) || !board.valid(why)) {
        return false;
    }
    if (white_threshold < 0 || white_threshold > kMaxThreshold || black_threshold < 0 ||
        black_threshold > kMaxThreshold) {
        *why = "white_threshold and black_threshold must be grey levels 0..255";
        return false;
    }
    if (homography_half_window_px < 1 || min_window_pixels < 4 || !(homography_ransac_px >= 0)) {
        *why = "the local homography wants homography_half_window_px >= 1, min_window_pixels >= 4 and "
               "homography_ransac_px >= 0";
        return false;
    }
    if (!(min_corner_fraction > 0 && min_corner_fraction <= 1) || min_poses < 3) {
        *why = "min_corner_fraction must be in (0, 1] and min_poses at least 3";
        return false;
    }
    return true;
}

bool decode_gray_code(
    const std::vector<cv::Mat>& images, const ProjectorCalibParams& params, DecodedPose* out, std::string* why)
{
    if (!params.valid(why)) {
        return false;
    }
    const int expected = projector_pattern_count(params.projector_size);
    if (static_cast<int>(images.size()) != expected) {
        *why = "a " + std::to_string(params.projector_size.width) + "x" + std::to_string(params.projector_size.height) +
            " projector needs " + std::to_string(expected) + " images (white, black, Gray code), got " +
            std::to_string(images.size());
        return false;
    }
    const cv::Size size = images[0].size();
    for (std::size_t i = 0; i < images.size(); ++i) {
        if (images[i].type() != CV_8UC1) {
            *why = "image " + std::to_string(i) + " is not 8-bit grey";
            return false;
        }
        if (images[i].size() != size) {
            *why = "image " + std::to_string(i) + " is " + std::to_string(images[i].cols) + "x" +
                std::to_string(images[i].rows) + ", image 0 is " + std::to_string(size.width) + "x" +
                std::to_string(size.height);
            return false;
        }
    }
    const cv::Ptr<cv::structured_light::GrayCodePattern> g = gray_code(params.projector_size);
    g->setWhiteThreshold(static_cast<std::size_t>(params.white_threshold));
    g->setBlackThreshold(static_cast<std::size_t>(params.black_threshold));
    const std::vector<cv::Mat> gray(images.begin() + kFirstGrayPattern, images.end());
    const cv::Mat& white = images[kWhitePattern];
    const cv::Mat& black = images[kBlackPattern];
    out->proj_px.create(size, CV_32SC2);
    out->proj_px.setTo(cv::Scalar(-1, -1));
    out->decoded = 0;
    for (int y = 0; y < size.height; ++y) {
        const uint8_t* w = white.ptr<uint8_t>(y);
        const uint8_t* b = black.ptr<uint8_t>(y);
        auto* p = out->proj_px.ptr<cv::Vec2i>(y);
        for (int x = 0; x < size.width; ++x) {
            if (static_cast<int>(w[x]) - static_cast<int>(b[x]) <= params.black_threshold) {
                continue; // in shadow: the projector does not reach this pixel
            }
            cv::Point q;
            if (g->getProjPixel(gray, x, y, q)) {
                continue; // getProjPixel returns true on error (a bit below white_threshold, out of range)
            }
            p[x] = cv::Vec2i(q.x, q.y);
            ++out->decoded;
        }
    }
    return true;
}

bool local_homography_point(const DecodedPose& decoded, cv::Point2f camera_px, const ProjectorCalibParams& params,
    cv::Point2f* projector_px, int* window_pixels)
{
    const int h = params.homography_half_window_px;
    const int cx = static_cast<int>(std::lround(camera_px.x));
    const int cy = static_cast<int>(std::lround(camera_px.y));
    std::vector<cv::Point2f> cam;
    std::vector<cv::Point2f> proj;
    for (int y = std::max(0, cy - h); y <= std::min(decoded.proj_px.rows - 1, cy + h); ++y) {
        const auto* p = decoded.proj_px.ptr<cv::Vec2i>(y);
        for (int x = std::max(0, cx - h); x <= std::min(decoded.proj_px.cols - 1, cx + h); ++x) {
            if (p[x][0] >= 0) {
                cam.emplace_back(static_cast<float>(x), static_cast<float>(y));
                proj.emplace_back(static_cast<float>(p[x][0]), static_cast<float>(p[x][1]));
            }
        }
    }
    *window_pixels = static_cast<int>(cam.size());
    if (*window_pixels < params.min_window_pixels) {
        return false;
    }
    const cv::Mat H = params.homography_ransac_px > 0
        ? cv::findHomography(cam, proj, cv::RANSAC, params.homography_ransac_px)
        : cv::findHomography(cam, proj, 0);
    if (H.empty()) {
        return false;
    }
    std::vector<cv::Point2f> in {camera_px};
    std::vector<cv::Point2f> mapped;
    cv::perspectiveTransform(in, mapped, H);
    *projector_px = mapped[0];
    return std::isfinite(projector_px->x) && std::isfinite(projector_px->y);
}

bool find_pose_corners(const std::string& name, const std::vector<cv::Mat>& images,
    const ProjectorCalibParams& params, PoseCorners* out, std::string* why)
{
    DecodedPose decoded;
    if (!decode_gray_code(images, params, &decoded, why)) {
        *why = name + ": " + *why;
        return false;
    }
    out->name = name;
    out->image_size = images[kWhitePattern].size();
    out->decoded_pixels = decoded.decoded;
    if (!find_chessboard(images[kWhitePattern], params.board, &out->camera_all)) {
        *why = name + ": the chessboard (" + std::to_string(params.board.inner_corners.width) + "x" +
            std::to_string(params.board.inner_corners.height) + " inner corners) was not found in the white image";
        return false;
    }
    out->kept.clear();
    out->camera_px.clear();
    out->projector_px.clear();
    for (std::size_t i = 0; i < out->camera_all.size(); ++i) {
        cv::Point2f p;
        int pixels = 0;
        if (local_homography_point(decoded, out->camera_all[i], params, &p, &pixels)) {
            out->kept.push_back(static_cast<int>(i));
            out->camera_px.push_back(out->camera_all[i]);
            out->projector_px.push_back(p);
        }
    }
    const auto needed =
        static_cast<std::size_t>(std::ceil(params.min_corner_fraction * static_cast<double>(out->camera_all.size())));
    if (out->kept.size() < needed) {
        *why = name + ": " + std::to_string(out->kept.size()) + " of " + std::to_string(out->camera_all.size()) +
            " corners have projector coordinates (" + std::to_string(needed) + " needed; " +
            std::to_string(decoded.decoded) + " pixels decoded): is the board lit by every pattern?";
        return false;
    }
    return true;
}

bool ProjectorCalibration::valid(std::string* why) const
{
    if ((camera_present && !camera.valid(why)) || !projector_size_valid({projector_width, projector_height}, why) ||
        !intrinsics_valid(projector_matrix, projector_distortion, "projector_matrix", why)) {
        return false;
    }
    const cv::Matx44d& X = T_proj_from_cam;
    const cv::Matx33d R = X.get_minor<3, 3>(0, 0);
    if (!(cv::norm(R.t() * R - cv::Matx33d::eye(), cv::NORM_INF) < kRigidTolerance) ||
        !(std::abs(cv::determinant(R) - 1) < kRigidTolerance) || X(3, 0) != 0 || X(3, 1) != 0 || X(3, 2) != 0 ||
        X(3, 3) != 1 || !std::isfinite(X(0, 3) + X(1, 3) + X(2, 3))) {
        *why = "T_proj_from_cam is not a rigid transform (rotation, translation, last row 0 0 0 1)";
        return false;
    }
    return true;
}

bool calibrate_projector(const std::vector<PoseCorners>& poses, const ProjectorCalibParams& params,
    const CameraCalibration* known_camera, ProjectorCalibration* out, std::string* why)
{
    if (!params.valid(why)) {
        return false;
    }
    if (static_cast<int>(poses.size()) < params.min_poses) {
        *why = std::to_string(poses.size()) + " poses, the calibration needs at least " +
            std::to_string(params.min_poses) + " (the board at different angles)";
        return false;
    }
    const std::vector<cv::Point3f> board = board_points(params.board);
    const cv::Size camera_size = poses[0].image_size;
    std::vector<std::vector<cv::Point3f>> object_all;
    std::vector<std::vector<cv::Point3f>> object_kept;
    std::vector<std::vector<cv::Point2f>> camera_all;
    std::vector<std::vector<cv::Point2f>> camera_kept;
    std::vector<std::vector<cv::Point2f>> projector_kept;
    out->poses.clear();
    out->corners_per_pose.clear();
    for (const PoseCorners& p : poses) {
        if (p.image_size != camera_size) {
            *why = p.name + ": the images are " + std::to_string(p.image_size.width) + "x" +
                std::to_string(p.image_size.height) + ", those of " + poses[0].name + " " +
                std::to_string(camera_size.width) + "x" + std::to_string(camera_size.height);
            return false;
        }
        if (p.camera_all.size() != board.size() || p.kept.size() != p.projector_px.size() ||
            p.kept.size() != p.camera_px.size()) {
            *why = p.name + ": corner lists do not match the " + std::to_string(board.size()) + "-corner board";
            return false;
        }
        std::vector<cv::Point3f> kept;
        for (const int i : p.kept) {
            if (i < 0 || i >= static_cast<int>(board.size())) {
                *why = p.name + ": corner index " + std::to_string(i) + " is not on the board";
                return false;
            }
            kept.push_back(board[static_cast<std::size_t>(i)]);
        }
        object_all.push_back(board);
        camera_all.push_back(p.camera_all);
        object_kept.push_back(kept);
        camera_kept.push_back(p.camera_px);
        projector_kept.push_back(p.projector_px);
        out->poses.push_back(p.name);
        out->corners_per_pose.push_back(static_cast<int>(p.kept.size()));
    }

    cv::Mat K_cam;
    cv::Mat D_cam;
    cv::Mat K_proj;
    cv::Mat D_proj;
    std::vector<cv::Mat> rvecs;
    std::vector<cv::Mat> tvecs;
    const cv::Size projector_size = params.projector_size;
    try {
        out->camera_given = known_camera != nullptr;
        if (known_camera) {
            if (!known_camera->valid(why)) {
                *why = "camera calibration: " + *why;
                return false;
            }
            if (known_camera->image_width != 0 &&
                (known_camera->image_width != camera_size.width || known_camera->image_height != camera_size.height)) {
                *why = "the camera calibration is for " + std::to_string(known_camera->image_width) + "x" +
                    std::to_string(known_camera->image_height) + " images, the captures are " +
                    std::to_string(camera_size.width) + "x" + std::to_string(camera_size.height);
                return false;
            }
            out->camera = *known_camera;
            out->camera.distortion = row_of(cv::Mat(known_camera->distortion, true));
            K_cam = cv::Mat(cv::Matx33d(known_camera->camera_matrix), true);
            D_cam = cv::Mat(out->camera.distortion, true).reshape(1, 1);
        } else {
            out->camera.rms_px =
                cv::calibrateCamera(object_all, camera_all, camera_size, K_cam, D_cam, rvecs, tvecs, params.camera_flags);
            out->camera.camera_matrix = cv::Matx33d(K_cam);
            out->camera.distortion = row_of(D_cam);
        }
        out->camera.image_width = camera_size.width;
        out->camera.image_height = camera_size.height;

        out->projector_rms_px = cv::calibrateCamera(
            object_kept, projector_kept, projector_size, K_proj, D_proj, rvecs, tvecs, params.projector_flags);
        out->projector_matrix = cv::Matx33d(K_proj);
        out->projector_distortion = row_of(D_proj);

        cv::Mat R;
        cv::Mat T;
        cv::Mat E;
        cv::Mat F;
        out->stereo_rms_px = cv::stereoCalibrate(object_kept, camera_kept, projector_kept, K_cam, D_cam, K_proj, D_proj,
            camera_size, R, T, E, F, cv::CALIB_FIX_INTRINSIC);
        R.convertTo(R, CV_64F);
        T.convertTo(T, CV_64F);
        out->T_proj_from_cam = cv::Matx44d::eye();
        for (int r = 0; r < 3; ++r) {
            for (int c = 0; c < 3; ++c) {
                out->T_proj_from_cam(r, c) = R.at<double>(r, c);
            }
            out->T_proj_from_cam(r, 3) = T.at<double>(r);
        }
    } catch (const cv::Exception& e) {
        *why = std::string("OpenCV calibration failed: ") + e.what();
        return false;
    }
    out->projector_width = projector_size.width;
    out->projector_height = projector_size.height;
    return out->valid(why);
}

bool write_projector_calibration_yaml(const std::string& path, const ProjectorCalibration& c, std::string* why)
{
    if (!c.valid(why)) {
        *why = path + ": " + *why;
        return false;
    }
    try {
        cv::FileStorage fs(path, cv::FileStorage::WRITE | cv::FileStorage::FORMAT_YAML);
        if (!fs.isOpened()) {
            *why = path + ": cannot open for writing";
            return false;
        }
        if (c.camera_present) {
            write_camera_keys(fs, c.camera);
        }
        fs << "projector_width" << c.projector_width << "projector_height" << c.projector_height;
        fs << "projector_matrix" << cv::Mat(c.projector_matrix);
        fs << "projector_distortion" << cv::Mat(row_of(cv::Mat(c.projector_distortion, true)), true).reshape(1, 1);
        fs << "T_proj_from_cam" << cv::Mat(c.T_proj_from_cam);
        fs << "projector_rms_px" << c.projector_rms_px << "stereo_rms_px" << c.stereo_rms_px;
        fs << "camera_given" << static_cast<int>(c.camera_given);
        fs << "poses" << "[:";
        for (const std::string& p : c.poses) {
            fs << p;
        }
        fs << "]";
        fs << "corners_per_pose" << "[:";
        for (const int n : c.corners_per_pose) {
            fs << n;
        }
        fs << "]";
        fs.release();
    } catch (const cv::Exception& e) {
        *why = path + ": " + e.what();
        return false;
    }
    return true;
}

bool read_projector_calibration_yaml(const std::string& path, ProjectorCalibration* c, std::string* why)
{
    try {
        cv::FileStorage fs;
        if (!yaml::open_file_storage(path, &fs, why)) {
            return false;
        }
        c->camera_present = !fs["camera_matrix"].empty();
        if (c->camera_present && !read_camera_keys(fs, path, &c->camera, why)) {
            return false;
        }
        const cv::FileNode w = fs["projector_width"];
        const cv::FileNode h = fs["projector_height"];
        if (!w.isInt() || !h.isInt()) {
            *why = path + ": projector_width and projector_height must be integers";
            return false;
        }
        c->projector_width = static_cast<int>(w);
        c->projector_height = static_cast<int>(h);
        cv::Mat K;
        cv::Mat D;
        cv::Mat T;
        fs["projector_matrix"] >> K;
        fs["projector_distortion"] >> D;
        fs["T_proj_from_cam"] >> T;
        if (K.rows != 3 || K.cols != 3) {
            *why = path + ": projector_matrix missing or not 3x3";
            return false;
        }
        if (T.rows != 4 || T.cols != 4) {
            *why = path + ": T_proj_from_cam missing or not 4x4";
            return false;
        }
        K.convertTo(K, CV_64F);
        T.convertTo(T, CV_64F);
        c->projector_matrix = cv::Matx33d(K);
        c->T_proj_from_cam = cv::Matx44d(T);
        c->projector_distortion = D.empty() ? std::vector<double>(kDistortionTerms, 0.0) : row_of(D);
        c->projector_rms_px = fs["projector_rms_px"].empty() ? 0.0 : static_cast<double>(fs["projector_rms_px"]);
        c->stereo_rms_px = fs["stereo_rms_px"].empty() ? 0.0 : static_cast<double>(fs["stereo_rms_px"]);
        c->camera_given = !fs["camera_given"].empty() && static_cast<int>(fs["camera_given"]) != 0;
        c->poses.clear();
        c->corners_per_pose.clear();
        for (const cv::FileNode& n : fs["poses"]) {
            c->poses.push_back(static_cast<std::string>(n));
        }
        for (const cv::FileNode& n : fs["corners_per_pose"]) {
            c->corners_per_pose.push_back(static_cast<int>(n));
        }
    } catch (const std::exception& e) { // cv::Exception, or what OpenCV let through from its parser
        *why = path + ": " + e.what();
        return false;
    }
    if (!c->valid(why)) {
        *why = path + ": " + *why;
        return false;
    }
    return true;
}

} // namespace ocellus::calib
