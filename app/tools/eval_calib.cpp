// ocellus-eval calib-rotation / calib-chessboard: the head's camera calibration against ground truth
// and against OpenCV.
//
//   ocellus-eval calib-rotation --images DIR [--rotations FILE] [--K-true FILE] --json FILE
//       KLT tracks over the images of DIR (in the order of --rotations, else sorted by name), then
//       methods `ocellus` (calib/rotation_calib.h: eq. (8) by LM; with --rotations the rotations are
//       the given ones, without them they are estimated), `ocellus_unknown_rotations` (with --rotations
//       only: the same tracks with the rotations estimated) and `cv_calibrate_rotating_camera` (OpenCV
//       stitching's cv::detail::calibrateRotatingCamera on homographies of the same tracks; no
//       distortion model, k1 = 0). Keys: fx, fy, cx, cy, k1, rms_px (eq. (8) residual with the method's
//       K and the rotations it is evaluated with), ms (calibration alone; tracking is klt_ms at the
//       top); with --K-true fx_err_pct, fy_err_pct, cx_err_px, cy_err_px, k1_err; for ocellus also the
//       parallax check (parallax_flag, parallax_z, parallax_rms_px).
//
//   ocellus-eval calib-rotation --synth [--write DIR] --json FILE
//       the same on generated rotation sets (tests/calib/rotation_set.h): pure rotation (keys as above)
//       and centres of projection 5 mm and 20 mm ahead of the rotation axis (keys <method>@offset5mm,
//       <method>@offset20mm). --write DIR also writes the pure-rotation set there (view_NN.png,
//       rotations.txt, K_true.yml) for the --images form.
//
//   ocellus-eval calib-chessboard --images 'DIR/left*.jpg' [--board 9x6] --json FILE
//       `ocellus` (calib/chessboard.h) and `cv_calibrate_camera` (findChessboardCorners with default
//       flags, cornerSubPix 11x11, calibrateCamera) on the same views: fx, fy, cx, cy, k1, rms_px, views,
//       ms.

#include "../../tests/calib/rotation_set.h"
#include "calib/calib_io.h"
#include "calib/chessboard.h"
#include "calib/klt_tracks.h"
#include "calib/rotation_calib.h"
#include "tools/json_out.h"

#include <opencv2/calib3d.hpp>
#include <opencv2/core.hpp>
#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>
#include <opencv2/stitching/detail/autocalib.hpp>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <string>
#include <vector>

namespace ocellus {

namespace {

constexpr int kExitUsage = 2;

double now_ms()
{
    return std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now().time_since_epoch()).count();
}

struct Truth {
    bool have = false;
    calib::Intrinsics K;
};

nlohmann::json intrinsics_json(const calib::Intrinsics& k, const Truth& truth)
{
    nlohmann::json j = {{"fx", k.fx_px}, {"fy", k.fy_px}, {"cx", k.cx_px}, {"cy", k.cy_px}, {"k1", k.k1}};
    if (truth.have) {
        j["fx_err_pct"] = 100.0 * std::abs(k.fx_px - truth.K.fx_px) / truth.K.fx_px;
        j["fy_err_pct"] = 100.0 * std::abs(k.fy_px - truth.K.fy_px) / truth.K.fy_px;
        j["cx_err_px"] = std::abs(k.cx_px - truth.K.cx_px);
        j["cy_err_px"] = std::abs(k.cy_px - truth.K.cy_px);
        j["k1_err"] = std::abs(k.k1 - truth.K.k1);
    }
    return j;
}

double rms_of(const calib::RotationSet& set, const calib::Intrinsics& k, const std::vector<Eigen::Quaterniond>& q)
{
    const std::vector<cv::Point2d> r = calib::rotation_residuals(set, k, q);
    double s = 0;
    for (const cv::Point2d& e : r) {
        s += e.dot(e);
    }
    return r.empty() ? 0.0 : std::sqrt(s / static_cast<double>(r.size()));
}

void print_row(const std::string& key, const nlohmann::json& m)
{
    std::fprintf(stderr, "%-40s fx %8.2f fy %8.2f cx %7.2f cy %7.2f k1 %8.4f rms %6.3f px", key.c_str(),
        m["fx"].get<double>(), m["fy"].get<double>(), m["cx"].get<double>(), m["cy"].get<double>(),
        m["k1"].get<double>(), m["rms_px"].get<double>());
    if (m.contains("fx_err_pct")) {
        std::fprintf(stderr, "  err fx %.3f %% fy %.3f %% cx %.2f cy %.2f px", m["fx_err_pct"].get<double>(),
            m["fy_err_pct"].get<double>(), m["cx_err_px"].get<double>(), m["cy_err_px"].get<double>());
    }
    if (m.contains("parallax_flag")) {
        std::fprintf(stderr, "  parallax %s (z %.1f, %.3f px)", m["parallax_flag"].get<bool>() ? "FLAGGED" : "ok",
            m["parallax_z"].get<double>(), m["parallax_rms_px"].get<double>());
    }
    std::fputc('\n', stderr);
}

// All methods on one rotation set; results into doc["methods"] with `suffix` appended to the keys.
bool run_methods(const calib::RotationSet& set, const Truth& truth, const std::string& suffix, nlohmann::json* doc,
    std::string* why)
{
    const bool known = !set.q_world_from_camera.empty();
    struct Mode {
        const char* name;
        bool rotations_known;
    };
    std::vector<Mode> modes = {{"ocellus", known}};
    if (known) {
        modes.push_back({"ocellus_unknown_rotations", false});
    }
    for (const Mode& mode : modes) {
        calib::RotationCalibParams cp;
        cp.rotations_known = mode.rotations_known;
        calib::RotationSet s = set;
        if (!mode.rotations_known) {
            s.q_world_from_camera.clear();
        }
        calib::RotationCalibResult r;
        const double t0 = now_ms();
        if (!calib::calibrate_rotation(s, cp, &r, why)) {
            *why = std::string(mode.name) + ": " + *why;
            return false;
        }
        const double ms = now_ms() - t0;
        calib::ParallaxResult pr;
        if (!calib::check_parallax(s, r.K, r.q_world_from_camera, calib::ParallaxParams{}, &pr, why)) {
            *why = std::string(mode.name) + ": " + *why;
            return false;
        }
        nlohmann::json m = intrinsics_json(r.K, truth);
        m["rms_px"] = r.rms_px;
        m["ms"] = ms;
        m["observations"] = r.observations;
        m["outliers"] = r.outliers;
        m["iterations"] = r.iterations;
        m["initial_hartley"] = intrinsics_json(r.initial, truth);
        m["parallax_flag"] = pr.flag;
        m["parallax_z"] = pr.z;
        m["parallax_rms_px"] = pr.parallax_rms_px;
        m["parallax_pairs"] = pr.pairs;
        m["rotations"] = mode.rotations_known ? "given" : "estimated";
        (*doc)["methods"][std::string(mode.name) + suffix] = m;
        print_row(std::string(mode.name) + suffix, m);
    }
    // OpenCV: the homographies Ocellus starts from (same tracks, same central selection, RANSAC 3 px),
    // in coordinates about the image centre as the stitching pipeline uses them, calibrateRotatingCamera.
    const double t0 = now_ms();
    const calib::RotationCalibParams defaults;
    const std::vector<calib::PairHomography> hs =
        calib::pair_homographies(set, defaults.min_pair_points, defaults.ransac_px, defaults.init_central_fraction);
    const double half_w = set.image_width / 2.0;
    const double half_h = set.image_height / 2.0;
    const cv::Matx33d T(1, 0, -half_w, 0, 1, -half_h, 0, 0, 1);
    std::vector<cv::Mat> Hs;
    Hs.reserve(hs.size());
    for (const calib::PairHomography& h : hs) {
        Hs.push_back(cv::Mat(T * h.H_j_from_i * T.inv()).clone());
    }
    cv::Mat K;
    nlohmann::json m;
    try {
        if (Hs.size() < 2 || !cv::detail::calibrateRotatingCamera(Hs, K)) {
            *why = "calibrateRotatingCamera failed";
        }
    } catch (const cv::Exception& e) {
        *why = std::string("calibrateRotatingCamera: ") + e.what();
        K.release();
    }
    const double ms = now_ms() - t0;
    if (K.rows == 3 && K.cols == 3) {
        K.convertTo(K, CV_64F);
        const calib::Intrinsics k{
            K.at<double>(0, 0), K.at<double>(1, 1), K.at<double>(0, 2) + half_w, K.at<double>(1, 2) + half_h, 0.0};
        m = intrinsics_json(k, truth);
        std::vector<Eigen::Quaterniond> q = set.q_world_from_camera;
        std::string w2;
        if (q.empty() && !calib::chain_rotations(set.images, hs, k, &q, &w2)) {
            q.assign(static_cast<std::size_t>(set.images), Eigen::Quaterniond::Identity());
        }
        m["rms_px"] = k.valid(&w2) ? rms_of(set, k, q) : -1.0;
        m["ms"] = ms;
        m["homographies"] = static_cast<int>(Hs.size());
        print_row("cv_calibrate_rotating_camera" + suffix, m);
    } else {
        m = {{"error", *why}, {"ms", ms}};
        std::fprintf(stderr, "cv_calibrate_rotating_camera%s: %s\n", suffix.c_str(), why->c_str());
    }
    (*doc)["methods"]["cv_calibrate_rotating_camera" + suffix] = m;
    why->clear();
    return true;
}

bool track_images(const std::vector<cv::Mat>& greys, calib::RotationSet* set, double* ms, std::string* why)
{
    if (greys.size() < 2) {
        *why = "need at least 2 images";
        return false;
    }
    const double t0 = now_ms();
    calib::KltTracker klt;
    if (!klt.configure(calib::KltParams{}, greys[0].cols, greys[0].rows, why)) {
        return false;
    }
    for (const cv::Mat& g : greys) {
        if (!klt.add_image(g, why)) {
            return false;
        }
    }
    set->image_width = greys[0].cols;
    set->image_height = greys[0].rows;
    set->images = static_cast<int>(greys.size());
    set->tracks = klt.tracks();
    *ms = now_ms() - t0;
    return true;
}

int calib_rotation_images(const std::string& dir, const std::string& rotations, const std::string& k_true,
    const std::string& json_path)
{
    std::string why;
    std::vector<std::string> files;
    calib::RotationSet set;
    if (!rotations.empty()) {
        std::vector<calib::RotationEntry> entries;
        if (!calib::read_rotations(rotations, &entries, &why)) {
            std::fprintf(stderr, "ocellus-eval calib-rotation: %s\n", why.c_str());
            return 1;
        }
        for (const calib::RotationEntry& e : entries) {
            files.push_back(dir + "/" + e.filename);
            set.q_world_from_camera.push_back(e.q_world_from_camera);
        }
    } else {
        std::vector<cv::String> found;
        for (const char* ext : {"/*.png", "/*.jpg", "/*.jpeg", "/*.pgm"}) {
            std::vector<cv::String> f;
            cv::glob(dir + ext, f, false);
            found.insert(found.end(), f.begin(), f.end());
        }
        std::sort(found.begin(), found.end());
        files.assign(found.begin(), found.end());
    }
    std::vector<cv::Mat> greys;
    for (const std::string& f : files) {
        cv::Mat g = cv::imread(f, cv::IMREAD_GRAYSCALE);
        if (g.empty()) {
            std::fprintf(stderr, "ocellus-eval calib-rotation: %s: cannot read image\n", f.c_str());
            return 1;
        }
        if (!greys.empty() && g.size() != greys[0].size()) {
            std::fprintf(stderr, "ocellus-eval calib-rotation: %s: size differs from the first image\n", f.c_str());
            return 1;
        }
        greys.push_back(g);
    }
    Truth truth;
    if (!k_true.empty()) {
        calib::CameraCalibration c;
        if (!calib::read_calibration_yaml(k_true, &c, &why)) {
            std::fprintf(stderr, "ocellus-eval calib-rotation: %s\n", why.c_str());
            return 1;
        }
        truth.have = true;
        truth.K = calib::to_intrinsics(c);
    }
    double klt_ms = 0;
    if (!track_images(greys, &set, &klt_ms, &why)) {
        std::fprintf(stderr, "ocellus-eval calib-rotation: %s: %s\n", dir.c_str(), why.c_str());
        return 1;
    }
    nlohmann::json doc = tool_document("calib-rotation", dir);
    doc["images"] = set.images;
    doc["tracks"] = set.tracks.size();
    doc["klt_ms"] = klt_ms;
    if (!run_methods(set, truth, "", &doc, &why)) {
        std::fprintf(stderr, "ocellus-eval calib-rotation: %s\n", why.c_str());
        return 1;
    }
    return write_tool_json(json_path, doc) ? 0 : 1;
}

int calib_rotation_synth(const std::string& write_dir, const std::string& json_path)
{
    nlohmann::json doc = tool_document("calib-rotation", "synthetic rotation sets (tests/calib/rotation_set.h)");
    struct Case {
        const char* suffix;
        double offset_m;
    };
    for (const Case c : {Case{"", 0.0}, Case{"@offset5mm", 0.005}, Case{"@offset20mm", 0.02}}) {
        calib::synth::SynthParams p;
        p.axis_offset_m = c.offset_m;
        calib::synth::SynthSet s;
        std::string why;
        const double t0 = now_ms();
        if (!calib::synth::render_rotation_set(p, &s, &why)) {
            std::fprintf(stderr, "ocellus-eval calib-rotation --synth: %s\n", why.c_str());
            return 1;
        }
        doc["sets"].push_back({{"suffix", c.suffix}, {"axis_offset_m", c.offset_m}, {"images", s.set.images},
            {"tracks", s.set.tracks.size()}, {"render_and_klt_ms", now_ms() - t0},
            {"feature_noise_px", p.feature_noise_px}});
        if (c.offset_m == 0 && !write_dir.empty() && !calib::synth::write_rotation_set(write_dir, p, s, &why)) {
            std::fprintf(stderr, "ocellus-eval calib-rotation --synth: %s\n", why.c_str());
            return 1;
        }
        Truth truth{true, p.K_true};
        if (!run_methods(s.set, truth, c.suffix, &doc, &why)) {
            std::fprintf(stderr, "ocellus-eval calib-rotation --synth: %s\n", why.c_str());
            return 1;
        }
    }
    return write_tool_json(json_path, doc) ? 0 : 1;
}

int calib_chessboard(const std::string& pattern, cv::Size board, const std::string& json_path)
{
    std::vector<cv::String> files;
    cv::glob(pattern, files, false);
    std::sort(files.begin(), files.end());
    std::vector<cv::Mat> greys;
    for (const cv::String& f : files) {
        cv::Mat g = cv::imread(f, cv::IMREAD_GRAYSCALE);
        if (g.empty()) {
            std::fprintf(stderr, "ocellus-eval calib-chessboard: %s: cannot read image\n", f.c_str());
            return 1;
        }
        greys.push_back(g);
    }
    if (greys.empty()) {
        std::fprintf(stderr, "ocellus-eval calib-chessboard: no images match %s\n", pattern.c_str());
        return 1;
    }
    // A pattern may catch an unrelated image (opencv-doc's left*.jpg includes left.jpg): keep the views
    // of the most common size and list the others.
    std::vector<cv::Size> sizes;
    sizes.reserve(greys.size());
    for (const cv::Mat& g : greys) {
        sizes.push_back(g.size());
    }
    cv::Size common = sizes[0];
    std::size_t best = 0;
    for (const cv::Size& sz : sizes) {
        const auto n = static_cast<std::size_t>(std::count(sizes.begin(), sizes.end(), sz));
        if (n > best) {
            best = n;
            common = sz;
        }
    }
    nlohmann::json doc = tool_document("calib-chessboard", pattern);
    doc["skipped"] = nlohmann::json::array();
    std::vector<cv::Mat> kept;
    for (std::size_t i = 0; i < greys.size(); ++i) {
        if (greys[i].size() == common) {
            kept.push_back(greys[i]);
        } else {
            doc["skipped"].push_back(files[i]);
            std::fprintf(stderr, "skipped %s: %dx%d, not %dx%d\n", files[i].c_str(), greys[i].cols, greys[i].rows,
                common.width, common.height);
        }
    }
    greys.swap(kept);
    const Truth none;
    // Ocellus.
    calib::ChessboardParams cp;
    cp.inner_corners = board;
    calib::ChessboardResult r;
    std::string why;
    double t0 = now_ms();
    if (!calib::calibrate_chessboard(greys, cp, &r, &why)) {
        std::fprintf(stderr, "ocellus-eval calib-chessboard: %s\n", why.c_str());
        return 1;
    }
    nlohmann::json m = intrinsics_json(calib::to_intrinsics(r.calibration), none);
    m["rms_px"] = r.calibration.rms_px;
    m["views"] = r.used.size();
    m["ms"] = now_ms() - t0;
    m["distortion_coefficients"] = r.calibration.distortion;
    doc["methods"]["ocellus"] = m;
    print_row("ocellus", m);
    // Plain OpenCV, as its tutorial does it.
    t0 = now_ms();
    std::vector<std::vector<cv::Point3f>> object;
    std::vector<std::vector<cv::Point2f>> image;
    std::vector<cv::Point3f> grid;
    for (int y = 0; y < board.height; ++y) {
        for (int x = 0; x < board.width; ++x) {
            grid.emplace_back(static_cast<float>(x), static_cast<float>(y), 0.0f);
        }
    }
    for (const cv::Mat& g : greys) {
        std::vector<cv::Point2f> corners;
        if (cv::findChessboardCorners(g, board, corners)) {
            cv::cornerSubPix(g, corners, cv::Size(11, 11), cv::Size(-1, -1),
                cv::TermCriteria(cv::TermCriteria::EPS | cv::TermCriteria::COUNT, 30, 0.01));
            object.push_back(grid);
            image.push_back(corners);
        }
    }
    if (image.size() < 3) {
        std::fprintf(stderr, "ocellus-eval calib-chessboard: OpenCV found the board in %zu views\n", image.size());
        return 1;
    }
    cv::Mat K;
    cv::Mat D;
    std::vector<cv::Mat> rv;
    std::vector<cv::Mat> tv;
    const double rms = cv::calibrateCamera(object, image, greys[0].size(), K, D, rv, tv);
    const calib::Intrinsics k{K.at<double>(0, 0), K.at<double>(1, 1), K.at<double>(0, 2), K.at<double>(1, 2), D.at<double>(0)};
    nlohmann::json o = intrinsics_json(k, none);
    o["rms_px"] = rms;
    o["views"] = image.size();
    o["ms"] = now_ms() - t0;
    doc["methods"]["cv_calibrate_camera"] = o;
    print_row("cv_calibrate_camera", o);
    return write_tool_json(json_path, doc) ? 0 : 1;
}

} // namespace

int eval_calib(const std::vector<std::string>& args)
{
    std::string images;
    std::string rotations;
    std::string k_true;
    std::string write_dir;
    std::string json = "-";
    bool synth = false;
    cv::Size board(9, 6);
    for (std::size_t i = 1; i < args.size(); ++i) {
        const bool has_value = i + 1 < args.size();
        if (args[i] == "--images" && has_value) {
            images = args[++i];
        } else if (args[i] == "--rotations" && has_value && args[0] == "calib-rotation") {
            rotations = args[++i];
        } else if (args[i] == "--K-true" && has_value && args[0] == "calib-rotation") {
            k_true = args[++i];
        } else if (args[i] == "--write" && has_value && args[0] == "calib-rotation") {
            write_dir = args[++i];
        } else if (args[i] == "--synth" && args[0] == "calib-rotation") {
            synth = true;
        } else if (args[i] == "--board" && has_value && args[0] == "calib-chessboard") {
            if (std::sscanf(args[++i].c_str(), "%dx%d", &board.width, &board.height) != 2 || board.width < 2 ||
                board.height < 2) {
                std::fprintf(stderr, "ocellus-eval: --board wants WxH inner corners, not %s\n", args[i].c_str());
                return kExitUsage;
            }
        } else if (args[i] == "--json" && has_value) {
            json = args[++i];
        } else {
            std::fprintf(stderr, "ocellus-eval %s: unknown argument %s\n", args[0].c_str(), args[i].c_str());
            return kExitUsage;
        }
    }
    if (args[0] == "calib-chessboard") {
        if (images.empty()) {
            std::fprintf(stderr, "ocellus-eval calib-chessboard: --images 'PATTERN' is required\n");
            return kExitUsage;
        }
        return calib_chessboard(images, board, json);
    }
    if (synth) {
        return calib_rotation_synth(write_dir, json);
    }
    if (images.empty()) {
        std::fprintf(stderr, "ocellus-eval calib-rotation: --images DIR or --synth is required\n");
        return kExitUsage;
    }
    return calib_rotation_images(images, rotations, k_true, json);
}

} // namespace ocellus
