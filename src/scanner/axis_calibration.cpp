// SPDX-License-Identifier: BSD-3-Clause
#include "pointkit/scanner/axis_calibration.hpp"

#include <algorithm>
#include <cmath>
#include <numbers>
#include <vector>

#include <fmt/core.h>
#include <Eigen/Dense>
#include <Eigen/Geometry>

#include "pointkit/core/error.hpp"
#include "pointkit/search/kdtree.hpp"
#include "pointkit/segmentation/euclidean_cluster_extraction.hpp"
#include "pointkit/segmentation/sac_plane.hpp"

namespace pointkit {
namespace {

struct Circle {
    Eigen::Vector2d centre = Eigen::Vector2d::Zero();
    double radius = 0.0;
};

/// Algebraic (Kåsa) fit, then Gauss-Newton on the geometric distance.
Circle fit_circle(const std::vector<Eigen::Vector2d>& pts) {
    Eigen::MatrixXd a(static_cast<Eigen::Index>(pts.size()), 3);
    Eigen::VectorXd b(static_cast<Eigen::Index>(pts.size()));
    for (std::size_t i = 0; i < pts.size(); ++i) {
        const auto r = static_cast<Eigen::Index>(i);
        a(r, 0) = pts[i].x();
        a(r, 1) = pts[i].y();
        a(r, 2) = 1.0;
        b(r) = pts[i].squaredNorm();
    }
    const Eigen::Vector3d x = a.colPivHouseholderQr().solve(b);
    Circle c;
    c.centre = 0.5 * x.head<2>();
    c.radius = std::sqrt(std::max(0.0, x(2) + c.centre.squaredNorm()));
    for (int it = 0; it < 20; ++it) {
        Eigen::Matrix3d jtj = Eigen::Matrix3d::Zero();
        Eigen::Vector3d jtr = Eigen::Vector3d::Zero();
        for (const auto& p : pts) {
            const Eigen::Vector2d d = p - c.centre;
            const double n = d.norm();
            if (n < 1e-12) continue;
            const double res = n - c.radius;
            const Eigen::Vector3d j(-d.x() / n, -d.y() / n, -1.0);
            jtj += j * j.transpose();
            jtr += j * res;
        }
        const Eigen::Vector3d step = jtj.ldlt().solve(-jtr);
        c.centre += step.head<2>();
        c.radius += step(2);
        if (step.norm() < 1e-10) break;
    }
    return c;
}

}  // namespace

AxisCalibration calibrate_turntable_axis(std::span<const PointCloud> frames,
                                         const AxisCalibrationParams& params) {
    if (!(params.up_hint.norm() > 0.0f) || !params.up_hint.allFinite())
        throw InvalidArgument("axis calibration: up_hint must be a non-zero vector");
    if (!(params.max_tilt_degrees > 0.0f && params.max_tilt_degrees < 90.0f))
        throw InvalidArgument("axis calibration: max_tilt_degrees " +
                              std::to_string(params.max_tilt_degrees) + " must be in (0, 90)");
    if (!(params.plane_threshold > 0.0f) || !(params.cluster_tolerance > 0.0f))
        throw InvalidArgument(
            "axis calibration: plane_threshold and cluster_tolerance must be > 0");
    if (params.rim_bins < 8) throw InvalidArgument("axis calibration: rim_bins must be >= 8");
    if (frames.empty()) throw InvalidArgument("axis calibration: no frames");

    PointCloud merged;
    for (const auto& f : frames)
        for (const auto& p : f.positions)
            if (p.allFinite()) merged.positions.push_back(p);
    merged.width = static_cast<uint32_t>(merged.positions.size());
    merged.height = 1;
    if (merged.positions.size() < static_cast<std::size_t>(params.min_plane_points))
        throw InvalidArgument("axis calibration: only " + std::to_string(merged.size()) +
                              " finite points in the frames");
    const Eigen::Vector3f up = params.up_hint.normalized();
    const float cos_tilt = std::cos(params.max_tilt_degrees * std::numbers::pi_v<float> / 180.0f);

    // Planes one after the other; the table top is the highest near-horizontal one.
    Indices remaining(merged.size());
    for (std::size_t i = 0; i < remaining.size(); ++i) remaining[i] = static_cast<int>(i);
    SacParams sac;
    sac.distance_threshold = params.plane_threshold;
    sac.seed = params.seed;
    sac.threads = params.threads;
    bool found = false;
    Eigen::Vector4f best_plane = Eigen::Vector4f::Zero();
    Indices best_inliers;
    float best_height = -std::numeric_limits<float>::infinity();
    for (int round = 0;
         round < 5 && remaining.size() >= static_cast<std::size_t>(params.min_plane_points);
         ++round) {
        const SacResult fit = fit_plane(merged, sac, remaining);
        if (!fit.success || fit.inliers.size() < static_cast<std::size_t>(params.min_plane_points))
            break;
        Eigen::Vector4f plane = fit.coefficients.head<4>();
        if (plane.head<3>().dot(up) < 0.0f) plane = -plane;
        if (plane.head<3>().dot(up) >= cos_tilt) {
            // Height of the plane along "up": the signed distance of the origin's projection.
            const float height = -plane(3);
            if (height > best_height) {
                best_height = height;
                best_plane = plane;
                best_inliers = fit.inliers;
                found = true;
            }
        }
        Indices next;
        next.reserve(remaining.size() - fit.inliers.size());
        std::set_difference(remaining.begin(), remaining.end(), fit.inliers.begin(),
                            fit.inliers.end(), std::back_inserter(next));
        remaining.swap(next);
    }
    if (!found)
        throw InvalidArgument(fmt::format(
            "axis calibration: no plane within {} degrees of up ({:.2f}, {:.2f}, {:.2f}) with at "
            "least {} points: is the table in view?",
            params.max_tilt_degrees, up.x(), up.y(), up.z(), params.min_plane_points));

    // The disc: the largest connected part of the plane's inliers.
    const KdTree tree(merged);
    EuclideanClusterParams ec;
    ec.tolerance = params.cluster_tolerance;
    ec.threads = params.threads;
    const ClusterResult clusters = extract_euclidean_clusters(merged, tree, ec, best_inliers);
    const Indices& disc = clusters.clusters.front();

    // Least-squares plane of the disc (PCA), oriented up.
    Eigen::Vector3d mean = Eigen::Vector3d::Zero();
    for (int i : disc) mean += merged.positions[static_cast<std::size_t>(i)].cast<double>();
    mean /= static_cast<double>(disc.size());
    Eigen::Matrix3d cov = Eigen::Matrix3d::Zero();
    for (int i : disc) {
        const Eigen::Vector3d d =
            merged.positions[static_cast<std::size_t>(i)].cast<double>() - mean;
        cov += d * d.transpose();
    }
    const Eigen::SelfAdjointEigenSolver<Eigen::Matrix3d> eig(cov);
    Eigen::Vector3d normal = eig.eigenvectors().col(0);
    if (normal.dot(up.cast<double>()) < 0.0) normal = -normal;
    double plane_ss = 0.0;
    for (int i : disc)
        plane_ss += std::pow(
            normal.dot(merged.positions[static_cast<std::size_t>(i)].cast<double>() - mean), 2);
    const Eigen::Vector3d u = normal.unitOrthogonal();
    const Eigen::Vector3d v = normal.cross(u);
    std::vector<Eigen::Vector2d> flat;
    flat.reserve(disc.size());
    for (int i : disc) {
        const Eigen::Vector3d d =
            merged.positions[static_cast<std::size_t>(i)].cast<double>() - mean;
        flat.emplace_back(d.dot(u), d.dot(v));
    }

    // Rim samples: the farthest point per angular bin around the current centre; a load hides
    // part of the rim, so bins whose farthest point is well inside the circle are dropped, and
    // the circle is refitted until the kept bins settle.
    Circle circle = fit_circle(flat);
    std::vector<Eigen::Vector2d> rim;
    const int bins = params.rim_bins;
    for (int round = 0; round < 5; ++round) {
        std::vector<int> far(static_cast<std::size_t>(bins), -1);
        std::vector<double> far_r(static_cast<std::size_t>(bins), -1.0);
        for (std::size_t i = 0; i < flat.size(); ++i) {
            const Eigen::Vector2d d = flat[i] - circle.centre;
            const double ang = std::atan2(d.y(), d.x()) + std::numbers::pi;
            const auto b =
                std::min(bins - 1, static_cast<int>(ang / (2 * std::numbers::pi) * bins));
            if (d.norm() > far_r[static_cast<std::size_t>(b)]) {
                far_r[static_cast<std::size_t>(b)] = d.norm();
                far[static_cast<std::size_t>(b)] = static_cast<int>(i);
            }
        }
        std::vector<double> radii;
        for (double r : far_r)
            if (r > 0.0) radii.push_back(r);
        std::nth_element(radii.begin(), radii.begin() + static_cast<long>(radii.size() / 2),
                         radii.end());
        const double median = radii[radii.size() / 2];
        const double keep = std::max(3.0 * params.max_rim_rms, 0.02 * median);
        rim.clear();
        for (int b = 0; b < bins; ++b)
            if (far[static_cast<std::size_t>(b)] >= 0 &&
                std::abs(far_r[static_cast<std::size_t>(b)] - median) <= keep)
                rim.push_back(flat[static_cast<std::size_t>(far[static_cast<std::size_t>(b)])]);
        if (rim.size() < 8) break;
        const Circle next = fit_circle(rim);
        const bool settled = (next.centre - circle.centre).norm() < 1e-6;
        circle = next;
        if (settled) break;
    }
    if (rim.size() < 8)
        throw InvalidArgument("axis calibration: the table's rim is not visible (" +
                              std::to_string(rim.size()) + " rim samples)");
    double rim_ss = 0.0;
    for (const auto& p : rim) rim_ss += std::pow((p - circle.centre).norm() - circle.radius, 2);

    AxisCalibration out;
    out.direction = normal.cast<float>();
    out.origin = (mean + circle.centre.x() * u + circle.centre.y() * v).cast<float>();
    out.table_radius = static_cast<float>(circle.radius);
    out.plane_rms = static_cast<float>(std::sqrt(plane_ss / static_cast<double>(disc.size())));
    out.rim_rms = static_cast<float>(std::sqrt(rim_ss / static_cast<double>(rim.size())));
    out.rim_coverage = static_cast<float>(rim.size()) / static_cast<float>(bins);
    out.table_points = disc.size();
    std::string failed;
    if (out.plane_rms > params.max_plane_rms) failed += " plane_rms";
    if (out.rim_rms > params.max_rim_rms) failed += " rim_rms";
    if (out.rim_coverage < params.min_rim_coverage) failed += " rim_coverage";
    out.passed = failed.empty();
    out.summary = fmt::format(
        "axis through ({:.4f}, {:.4f}, {:.4f}) along ({:.4f}, {:.4f}, {:.4f}); table radius {:.1f} "
        "mm, "
        "plane rms {:.2f} mm, rim rms {:.2f} mm, rim coverage {:.0f}% ({} points): {}",
        out.origin.x(), out.origin.y(), out.origin.z(), out.direction.x(), out.direction.y(),
        out.direction.z(), 1e3 * out.table_radius, 1e3 * out.plane_rms, 1e3 * out.rim_rms,
        100.0f * out.rim_coverage, out.table_points, out.passed ? "pass" : "FAIL:" + failed);
    return out;
}

Eigen::Isometry3f turntable_motion(const AxisCalibration& axis, double radians) {
    const Eigen::AngleAxisf r(static_cast<float>(radians), axis.direction.normalized());
    Eigen::Isometry3f t = Eigen::Isometry3f::Identity();
    t.linear() = r.toRotationMatrix();
    t.translation() = axis.origin - r * axis.origin;
    return t;
}

}  // namespace pointkit
