// SPDX-License-Identifier: BSD-3-Clause
#include "pointkit/keypoints/iss.hpp"

#include <algorithm>
#include <cmath>
#include <cstdint>
#include <numbers>
#include <string>
#include <vector>

#include <Eigen/Eigenvalues>

#include "detail/checks.hpp"
#include "pointkit/core/error.hpp"
#include "pointkit/core/parallel.hpp"
#include "pointkit/features/normals.hpp"

namespace pointkit {

namespace {

constexpr int64_t kGrain = 256;
constexpr const char* kWho = "detect_iss_keypoints";

/// pcl::BoundaryEstimation::getCoordinateSystemOnPlane on PCL's 4-vector normal (w = 0):
/// v = Eigen's unitOrthogonal of the 4-vector (the generic-size branch: rotate the largest
/// component into the next), u = n x v.
void plane_axes(const Eigen::Vector3f& n, Eigen::Vector3f& u, Eigen::Vector3f& v) {
    // argmax |n_i| over (x, y, z, 0), first on ties, as Eigen's maxCoeff.
    int maxi = 0;
    float best = std::fabs(n.x());
    for (int i = 1; i < 3; ++i) {
        if (std::fabs(n[i]) > best) {
            best = std::fabs(n[i]);
            maxi = i;
        }
    }
    const int sndi = maxi == 0 ? 1 : 0;
    const float invnm = 1.0f / Eigen::Vector2f(n[sndi], n[maxi]).norm();
    v.setZero();
    v[maxi] = -n[sndi] * invnm;
    v[sndi] = n[maxi] * invnm;
    u = n.cross(v);
}

/// pcl::BoundaryEstimation::isBoundaryPoint: the largest angular gap between the neighbours
/// projected on the tangent plane (u, v) exceeds `angle_threshold`.
bool is_boundary_point(const PointCloud& cloud, std::size_t q, const Indices& neighbors,
                       const Eigen::Vector3f& u, const Eigen::Vector3f& v, float angle_threshold,
                       std::vector<float>& angles) {
    if (neighbors.size() < 3) return false;
    const Eigen::Vector3f& p = cloud.positions[q];
    angles.clear();
    for (const int j : neighbors) {
        const Eigen::Vector3f delta = cloud.positions[static_cast<std::size_t>(j)] - p;
        if (delta.isZero(0.0f)) continue;
        angles.push_back(std::atan2(v.dot(delta), u.dot(delta)));
    }
    if (angles.empty()) return false;
    std::sort(angles.begin(), angles.end());
    float max_gap = 0.0f;
    for (std::size_t i = 0; i + 1 < angles.size(); ++i)
        max_gap = std::max(max_gap, angles[i + 1] - angles[i]);
    const float wrap = 2.0f * static_cast<float>(std::numbers::pi) - angles.back() + angles.front();
    max_gap = std::max(max_gap, wrap);
    return max_gap > angle_threshold;
}

/// Points within `border_radius` of a boundary point (pcl::ISSKeypoint3D's border removal).
std::vector<char> border_points(const PointCloud& cloud, const KdTree& tree,
                                const std::vector<Eigen::Vector3f>& normals,
                                const IssParams& params) {
    const std::size_t n = cloud.size();
    const ParallelOptions options{.threads = params.threads, .grain = kGrain};
    std::vector<char> edge(n, 0);
    parallel_for(
        0, static_cast<int64_t>(n),
        [&](int64_t i) {
            const auto index = static_cast<std::size_t>(i);
            if (!is_finite(cloud.positions[index]) || !is_finite(normals[index])) return;
            thread_local Indices nn;
            thread_local std::vector<float> d2;
            thread_local std::vector<float> angles;
            const int found = tree.radius(cloud.positions[index], params.border_radius, nn, d2,
                                          {.sorted = false});
            if (found < params.min_neighbors) return;
            Eigen::Vector3f u;
            Eigen::Vector3f v;
            plane_axes(normals[index], u, v);
            edge[index] =
                is_boundary_point(cloud, index, nn, u, v, params.angle_threshold, angles) ? 1 : 0;
        },
        options);
    std::vector<char> border(n, 0);
    parallel_for(
        0, static_cast<int64_t>(n),
        [&](int64_t i) {
            const auto index = static_cast<std::size_t>(i);
            if (!is_finite(cloud.positions[index])) return;
            thread_local Indices nn;
            thread_local std::vector<float> d2;
            tree.radius(cloud.positions[index], params.border_radius, nn, d2, {.sorted = false});
            for (const int j : nn) {
                if (edge[static_cast<std::size_t>(j)] != 0) {
                    border[index] = 1;
                    return;
                }
            }
        },
        options);
    return border;
}

}  // namespace

KeypointResult detect_iss_keypoints(const PointCloud& cloud, const KdTree& tree,
                                    const IssParams& params) {
    using keypoints_detail::check_positive;
    check_positive(kWho, "salient_radius", params.salient_radius);
    check_positive(kWho, "non_max_radius", params.non_max_radius);
    check_positive(kWho, "gamma_21", params.gamma_21);
    check_positive(kWho, "gamma_32", params.gamma_32);
    if (params.min_neighbors < 1) {
        throw InvalidArgument(std::string(kWho) + ": min_neighbors must be >= 1, got " +
                              std::to_string(params.min_neighbors));
    }
    if (!(params.border_radius >= 0.0f && std::isfinite(params.border_radius))) {
        throw InvalidArgument(std::string(kWho) + ": border_radius must be finite and >= 0, got " +
                              std::to_string(params.border_radius));
    }
    if (!std::isfinite(params.angle_threshold)) {
        throw InvalidArgument(std::string(kWho) + ": angle_threshold must be finite, got " +
                              std::to_string(params.angle_threshold));
    }
    cloud.validate();
    keypoints_detail::check_tree(kWho, cloud, tree);
    const std::size_t n = cloud.size();

    std::vector<char> border;
    if (params.border_radius > 0.0f) {
        if (cloud.has_normals()) {
            border = border_points(cloud, tree, cloud.normals, params);
        } else {
            if (!(params.normal_radius > 0.0f && std::isfinite(params.normal_radius))) {
                throw InvalidArgument(std::string(kWho) +
                                      ": border removal on a cloud without normals needs "
                                      "normal_radius finite and > 0, got " +
                                      std::to_string(params.normal_radius));
            }
            const NormalResult normals = compute_normals(
                cloud, tree, {.radius = params.normal_radius, .threads = params.threads});
            border = border_points(cloud, tree, normals.normals, params);
        }
    }
    const auto is_border = [&](std::size_t i) { return !border.empty() && border[i] != 0; };

    // Smallest eigenvalue l3 of each point's scatter matrix where the ratio tests pass, else 0.
    std::vector<double> third(n, 0.0);
    parallel_for(0, static_cast<int64_t>(n),
                 [&](int64_t i) {
                     const auto index = static_cast<std::size_t>(i);
                     const Eigen::Vector3f& p = cloud.positions[index];
                     if (is_border(index) || !is_finite(p)) return;
                     // The scatter matrix about p itself: exactly the second moment about the
                     // query.
                     const NeighborhoodMoments m = tree.radius_moments(p, params.salient_radius);
                     // Fewer neighbours: PCL's zero matrix, whose 0 / 0 ratios fail both tests.
                     if (m.count < params.min_neighbors) return;
                     const Eigen::SelfAdjointEigenSolver<Eigen::Matrix3d> solver(
                         m.sum_outer, Eigen::EigenvaluesOnly);
                     const Eigen::Vector3d& ev = solver.eigenvalues();  // increasing
                     const double e1 = ev[2];
                     const double e2 = ev[1];
                     const double e3 = ev[0];
                     if (!std::isfinite(e1) || !std::isfinite(e2) || !std::isfinite(e3) || e3 < 0.0)
                         return;
                     if (e2 / e1 < params.gamma_21 && e3 / e2 < params.gamma_32) third[index] = e3;
                 },
                 {.threads = params.threads,
                  .grain = kGrain,
                  .progress = params.progress,
                  .stage = "iss scatter"});

    // Non-maximum suppression over `non_max_radius`.
    std::vector<char> is_max(n, 0);
    std::size_t candidates = 0;
    for (std::size_t i = 0; i < n; ++i)
        if (third[i] > 0.0) ++candidates;
    parallel_for(0, static_cast<int64_t>(n),
                 [&](int64_t i) {
                     const auto index = static_cast<std::size_t>(i);
                     if (!(third[index] > 0.0) || !is_finite(cloud.positions[index])) return;
                     thread_local Indices nn;
                     thread_local std::vector<float> d2;
                     const int found = tree.radius(cloud.positions[index], params.non_max_radius,
                                                   nn, d2, {.sorted = false});
                     if (found < params.min_neighbors) return;
                     for (const int j : nn)
                         if (third[index] < third[static_cast<std::size_t>(j)]) return;
                     is_max[index] = 1;
                 },
                 {.threads = params.threads, .grain = kGrain});

    KeypointResult result;
    result.candidates = candidates;
    for (std::size_t i = 0; i < n; ++i) {
        if (is_max[i] == 0) continue;
        result.indices.push_back(static_cast<int>(i));
        result.positions.push_back(cloud.positions[i]);
        result.responses.push_back(static_cast<float>(third[i]));
    }
    return result;
}

}  // namespace pointkit
