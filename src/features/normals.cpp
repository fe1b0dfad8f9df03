// SPDX-License-Identifier: BSD-3-Clause
#include "pointkit/features/normals.hpp"

#include <cmath>
#include <limits>
#include <string>

#include "core/detail/symmetric_eigen3.hpp"
#include "pointkit/core/error.hpp"
#include "pointkit/core/parallel.hpp"

namespace pointkit {

namespace {

constexpr float kNaN = std::numeric_limits<float>::quiet_NaN();
/// Fewest neighbours that define a plane (PCL's computePointNormal rule).
constexpr int kMinNeighbors = 3;
/// Queries handed to a thread at a time: each costs a whole neighbourhood search.
constexpr int64_t kGrain = 64;

void validate(const NormalParams& params) {
    const bool by_radius = params.radius != 0.0f;
    const bool by_k = params.k != 0;
    if (by_radius == by_k) {
        throw InvalidArgument("compute_normals: set exactly one of radius and k (radius = " +
                              std::to_string(params.radius) + ", k = " + std::to_string(params.k) +
                              ")");
    }
    if (by_radius && !(params.radius > 0.0f && std::isfinite(params.radius))) {
        throw InvalidArgument("compute_normals: radius must be finite and > 0, got " +
                              std::to_string(params.radius));
    }
    if (by_k && params.k < kMinNeighbors) {
        throw InvalidArgument("compute_normals: k must be >= 3 (a plane needs 3 points), got " +
                              std::to_string(params.k));
    }
    if (params.viewpoint && !is_finite(*params.viewpoint)) {
        throw InvalidArgument("compute_normals: viewpoint must be finite");
    }
}

}  // namespace

NormalResult compute_normals(const PointCloud& cloud, const KdTree& surface_tree,
                             const NormalParams& params, std::span<const int> queries) {
    validate(params);
    const auto n_cloud = static_cast<int64_t>(cloud.size());
    for (const int q : queries) {
        if (q < 0 || q >= n_cloud) {
            throw InvalidArgument("compute_normals: query index " + std::to_string(q) +
                                  " out of range for " + std::to_string(n_cloud) + " points");
        }
    }
    const bool all = queries.empty();
    const int64_t n = all ? n_cloud : static_cast<int64_t>(queries.size());

    NormalResult result;
    result.viewpoint = params.viewpoint.value_or(cloud.sensor_origin);
    result.normals.assign(static_cast<std::size_t>(n), Eigen::Vector3f::Constant(kNaN));
    result.curvatures.assign(static_cast<std::size_t>(n), kNaN);
    const Eigen::Vector3d vp = result.viewpoint.cast<double>();
    const bool by_radius = params.radius != 0.0f;

    parallel_for(0, n,
                 [&](int64_t row) {
                     const std::size_t slot = static_cast<std::size_t>(row);
                     const std::size_t index = all ? slot : static_cast<std::size_t>(queries[slot]);
                     const Eigen::Vector3f& p = cloud.positions[index];
                     if (!is_finite(p)) return;
                     const NeighborhoodMoments m =
                         by_radius ? surface_tree.radius_moments(p, params.radius)
                                   : surface_tree.knn_moments(p, params.k);
                     if (m.count < kMinNeighbors) return;
                     const Eigen::Matrix3d cov = m.covariance();
                     const detail::SmallestEigen e = detail::smallest_eigen(cov);
                     // Surface variation (Pauly et al. 2002; PCL's solvePlaneParameters):
                     // l0 / (l0 + l1 + l2), with the trace standing for the eigenvalue sum.
                     const double trace = cov.trace();
                     result.curvatures[slot] =
                         trace != 0.0 ? static_cast<float>(std::abs(e.value / trace)) : 0.0f;
                     if (!e.defined) return;
                     Eigen::Vector3d normal = e.vector;
                     if ((vp - p.cast<double>()).dot(normal) < 0.0) normal = -normal;
                     result.normals[slot] = normal.cast<float>();
                 },
                 {.threads = params.threads,
                  .grain = kGrain,
                  .progress = params.progress,
                  .stage = "normals"});

    for (const auto& v : result.normals) result.invalid += is_finite(v) ? 0 : 1;
    return result;
}

PointCloud with_normals(const PointCloud& cloud, const NormalParams& params) {
    validate(params);
    const KdTree tree(cloud);
    NormalResult r = compute_normals(cloud, tree, params);
    PointCloud out = cloud;
    out.normals = std::move(r.normals);
    out.curvatures = std::move(r.curvatures);
    return out;
}

void flip_normals_towards_viewpoint(std::span<const Eigen::Vector3f> points,
                                    std::span<Eigen::Vector3f> normals,
                                    const Eigen::Vector3f& viewpoint) {
    if (points.size() != normals.size()) {
        throw InvalidArgument("flip_normals_towards_viewpoint: " + std::to_string(points.size()) +
                              " points but " + std::to_string(normals.size()) + " normals");
    }
    for (std::size_t i = 0; i < points.size(); ++i) {
        Eigen::Vector3f& nrm = normals[i];
        if (!is_finite(nrm) || !is_finite(points[i])) continue;
        if ((viewpoint - points[i]).dot(nrm) < 0.0f) nrm = -nrm;
    }
}

void flip_normals_towards_viewpoint(PointCloud& cloud, std::optional<Eigen::Vector3f> viewpoint) {
    if (!cloud.has_normals()) {
        throw InvalidArgument("flip_normals_towards_viewpoint: the cloud has no normals");
    }
    flip_normals_towards_viewpoint(cloud.positions, cloud.normals,
                                   viewpoint.value_or(cloud.sensor_origin));
}

}  // namespace pointkit
