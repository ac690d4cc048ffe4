#include "calib/rotation_calib.h"

#include <Eigen/Cholesky>
#include <Eigen/Eigenvalues>
#include <Eigen/SVD>
#include <opencv2/calib3d.hpp>

#include <algorithm>
#include <array>
#include <cmath>
#include <limits>
#include <map>
#include <utility>

namespace ocellus::calib {

namespace {

constexpr int kNewtonIterations = 8; // r_u from r_d = r_u (1 + k1 r_u^2); converges to rounding in ~4
constexpr double kMinDepth = 1e-6; // normalised z below which a rotated ray is clamped
constexpr int kIntrinsicParams = 5; // fx, fy, cx, cy, k1
constexpr double kLambdaStart = 1e-3;
constexpr double kLambdaUp = 10.0;
constexpr double kLambdaDown = 0.1;
constexpr double kLambdaMax = 1e12;
constexpr int kMaxRejectedSteps = 12;
constexpr double kDiffStepRel = 1e-6; // central-difference step, relative to max(|x|, 1)
constexpr double kMadToSigma = 1.4826;
constexpr double kMinOutlierPx = 1.0; // never call a residual below this an outlier (noise-free data)
constexpr double kMinTranslationDir = 1e-6; // |t| per unit offset below which a pair is skipped
constexpr double kParallaxOutlierSigma = 6.0;
constexpr double kOcaDirectionZ = 2.0; // a slope this many standard errors from 0 sets the search's direction

Eigen::Matrix3d skew_exp(const Eigen::Vector3d& w)
{
    const double angle = w.norm();
    if (angle < 1e-300) {
        return Eigen::Matrix3d::Identity();
    }
    return Eigen::AngleAxisd(angle, w / angle).toRotationMatrix();
}

Eigen::Vector3d ray_of(const Intrinsics& in, cv::Point2d px)
{
    const cv::Point2d n = normalise_undistort(in, px);
    return {n.x, n.y, 1.0};
}

cv::Point2d project_ray(const Intrinsics& in, const Eigen::Vector3d& ray)
{
    const double z = std::max(ray.z(), kMinDepth);
    return distort_project(in, {ray.x() / z, ray.y() / z});
}

Intrinsics intrinsics_of(const Eigen::VectorXd& x)
{
    return {x[0], x[1], x[2], x[3], x[4]};
}

using Rot = std::array<double, 9>; // row-major 3x3

// The parameter vector: fx, fy, cx, cy, k1, then one rotation vector per image 1..N-1 (unknown mode),
// each a right perturbation of the initial R_world_from_camera.
struct Problem {
    const RotationSet* set = nullptr;
    bool rotations_free = false;
    std::vector<Eigen::Matrix3d> R_wc0; // initial (or given) rotations
    std::vector<char> keep; // per residual pair (observation), 1 if in the cost
    std::vector<std::pair<int, int>> index; // observation -> (track, obs index)

    void rotations(const Eigen::VectorXd& x, std::vector<Eigen::Matrix3d>* R) const
    {
        R->resize(R_wc0.size());
        for (std::size_t i = 0; i < R_wc0.size(); ++i) {
            if (rotations_free && i > 0) {
                const Eigen::Vector3d w = x.segment<3>(kIntrinsicParams + 3 * static_cast<int>(i - 1));
                (*R)[i] = R_wc0[i] * skew_exp(w);
            } else {
                (*R)[i] = R_wc0[i];
            }
        }
    }

    std::vector<std::vector<int>> obs_of_image; // observations whose residual depends on each image's rotation

    void build_image_index()
    {
        obs_of_image.assign(R_wc0.size(), {});
        for (std::size_t k = 0; k < index.size(); ++k) {
            const PointTrack& t = set->tracks[static_cast<std::size_t>(index[k].first)];
            const int a = t.obs.front().image;
            const int b = t.obs[static_cast<std::size_t>(index[k].second)].image;
            obs_of_image[static_cast<std::size_t>(a)].push_back(static_cast<int>(k));
            if (b != a) {
                obs_of_image[static_cast<std::size_t>(b)].push_back(static_cast<int>(k));
            }
        }
    }

    int image_a(std::size_t k) const { return set->tracks[static_cast<std::size_t>(index[k].first)].obs.front().image; }
    int image_b(std::size_t k) const
    {
        return set->tracks[static_cast<std::size_t>(index[k].first)]
            .obs[static_cast<std::size_t>(index[k].second)]
            .image;
    }

    // Scalar on purpose: this is the inner loop of the numeric Jacobian and must stay quick unoptimised.
    void residual_of(const Intrinsics& in, const Rot& R_ba, std::size_t k, double* r2) const
    {
        if (!keep[k]) {
            r2[0] = r2[1] = 0;
            return;
        }
        const PointTrack& t = set->tracks[static_cast<std::size_t>(index[k].first)];
        const TrackObservation& b = t.obs[static_cast<std::size_t>(index[k].second)];
        const cv::Point2d n = normalise_undistort(in, t.obs.front().px);
        const double X = R_ba[0] * n.x + R_ba[1] * n.y + R_ba[2];
        const double Y = R_ba[3] * n.x + R_ba[4] * n.y + R_ba[5];
        const double Z = std::max(R_ba[6] * n.x + R_ba[7] * n.y + R_ba[8], kMinDepth);
        const cv::Point2d p = distort_project(in, {X / Z, Y / Z});
        r2[0] = p.x - b.px.x;
        r2[1] = p.y - b.px.y;
    }

    static Rot relative(const Eigen::Matrix3d& R_wb, const Eigen::Matrix3d& R_wa)
    {
        Rot out {};
        for (int r = 0; r < 3; ++r) {
            for (int c = 0; c < 3; ++c) {
                out[3 * static_cast<std::size_t>(r) + static_cast<std::size_t>(c)] =
                    R_wb(0, r) * R_wa(0, c) + R_wb(1, r) * R_wa(1, c) + R_wb(2, r) * R_wa(2, c);
            }
        }
        return out;
    }

    void relative_table(const std::vector<Eigen::Matrix3d>& R, std::vector<Rot>* table) const
    {
        const std::size_t n = R.size();
        table->resize(n * n);
        for (std::size_t b = 0; b < n; ++b) {
            for (std::size_t a = 0; a < n; ++a) {
                (*table)[b * n + a] = relative(R[b], R[a]);
            }
        }
    }

    void residuals(const Eigen::VectorXd& x, Eigen::VectorXd* r) const
    {
        const Intrinsics in = intrinsics_of(x);
        std::vector<Eigen::Matrix3d> R;
        rotations(x, &R);
        std::vector<Rot> table;
        relative_table(R, &table);
        const std::size_t n = R.size();
        r->resize(2 * static_cast<Eigen::Index>(index.size()));
        for (std::size_t k = 0; k < index.size(); ++k) {
            const auto ia = static_cast<std::size_t>(image_a(k));
            const auto ib = static_cast<std::size_t>(image_b(k));
            residual_of(in, table[ib * n + ia], k, r->data() + 2 * k);
        }
    }

    // Central differences; a rotation parameter of image i only touches the observations of image i.
    void jacobian(const Eigen::VectorXd& x, const std::vector<Eigen::Index>& cols, Eigen::MatrixXd* J) const
    {
        const auto rows = 2 * static_cast<Eigen::Index>(index.size());
        J->setZero(rows, static_cast<Eigen::Index>(cols.size()));
        std::vector<Eigen::Matrix3d> R;
        rotations(x, &R);
        std::vector<Rot> table;
        relative_table(R, &table);
        const std::size_t n = R.size();
        double rp[2];
        double rm[2];
        for (std::size_t c = 0; c < cols.size(); ++c) {
            const Eigen::Index p = cols[c];
            const double h = kDiffStepRel * std::max(std::abs(x[p]), 1.0);
            const auto col = static_cast<Eigen::Index>(c);
            double* jc = J->col(col).data();
            if (p < kIntrinsicParams) {
                Eigen::VectorXd xp = x;
                Eigen::VectorXd xm = x;
                xp[p] += h;
                xm[p] -= h;
                const Intrinsics ip = intrinsics_of(xp);
                const Intrinsics im = intrinsics_of(xm);
                for (std::size_t k = 0; k < index.size(); ++k) {
                    const Rot& Rba =
                        table[static_cast<std::size_t>(image_b(k)) * n + static_cast<std::size_t>(image_a(k))];
                    residual_of(ip, Rba, k, rp);
                    residual_of(im, Rba, k, rm);
                    jc[2 * k] = (rp[0] - rm[0]) / (2 * h);
                    jc[2 * k + 1] = (rp[1] - rm[1]) / (2 * h);
                }
                continue;
            }
            const int image = 1 + static_cast<int>((p - kIntrinsicParams) / 3);
            const auto axis = static_cast<int>((p - kIntrinsicParams) % 3);
            const auto ii = static_cast<std::size_t>(image);
            Eigen::Vector3d w = x.segment<3>(kIntrinsicParams + 3 * (image - 1));
            const Intrinsics in = intrinsics_of(x);
            w[axis] += h;
            const Eigen::Matrix3d Rp = R_wc0[ii] * skew_exp(w);
            w[axis] -= 2 * h;
            const Eigen::Matrix3d Rm = R_wc0[ii] * skew_exp(w);
            for (const int k : obs_of_image[ii]) {
                const auto ku = static_cast<std::size_t>(k);
                const auto ia = static_cast<std::size_t>(image_a(ku));
                const auto ib = static_cast<std::size_t>(image_b(ku));
                const Rot Rba_p = relative(ib == ii ? Rp : R[ib], ia == ii ? Rp : R[ia]);
                const Rot Rba_m = relative(ib == ii ? Rm : R[ib], ia == ii ? Rm : R[ia]);
                residual_of(in, Rba_p, ku, rp);
                residual_of(in, Rba_m, ku, rm);
                jc[2 * static_cast<std::ptrdiff_t>(k)] = (rp[0] - rm[0]) / (2 * h);
                jc[2 * static_cast<std::ptrdiff_t>(k) + 1] = (rp[1] - rm[1]) / (2 * h);
            }
        }
    }
};

// Levenberg-Marquardt with Marquardt's diagonal scaling; `free` marks the parameters that move.
int levenberg_marquardt(
    const Problem& p, const std::vector<char>& free, int max_iterations, double tolerance, Eigen::VectorXd* x)
{
    const Eigen::Index n = x->size();
    std::vector<Eigen::Index> cols;
    for (Eigen::Index c = 0; c < n; ++c) {
        if (free[static_cast<std::size_t>(c)]) {
            cols.push_back(c);
        }
    }
    const Eigen::Index m = static_cast<Eigen::Index>(cols.size());
    Eigen::VectorXd r;
    p.residuals(*x, &r);
    double cost = r.squaredNorm();
    double lambda = kLambdaStart;
    Eigen::MatrixXd J;
    int it = 0;
    for (; it < max_iterations; ++it) {
        p.jacobian(*x, cols, &J);
        Eigen::MatrixXd A = Eigen::MatrixXd::Zero(m, m);
        A.selfadjointView<Eigen::Lower>().rankUpdate(J.transpose());
        A = A.selfadjointView<Eigen::Lower>();
        const Eigen::VectorXd g = J.transpose() * r;
        bool accepted = false;
        double new_cost = cost;
        for (int tries = 0; tries < kMaxRejectedSteps && lambda < kLambdaMax; ++tries) {
            Eigen::MatrixXd Ad = A;
            for (Eigen::Index c = 0; c < m; ++c) {
                Ad(c, c) += lambda * std::max(A(c, c), 1e-12);
            }
            const Eigen::VectorXd step = Ad.ldlt().solve(-g);
            Eigen::VectorXd xn = *x;
            for (Eigen::Index c = 0; c < m; ++c) {
                xn[cols[static_cast<std::size_t>(c)]] += step[c];
            }
            Eigen::VectorXd rn;
            p.residuals(xn, &rn);
            new_cost = rn.squaredNorm();
            if (std::isfinite(new_cost) && new_cost < cost) {
                *x = xn;
                r = rn;
                lambda = std::max(lambda * kLambdaDown, 1e-15);
                accepted = true;
                break;
            }
            lambda *= kLambdaUp;
        }
        if (!accepted) {
            break;
        }
        const double decrease = cost - new_cost;
        cost = new_cost;
        if (decrease <= tolerance * std::max(cost, 1e-300)) {
            ++it;
            break;
        }
    }
    return it;
}

Eigen::Matrix3d to_eigen(const cv::Matx33d& m)
{
    Eigen::Matrix3d e;
    for (int r = 0; r < 3; ++r) {
        for (int c = 0; c < 3; ++c) {
            e(r, c) = m(r, c);
        }
    }
    return e;
}

Eigen::Matrix3d nearest_rotation(const Eigen::Matrix3d& M)
{
    Eigen::JacobiSVD<Eigen::Matrix3d> svd(M, Eigen::ComputeFullU | Eigen::ComputeFullV);
    Eigen::Matrix3d R = svd.matrixU() * svd.matrixV().transpose();
    if (R.determinant() < 0) {
        Eigen::Matrix3d D = Eigen::Matrix3d::Identity();
        D(2, 2) = -1;
        R = svd.matrixU() * D * svd.matrixV().transpose();
    }
    return R;
}

} // namespace

// Initial rotations from the homographies: a maximum spanning tree (by shared points) from image 0.
bool chain_rotations(int images, const std::vector<PairHomography>& hs, const Intrinsics& in,
    std::vector<Eigen::Quaterniond>* q_world_from_camera, std::string* why)
{
    std::vector<Eigen::Matrix3d> Rv;
    std::vector<Eigen::Matrix3d>* R_wc = &Rv;
    const Eigen::Matrix3d K = to_eigen(in.K());
    const Eigen::Matrix3d Kinv = K.inverse();
    R_wc->assign(static_cast<std::size_t>(images), Eigen::Matrix3d::Identity());
    std::vector<char> done(static_cast<std::size_t>(images), 0);
    done[0] = 1;
    for (int added = 1; added < images; ++added) {
        const PairHomography* best = nullptr;
        for (const PairHomography& h : hs) {
            const bool ci = done[static_cast<std::size_t>(h.i)] != 0;
            const bool cj = done[static_cast<std::size_t>(h.j)] != 0;
            if (ci != cj && (!best || h.points > best->points)) {
                best = &h;
            }
        }
        if (!best) {
            for (int i = 0; i < images; ++i) {
                if (!done[static_cast<std::size_t>(i)]) {
                    *why = "image " + std::to_string(i) +
                        " shares too few tracks with the others to estimate its rotation";
                    return false;
                }
            }
        }
        Eigen::Matrix3d M = Kinv * to_eigen(best->H_j_from_i) * K;
        M /= std::cbrt(M.determinant());
        const Eigen::Matrix3d R_ji = nearest_rotation(M); // R_cj_from_ci
        const auto i = static_cast<std::size_t>(best->i);
        const auto j = static_cast<std::size_t>(best->j);
        if (done[i]) {
            (*R_wc)[j] = (*R_wc)[i] * R_ji.transpose();
            done[j] = 1;
        } else {
            (*R_wc)[i] = (*R_wc)[j] * R_ji;
            done[i] = 1;
        }
    }
    q_world_from_camera->clear();
    for (const Eigen::Matrix3d& R : Rv) {
        q_world_from_camera->emplace_back(R);
    }
    return true;
}

bool Intrinsics::valid(std::string* why) const
{
    if (!(fx_px > 0) || !(fy_px > 0) || !std::isfinite(fx_px) || !std::isfinite(fy_px)) {
        *why = "focal lengths must be positive and finite";
        return false;
    }
    if (!std::isfinite(cx_px) || !std::isfinite(cy_px) || !std::isfinite(k1)) {
        *why = "principal point and k1 must be finite";
        return false;
    }
    return true;
}

cv::Matx33d Intrinsics::K() const
{
    return {fx_px, 0, cx_px, 0, fy_px, cy_px, 0, 0, 1};
}

cv::Point2d normalise_undistort(const Intrinsics& in, cv::Point2d px)
{
    const double xd = (px.x - in.cx_px) / in.fx_px;
    const double yd = (px.y - in.cy_px) / in.fy_px;
    const double rd = std::sqrt(xd * xd + yd * yd);
    if (in.k1 == 0 || rd == 0) {
        return {xd, yd};
    }
    double ru = rd;
    for (int i = 0; i < kNewtonIterations; ++i) {
        const double f = ru + in.k1 * ru * ru * ru - rd;
        const double df = 1 + 3 * in.k1 * ru * ru;
        if (!(std::abs(df) > 1e-9)) {
            break;
        }
        ru -= f / df;
    }
    const double s = ru / rd;
    return {xd * s, yd * s};
}

cv::Point2d distort_project(const Intrinsics& in, cv::Point2d xy)
{
    const double s = 1 + in.k1 * (xy.x * xy.x + xy.y * xy.y);
    return {in.fx_px * xy.x * s + in.cx_px, in.fy_px * xy.y * s + in.cy_px};
}

bool RotationSet::valid(std::string* why) const
{
    if (image_width <= 0 || image_height <= 0) {
        *why = "image size must be positive";
        return false;
    }
    if (images < 2) {
        *why = "a rotation set needs at least 2 images, has " + std::to_string(images);
        return false;
    }
    if (!q_world_from_camera.empty() && static_cast<int>(q_world_from_camera.size()) != images) {
        *why = "rotations given for " + std::to_string(q_world_from_camera.size()) + " images, set has " +
            std::to_string(images);
        return false;
    }
    for (std::size_t i = 0; i < q_world_from_camera.size(); ++i) {
        const double n = q_world_from_camera[i].norm();
        if (!(std::abs(n - 1) < 1e-3)) {
            *why =
                "rotation of image " + std::to_string(i) + " is not a unit quaternion (norm " + std::to_string(n) + ")";
            return false;
        }
    }
    if (tracks.empty()) {
        *why = "no tracks";
        return false;
    }
    for (std::size_t t = 0; t < tracks.size(); ++t) {
        int last = -1;
        for (const TrackObservation& o : tracks[t].obs) {
            if (o.image <= last || o.image >= images || !std::isfinite(o.px.x) || !std::isfinite(o.px.y)) {
                *why = "track " + std::to_string(t) + ": observations must have ascending image indices below " +
                    std::to_string(images) + " and finite positions";
                return false;
            }
            last = o.image;
        }
    }
    return true;
}

bool RotationCalibParams::valid(std::string* why) const
{
    if (min_pair_points < 4) {
        *why = "min_pair_points must be at least 4 (a homography)";
        return false;
    }
    if (!(ransac_px > 0) || max_iterations < 1 || !(outlier_sigma >= 0) || !(tolerance >= 0)) {
        *why = "init_central_fraction and ransac_px must be > 0, max_iterations >= 1, outlier_sigma and tolerance >= 0";
        return false;
    }
    return true;
}

bool ParallaxParams::valid(std::string* why) const
{
    if (min_tracks < 4 || !(z_threshold > 0) || !(min_parallax_px >= 0)) {
        *why = "parallax check wants min_tracks >= 4, z_threshold > 0, min_parallax_px >= 0";
        return false;
    }
    return true;
}

std::vector<PairHomography> pair_homographies(
    const RotationSet& set, int min_points, double ransac_px, double central_fraction)
{
    const double cx = (set.image_width - 1) / 2.0;
    const double cy = (set.image_height - 1) / 2.0;
    const double r2_max = central_fraction * central_fraction * (cx * cx + cy * cy);
    const auto central = [&](const cv::Point2d& q) {
        return (q.x - cx) * (q.x - cx) + (q.y - cy) * (q.y - cy) <= r2_max;
    };
    std::vector<PairHomography> out;
    // Per image, the track positions, for the pairwise intersection.
    std::vector<std::vector<cv::Point2d>> at(
        static_cast<std::size_t>(set.images), std::vector<cv::Point2d>(set.tracks.size(), cv::Point2d(NAN, NAN)));
    for (std::size_t t = 0; t < set.tracks.size(); ++t) {
        for (const TrackObservation& o : set.tracks[t].obs) {
            at[static_cast<std::size_t>(o.image)][t] = o.px;
        }
    }
    std::vector<cv::Point2f> a;
    std::vector<cv::Point2f> b;
    for (int i = 0; i < set.images; ++i) {
        for (int j = i + 1; j < set.images; ++j) {
            a.clear();
            b.clear();
            for (std::size_t t = 0; t < set.tracks.size(); ++t) {
                const cv::Point2d& pa = at[static_cast<std::size_t>(i)][t];
                const cv::Point2d& pb = at[static_cast<std::size_t>(j)][t];
                if (!std::isnan(pa.x) && !std::isnan(pb.x) && central(pa) && central(pb)) {
                    a.emplace_back(pa);
                    b.emplace_back(pb);
                }
            }
            if (static_cast<int>(a.size()) < min_points && central_fraction < 1.0) {
                // Too few central tracks: this pair uses all it shares.
                a.clear();
                b.clear();
                for (std::size_t t = 0; t < set.tracks.size(); ++t) {
                    const cv::Point2d& pa = at[static_cast<std::size_t>(i)][t];
                    const cv::Point2d& pb = at[static_cast<std::size_t>(j)][t];
                    if (!std::isnan(pa.x) && !std::isnan(pb.x)) {
                        a.emplace_back(pa);
                        b.emplace_back(pb);
                    }
                }
            }
            if (static_cast<int>(a.size()) < min_points) {
                continue;
            }
            std::vector<unsigned char> inl;
            cv::Mat H = cv::findHomography(a, b, cv::RANSAC, ransac_px, inl);
            if (H.empty()) {
                continue;
            }
            std::vector<cv::Point2f> ai;
            std::vector<cv::Point2f> bi;
            for (std::size_t k = 0; k < a.size(); ++k) {
                if (inl[k]) {
                    ai.push_back(a[k]);
                    bi.push_back(b[k]);
                }
            }
            if (static_cast<int>(ai.size()) < min_points) {
                continue;
            }
            cv::Mat Hr = cv::findHomography(ai, bi, 0);
            if (!Hr.empty()) {
                H = Hr;
            }
            PairHomography ph;
            ph.i = i;
            ph.j = j;
            ph.H_j_from_i = cv::Matx33d(H);
            ph.points = static_cast<int>(ai.size());
            out.push_back(ph);
        }
    }
    return out;
}

bool hartley_linear(
    const std::vector<PairHomography>& hs, int image_width, int image_height, Intrinsics* out, std::string* why)
{
    if (hs.size() < 2) {
        *why = "Hartley's method needs at least 2 homographies, have " + std::to_string(hs.size());
        return false;
    }
    // Condition: pixel coordinates centred and scaled to about unit range.
    const double s = 2.0 / (image_width + image_height);
    Eigen::Matrix3d T;
    T << s, 0, -s * image_width / 2.0, 0, s, -s * image_height / 2.0, 0, 0, 1;
    const Eigen::Matrix3d Tinv = T.inverse();
    static constexpr int kSym[6][2] = {{0, 0}, {0, 1}, {0, 2}, {1, 1}, {1, 2}, {2, 2}};
    Eigen::MatrixXd A(6 * static_cast<Eigen::Index>(hs.size()), 6);
    for (std::size_t h = 0; h < hs.size(); ++h) {
        Eigen::Matrix3d H = T * to_eigen(hs[h].H_j_from_i) * Tinv;
        const double det = H.determinant();
        if (!(std::abs(det) > 1e-300) || !std::isfinite(det)) {
            *why = "homography of images " + std::to_string(hs[h].i) + "-" + std::to_string(hs[h].j) + " is singular";
            return false;
        }
        H /= std::cbrt(det);
        for (int k = 0; k < 6; ++k) {
            Eigen::Matrix3d E = Eigen::Matrix3d::Zero();
            E(kSym[k][0], kSym[k][1]) = 1;
            E(kSym[k][1], kSym[k][0]) = 1;
            const Eigen::Matrix3d M = H * E * H.transpose() - E;
            for (int e = 0; e < 6; ++e) {
                A(6 * static_cast<Eigen::Index>(h) + e, k) = M(kSym[e][0], kSym[e][1]);
            }
        }
    }
    Eigen::JacobiSVD<Eigen::MatrixXd> svd(A, Eigen::ComputeFullV);
    const Eigen::VectorXd c = svd.matrixV().col(5);
    Eigen::Matrix3d C;
    C << c[0], c[1], c[2], c[1], c[3], c[4], c[2], c[4], c[5];
    if (!(std::abs(C(2, 2)) > 1e-12)) {
        *why = "Hartley's method: degenerate solution (rotations about a single axis?)";
        return false;
    }
    C /= C(2, 2);
    const double u = C(0, 2);
    const double v = C(1, 2);
    const double b2 = C(1, 1) - v * v;
    if (!(b2 > 0)) {
        *why = "Hartley's method: the conic is not positive definite (noise, translation or a single rotation axis)";
        return false;
    }
    const double b = std::sqrt(b2);
    const double sk = (C(0, 1) - u * v) / b;
    const double a2 = C(0, 0) - sk * sk - u * u;
    if (!(a2 > 0)) {
        *why = "Hartley's method: the conic is not positive definite (noise, translation or a single rotation axis)";
        return false;
    }
    Eigen::Matrix3d Kn;
    Kn << std::sqrt(a2), 0, u, 0, b, v, 0, 0, 1; // skew dropped
    const Eigen::Matrix3d K = Tinv * Kn;
    out->fx_px = K(0, 0);
    out->fy_px = K(1, 1);
    out->cx_px = K(0, 2);
    out->cy_px = K(1, 2);
    out->k1 = 0;
    return out->valid(why);
}

std::vector<cv::Point2d> rotation_residuals(
    const RotationSet& set, const Intrinsics& in, const std::vector<Eigen::Quaterniond>& q_world_from_camera)
{
    std::vector<cv::Point2d> out;
    for (const PointTrack& t : set.tracks) {
        if (t.obs.size() < 2) {
            continue;
        }
        const Eigen::Vector3d ray = ray_of(in, t.obs.front().px);
        const Eigen::Matrix3d R_wa =
            q_world_from_camera[static_cast<std::size_t>(t.obs.front().image)].toRotationMatrix();
        for (std::size_t k = 1; k < t.obs.size(); ++k) {
            const Eigen::Matrix3d R_wb =
                q_world_from_camera[static_cast<std::size_t>(t.obs[k].image)].toRotationMatrix();
            const cv::Point2d p = project_ray(in, R_wb.transpose() * R_wa * ray);
            out.push_back(p - t.obs[k].px);
        }
    }
    return out;
}

bool calibrate_rotation(
    const RotationSet& set, const RotationCalibParams& params, RotationCalibResult* out, std::string* why)
{
    if (!set.valid(why) || !params.valid(why)) {
        return false;
    }
    if (params.rotations_known && set.q_world_from_camera.empty()) {
        *why = "rotations_known is set but the set has no rotations";
        return false;
    }
    const std::vector<PairHomography> hs =
        pair_homographies(set, params.min_pair_points, params.ransac_px, params.init_central_fraction);
    Intrinsics init;
    if (!hartley_linear(hs, set.image_width, set.image_height, &init, why)) {
        return false;
    }
    out->initial = init;

    Problem p;
    p.set = &set;
    p.rotations_free = !params.rotations_known;
    if (params.rotations_known) {
        for (const Eigen::Quaterniond& q : set.q_world_from_camera) {
            p.R_wc0.push_back(q.normalized().toRotationMatrix());
        }
    } else {
        std::vector<Eigen::Quaterniond> q;
        if (!chain_rotations(set.images, hs, init, &q, why)) {
            return false;
        }
        for (const Eigen::Quaterniond& qi : q) {
            p.R_wc0.push_back(qi.toRotationMatrix());
        }
    }
    for (std::size_t t = 0; t < set.tracks.size(); ++t) {
        for (std::size_t k = 1; k < set.tracks[t].obs.size(); ++k) {
            p.index.emplace_back(static_cast<int>(t), static_cast<int>(k));
        }
    }
    const int n_params = kIntrinsicParams + (p.rotations_free ? 3 * (set.images - 1) : 0);
    if (static_cast<int>(p.index.size()) * 2 < 2 * n_params) {
        *why = "too few track observations (" + std::to_string(p.index.size()) + ") for " + std::to_string(n_params) +
            " parameters";
        return false;
    }
    p.keep.assign(p.index.size(), 1);
    p.build_image_index();
    Eigen::VectorXd x = Eigen::VectorXd::Zero(n_params);
    x[0] = init.fx_px;
    x[1] = init.fy_px;
    x[2] = init.cx_px;
    x[3] = init.cy_px;
    x[4] = 0;
    std::vector<char> free(static_cast<std::size_t>(n_params), 1);
    free[4] = params.estimate_k1 ? 1 : 0;

    out->iterations = levenberg_marquardt(p, free, params.max_iterations, params.tolerance, &x);
    out->outliers = 0;
    if (params.outlier_sigma > 0) {
        Eigen::VectorXd r;
        p.residuals(x, &r);
        std::vector<double> comp(static_cast<std::size_t>(r.size()));
        for (Eigen::Index k = 0; k < r.size(); ++k) {
            comp[static_cast<std::size_t>(k)] = std::abs(r[k]);
        }
        std::nth_element(comp.begin(), comp.begin() + static_cast<std::ptrdiff_t>(comp.size() / 2), comp.end());
        const double sigma = kMadToSigma * comp[comp.size() / 2];
        const double limit = std::max(params.outlier_sigma * sigma, kMinOutlierPx);
        for (std::size_t k = 0; k < p.index.size(); ++k) {
            const double e = std::hypot(r[2 * static_cast<Eigen::Index>(k)], r[2 * static_cast<Eigen::Index>(k) + 1]);
            if (e > limit) {
                p.keep[k] = 0;
                ++out->outliers;
            }
        }
        if (out->outliers > 0) {
            out->iterations += levenberg_marquardt(p, free, params.max_iterations, params.tolerance, &x);
        }
    }
    out->K = intrinsics_of(x);
    std::vector<Eigen::Matrix3d> R;
    p.rotations(x, &R);
    out->q_world_from_camera.clear();
    for (const Eigen::Matrix3d& m : R) {
        out->q_world_from_camera.emplace_back(m);
    }
    Eigen::VectorXd r;
    p.residuals(x, &r);
    out->observations = static_cast<int>(p.index.size()) - out->outliers;
    out->rms_px = out->observations > 0 ? std::sqrt(r.squaredNorm() / out->observations) : 0.0;
    return out->K.valid(why);
}

bool check_parallax(const RotationSet& set, const Intrinsics& in,
    const std::vector<Eigen::Quaterniond>& q_world_from_camera, const ParallaxParams& params, ParallaxResult* out,
    std::string* why)
{
    if (!set.valid(why) || !in.valid(why) || !params.valid(why)) {
        return false;
    }
    if (static_cast<int>(q_world_from_camera.size()) != set.images) {
        *why = "parallax check needs one rotation per image";
        return false;
    }
    *out = {};
    std::vector<Eigen::Matrix3d> R_wc(q_world_from_camera.size());
    for (std::size_t i = 0; i < R_wc.size(); ++i) {
        R_wc[i] = q_world_from_camera[i].toRotationMatrix();
    }
    // Per observation of a track, relative to the track's first image a: the residual r (tracked minus
    // predicted from the first observation, pixels), the prediction's 2x2 Jacobian A with respect to the
    // first ray, and g, the image motion per unit s = d / z_a (eqs. 6-7: p_i / z_a = R_ia v_a + s t_i,
    // t_i = R_ia e_z - e_z). For the first observation r = 0, A = diag(fx, fy), g = 0.
    struct Obs {
        Eigen::Vector2d r;
        Eigen::Matrix<double, 2, 2> A;
        Eigen::Vector2d g;
    };
    std::vector<Obs> obs;
    std::vector<double> abs_components;
    struct TrackStat {
        double along = 0; // (r' P g)^2 / (g' P g)
        double across = 0; // the same with g turned by 90 degrees
        double max_residual_px = 0;
        int observations = 0;
    };
    std::vector<TrackStat> stats;
    stats.reserve(set.tracks.size());
    for (const PointTrack& tr : set.tracks) {
        if (tr.obs.size() < 2) {
            continue;
        }
        const std::size_t a = static_cast<std::size_t>(tr.obs.front().image);
        const Eigen::Vector3d v = ray_of(in, tr.obs.front().px);
        obs.clear();
        for (const TrackObservation& o : tr.obs) {
            const std::size_t i = static_cast<std::size_t>(o.image);
            const Eigen::Matrix3d R_ia = R_wc[i].transpose() * R_wc[a];
            const Eigen::Vector3d p = R_ia * v;
            const double z = std::max(p.z(), kMinDepth);
            Eigen::Matrix<double, 2, 3> J; // d pixel / d p
            J << in.fx_px / z, 0, -in.fx_px * p.x() / (z * z), 0, in.fy_px / z, -in.fy_px * p.y() / (z * z);
            const Eigen::Vector3d t = R_ia.col(2) - Eigen::Vector3d::UnitZ();
            const Eigen::Vector3d seen = ray_of(in, o.px);
            Obs ob;
            ob.r = Eigen::Vector2d(in.fx_px * (seen.x() - p.x() / z), in.fy_px * (seen.y() - p.y() / z));
            ob.A = J.leftCols<2>() * R_ia.block<2, 2>(0, 0) + J.col(2) * R_ia.block<1, 2>(2, 0);
            ob.g = J * t;
            obs.push_back(ob);
        }
        // Least squares for the track's ray (2 unknowns) and s: the statistic of s after the ray is
        // fitted, r' P g / sqrt(g' P g) with P the projector off the ray's columns, is N(0, sigma^2) under
        // pure rotation, and so is the same for g turned by 90 degrees, in which parallax moves no point.
        Eigen::Matrix2d AtA = Eigen::Matrix2d::Zero();
        Eigen::Vector2d Atr = Eigen::Vector2d::Zero();
        Eigen::Vector2d Atg = Eigen::Vector2d::Zero();
        Eigen::Vector2d Atq = Eigen::Vector2d::Zero();
        double gtg = 0;
        double gtr = 0;
        double qtq = 0;
        double qtr = 0;
        TrackStat st;
        for (const Obs& ob : obs) {
            const Eigen::Vector2d q(-ob.g.y(), ob.g.x());
            AtA += ob.A.transpose() * ob.A;
            Atr += ob.A.transpose() * ob.r;
            Atg += ob.A.transpose() * ob.g;
            Atq += ob.A.transpose() * q;
            gtg += ob.g.squaredNorm();
            gtr += ob.g.dot(ob.r);
            qtq += q.squaredNorm();
            qtr += q.dot(ob.r);
            st.max_residual_px = std::max(st.max_residual_px, ob.r.norm());
        }
        const Eigen::LDLT<Eigen::Matrix2d> ldlt(AtA);
        if (ldlt.info() != Eigen::Success || !(ldlt.rcond() > 1e-12)) {
            continue;
        }
        const Eigen::Vector2d x_r = ldlt.solve(Atr);
        const double gPg = gtg - Atg.dot(ldlt.solve(Atg));
        const double qPq = qtq - Atq.dot(ldlt.solve(Atq));
        // A track too short in angle sees no parallax (g close to a shift of its ray): left out.
        if (!(gPg > kMinTranslationDir * gtg) || !(qPq > kMinTranslationDir * qtq) || !(gPg > 1e-12)) {
            continue;
        }
        const double gPr = gtr - Atg.dot(x_r);
        const double qPr = qtr - Atq.dot(x_r);
        st.along = gPr * gPr / gPg;
        st.across = qPr * qPr / qPq;
        st.observations = static_cast<int>(obs.size());
        stats.push_back(st);
        for (std::size_t k = 1; k < obs.size(); ++k) {
            abs_components.push_back(std::abs(obs[k].r.x()));
            abs_components.push_back(std::abs(obs[k].r.y()));
        }
    }
    if (static_cast<int>(stats.size()) < params.min_tracks) {
        *why = "parallax check: " + std::to_string(stats.size()) + " tracks span enough rotation, fewer than " +
            std::to_string(params.min_tracks);
        return false;
    }
    // Robust scale of the residuals, then leave out tracking failures: tracks with a residual beyond
    // kParallaxOutlierSigma of it (far above any parallax the test is meant for).
    std::nth_element(abs_components.begin(),
        abs_components.begin() + static_cast<std::ptrdiff_t>(abs_components.size() / 2), abs_components.end());
    const double sigma = kMadToSigma * abs_components[abs_components.size() / 2];
    const double limit = std::max(kParallaxOutlierSigma * sigma, kMinOutlierPx);
    double sum_along = 0;
    double sum_across = 0;
    for (const TrackStat& st : stats) {
        if (st.max_residual_px > limit) {
            ++out->outliers;
            continue;
        }
        sum_along += st.along;
        sum_across += st.across;
        ++out->points;
        out->pairs += st.observations - 1;
    }
    if (out->points < params.min_tracks) {
        *why = "parallax check: " + std::to_string(out->points) + " tracks left after " +
            std::to_string(out->outliers) + " tracking failures, fewer than " + std::to_string(params.min_tracks);
        return false;
    }
    // Each track's statistic is sigma^2 chi^2(1) under pure rotation, along and across alike.
    out->ms_along_px2 = sum_along / out->points;
    out->ms_across_px2 = sum_across / out->points;
    out->log_f = std::log(std::max(out->ms_along_px2, 1e-300) / std::max(out->ms_across_px2, 1e-300));
    out->z = out->log_f / std::sqrt(4.0 / out->points); // log F(n, n) ~ N(0, 4 / n) for large n
    out->parallax_rms_px = std::sqrt(std::max(0.0, out->ms_along_px2 - out->ms_across_px2));
    out->flag = out->z > params.z_threshold && out->parallax_rms_px >= params.min_parallax_px;
    return true;
}

namespace {

double sx_mean(const std::vector<OcaSample>& samples)
{
    double sum = 0;
    for (const OcaSample& m : samples) {
        sum += m.position_mm;
    }
    return sum / static_cast<double>(samples.size());
}

} // namespace

OcaSample oca_sample(const ParallaxResult& p)
{
    OcaSample m;
    m.score_px2 = p.ms_along_px2 - p.ms_across_px2;
    // Each mean square is a mean of n scaled chi^2(1): variance 2 ms^2 / n (the along side larger
    // with parallax, which this over-estimates a little).
    const double n = std::max(p.points, 1);
    m.score_se_px2 = std::sqrt(2.0 * (p.ms_along_px2 * p.ms_along_px2 + p.ms_across_px2 * p.ms_across_px2) / n);
    m.z = p.z;
    m.flag = p.flag;
    return m;
}

bool OcaSearchParams::valid(std::string* why) const
{
    if (!(hi_mm > lo_mm) || !std::isfinite(lo_mm) || !std::isfinite(hi_mm)) {
        *why = "optical-centre search: the lens range needs lo < hi";
        return false;
    }
    if (!(start_mm >= lo_mm && start_mm <= hi_mm)) {
        *why = "optical-centre search: the start position is outside the lens range";
        return false;
    }
    if (!(probe_mm > 0) || 2 * probe_mm > hi_mm - lo_mm) {
        *why = "optical-centre search: the probe step must be > 0 and at most half the lens range";
        return false;
    }
    if (!(tolerance_mm > 0) || max_sweeps < 4 || !(min_curvature_z > 0)) {
        *why = "optical-centre search: wants tolerance_mm > 0, max_sweeps >= 4 and min_curvature_z > 0";
        return false;
    }
    return true;
}

bool adjust_optical_centre(
    const OcaMeasure& measure, const OcaSearchParams& params, OcaSearchResult* out, std::string* why)
{
    if (!params.valid(why)) {
        return false;
    }
    if (!measure) {
        *why = "optical-centre search: no measurement";
        return false;
    }
    *out = {};
    const auto sample_at = [&](double x_mm) {
        OcaSample m;
        std::string reason;
        if (!measure(x_mm, &m, &reason)) {
            *why = "lens at " + std::to_string(x_mm) + " mm: " + reason;
            return false;
        }
        m.position_mm = x_mm;
        if (!(m.score_se_px2 > 0) || !std::isfinite(m.score_px2)) {
            *why = "lens at " + std::to_string(x_mm) + " mm: the parallax score has no finite noise level";
            return false;
        }
        out->samples.push_back(m);
        return true;
    };
    // Three positions about the start, shifted inside the range.
    const double first = std::clamp(params.start_mm, params.lo_mm + params.probe_mm, params.hi_mm - params.probe_mm);
    for (const double x :
        {params.start_mm, first == params.start_mm ? first - params.probe_mm : first, first + params.probe_mm}) {
        if (!sample_at(x)) {
            return false;
        }
    }
    double last = std::numeric_limits<double>::quiet_NaN(); // the previous vertex
    for (;;) {
        // Weighted least squares for score = c0 + c1 x + c2 x^2 (x relative to the start, for conditioning),
        // and for the line score = c0 + c1 x.
        Eigen::Matrix3d N = Eigen::Matrix3d::Zero();
        Eigen::Vector3d r = Eigen::Vector3d::Zero();
        double lo_seen = params.hi_mm;
        double hi_seen = params.lo_mm;
        for (const OcaSample& m : out->samples) {
            const double x = m.position_mm - params.start_mm;
            const Eigen::Vector3d row(1.0, x, x * x);
            const double w = 1.0 / (m.score_se_px2 * m.score_se_px2);
            N += w * row * row.transpose();
            r += w * m.score_px2 * row;
            lo_seen = std::min(lo_seen, m.position_mm);
            hi_seen = std::max(hi_seen, m.position_mm);
        }
        const Eigen::LDLT<Eigen::Matrix3d> ldlt(N);
        const Eigen::LDLT<Eigen::Matrix2d> ldlt_line(N.topLeftCorner<2, 2>());
        if (ldlt.info() != Eigen::Success || !(ldlt.rcond() > 1e-14) || ldlt_line.info() != Eigen::Success) {
            *why = "optical-centre search: the parallax against the lens position is not determined";
            return false;
        }
        const Eigen::Vector3d c = ldlt.solve(r);
        const double c2_se = std::sqrt(ldlt.solve(Eigen::Vector3d::UnitZ()).z());
        const Eigen::Vector2d line = ldlt_line.solve(r.head<2>());
        const double slope_se = std::sqrt(ldlt_line.solve(Eigen::Vector2d::UnitY()).y());
        out->curvature_px2_per_mm2 = c.z();
        out->curvature_z = c.z() / c2_se;
        // Never further than two probe steps beyond what was measured, nor outside the range.
        const double step_lo = std::max(params.lo_mm, lo_seen - 2 * params.probe_mm);
        const double step_hi = std::min(params.hi_mm, hi_seen + 2 * params.probe_mm);
        double next = 0;
        bool at_vertex = false; // next is the parabola's vertex, inside the range
        if (out->curvature_z >= params.min_curvature_z) {
            const double vertex = params.start_mm - c.y() / (2.0 * c.z());
            next = std::clamp(vertex, step_lo, step_hi);
            out->beyond_range = vertex < params.lo_mm || vertex > params.hi_mm;
            at_vertex = next == vertex;
        } else if (std::abs(line.y()) >= kOcaDirectionZ * slope_se) {
            // All samples on one side of the vertex: downhill as far as allowed (a wrong direction costs
            // one sweep, and the next fit spans more).
            next = line.y() < 0 ? step_hi : step_lo;
            out->beyond_range = next == (line.y() < 0 ? params.hi_mm : params.lo_mm);
        } else if (const auto best = std::min_element(out->samples.begin(), out->samples.end(),
                       [](const OcaSample& a, const OcaSample& b) { return a.score_px2 < b.score_px2; });
                   std::any_of(out->samples.begin(), out->samples.end(),
                       [&](const OcaSample& m) { return m.score_px2 >= params.min_curvature_z * m.score_se_px2; })) {
            // Parallax is there but its trend is not yet clear: on past the least-parallax sample, away
            // from the others (towards the larger room when it lies in their middle).
            const double mean = sx_mean(out->samples);
            const bool up = best->position_mm > mean ||
                (best->position_mm == mean && params.hi_mm - best->position_mm >= best->position_mm - params.lo_mm);
            next = up ? step_hi : step_lo;
            out->beyond_range = false;
        } else {
            *why = "optical-centre search: the parallax does not change with the lens position (curvature " +
                std::to_string(c.z()) + " +- " + std::to_string(c2_se) + " px^2/mm^2, slope " +
                std::to_string(line.y()) + " +- " + std::to_string(slope_se) +
                " px^2/mm): the scene needs objects near and far, or a larger probe step";
            return false;
        }
        out->position_mm = next;
        const bool measured = std::any_of(
            out->samples.begin(), out->samples.end(), [&](const OcaSample& m) { return m.position_mm == next; });
        if (std::abs(next - last) <= params.tolerance_mm || (measured && out->beyond_range)) { // false while NaN
            out->converged = at_vertex && std::abs(next - last) <= params.tolerance_mm;
            return true;
        }
        if (static_cast<int>(out->samples.size()) >= params.max_sweeps) {
            return true; // out of sweeps: the latest vertex, not converged
        }
        if (!sample_at(next)) {
            return false;
        }
        last = next;
    }
}

} // namespace ocellus::calib
