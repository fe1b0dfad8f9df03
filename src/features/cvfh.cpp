// SPDX-License-Identifier: BSD-3-Clause
#include "pointkit/features/cvfh.hpp"

#include <algorithm>
#include <cmath>
#include <cstdint>
#include <numbers>
#include <string>
#include <vector>

#include "detail/cvfh_regions.hpp"
#include "detail/global_common.hpp"
#include "detail/vfh_core.hpp"
#include "pointkit/core/error.hpp"
#include "pointkit/core/parallel.hpp"
#include "pointkit/features/normals.hpp"
#include "pointkit/search/kdtree.hpp"

namespace pointkit {

namespace detail {

void validate_cvfh(const char* function, const PointCloud& cloud, const CvfhParams& params,
                   std::span<const int> indices) {
    validate_cluster_input(function, cloud, indices);
    const std::string name(function);
    if (!cloud.empty() && !cloud.has_curvatures())
        throw InvalidArgument(name + ": the cloud has no curvatures (compute_normals gives them)");
    const auto positive = [&](const char* what, float v) {
        if (!(v > 0.0f && std::isfinite(v)))
            throw InvalidArgument(name + ": " + what + " must be finite and > 0, got " +
                                  std::to_string(v));
    };
    positive("cluster_tolerance", params.cluster_tolerance);
    positive("normal_radius", params.normal_radius);
    positive("eps_angle", params.eps_angle);
    if (std::isnan(params.curvature_threshold))
        throw InvalidArgument(name + ": curvature_threshold is NaN");
    if (params.min_points < 1)
        throw InvalidArgument(name + ": min_points must be >= 1, got " +
                              std::to_string(params.min_points));
}

SmoothRegions smooth_regions(const PointCloud& cloud, std::span<const int> points,
                             const CvfhParams& params) {
    SmoothRegions s;
    for (const int i : points)
        if (!(cloud.curvatures[static_cast<std::size_t>(i)] > params.curvature_threshold))
            s.filtered.push_back(i);
    if (s.filtered.size() < static_cast<std::size_t>(params.min_points)) return s;

    for (const int i : s.filtered)
        s.filtered_cloud.positions.push_back(cloud.positions[static_cast<std::size_t>(i)]);
    s.filtered_cloud.width = static_cast<uint32_t>(s.filtered.size());
    const KdTree tree(s.filtered_cloud);
    // New normals among the low-curvature points, facing the origin (PCL's NormalEstimation on a
    // fresh cloud), one tree for them and for the region growing.
    NormalResult nr = compute_normals(s.filtered_cloud, tree,
                                      {.radius = params.normal_radius,
                                       .viewpoint = Eigen::Vector3f::Zero(),
                                       .threads = params.threads});
    s.filtered_cloud.normals = std::move(nr.normals);

    // Region growing (pcl::CVFHEstimation::extractEuclideanClustersSmooth): the criterion is
    // symmetric, so each region is a connected component whatever the visiting order.
    const std::size_t n = s.filtered.size();
    const auto& nrm = s.filtered_cloud.normals;
    std::vector<char> processed(n, 0);
    const double cos_eps = std::cos(static_cast<double>(params.eps_angle));
    // acos is monotone; beyond 1e-9 of cos(eps) the comparison cannot change. With eps >= pi
    // every finite pair joins.
    const bool all = params.eps_angle >= std::numbers::pi;
    const double cos_hi = all ? -2.0 : cos_eps + 1e-9;
    const double cos_lo = all ? -2.0 : cos_eps - 1e-9;
    Indices nn;
    std::vector<float> d2;
    for (std::size_t i = 0; i < n; ++i) {
        if (processed[i]) continue;
        processed[i] = 1;
        // A point without a new normal joins nothing (PCL would make it a region of one).
        if (!is_finite(nrm[i])) continue;
        std::vector<int> queue{static_cast<int>(i)};
        for (std::size_t q = 0; q < queue.size(); ++q) {
            const auto seed = static_cast<std::size_t>(queue[q]);
            tree.radius(s.filtered_cloud.positions[seed], params.cluster_tolerance, nn, d2,
                        {.sorted = false});
            for (const int j : nn) {
                const auto u = static_cast<std::size_t>(j);
                if (processed[u]) continue;
                const double dot = dot3(nrm[seed], nrm[u]);
                // acos(dot) < eps_angle, with acos evaluated only near the boundary.
                const bool joins = dot > cos_hi   ? true
                                   : dot < cos_lo ? false
                                                  : std::acos(dot) < params.eps_angle;
                if (joins) {
                    processed[u] = 1;
                    queue.push_back(j);
                }
            }
        }
        if (queue.size() >= static_cast<std::size_t>(params.min_points)) {
            std::sort(queue.begin(), queue.end());
            s.regions.push_back(std::move(queue));
        }
    }
    return s;
}

void region_centroid_and_normal(const SmoothRegions& s, std::span<const int> region,
                                Eigen::Vector3f& centroid, Eigen::Vector3f& normal) {
    float px = 0, py = 0, pz = 0, nx = 0, ny = 0, nz = 0;
    for (const int k : region) {
        const auto u = static_cast<std::size_t>(k);
        const Eigen::Vector3f& p = s.filtered_cloud.positions[u];
        const Eigen::Vector3f& q = s.filtered_cloud.normals[u];
        px += p.x();
        py += p.y();
        pz += p.z();
        nx += q.x();
        ny += q.y();
        nz += q.z();
    }
    const auto m = static_cast<float>(region.size());
    centroid = Eigen::Vector3f(px / m, py / m, pz / m);
    Eigen::Vector3f a(nx / m, ny / m, nz / m);
    const float l2 = dot4(a, a);
    if (l2 > 0.0f) {
        const float l = std::sqrt(l2);
        a = Eigen::Vector3f(a.x() / l, a.y() / l, a.z() / l);
    }
    normal = a;
}

}  // namespace detail

CvfhResult compute_cvfh(const PointCloud& cloud, const CvfhParams& params,
                        std::span<const int> indices) {
    detail::validate_cvfh("compute_cvfh", cloud, params, indices);
    CvfhResult result;
    const std::vector<int> points = detail::valid_cluster(cloud, indices);
    if (points.size() < 2) {
        result.descriptors = Descriptors("vfh", kVfhSize, 1);
        result.descriptors.set_invalid(0);
        result.invalid = 1;
        result.centroids.emplace_back(Eigen::Vector3f::Constant(NAN));
        result.normals.emplace_back(Eigen::Vector3f::Constant(NAN));
        result.regions.emplace_back(points.begin(), points.end());
        return result;
    }
    const detail::SmoothRegions s = detail::smooth_regions(cloud, points, params);

    detail::VfhCoreInput base;
    base.viewpoint = Eigen::Vector3f::Zero();
    base.normalize_bins = params.normalize_bins;
    base.normalize_distances = true;
    base.size_component = true;
    base.centroid_w = 0.0f;  // a given centroid

    std::vector<detail::VfhCoreInput> inputs;
    if (!s.regions.empty()) {
        for (const auto& region : s.regions) {
            detail::VfhCoreInput in = base;
            detail::region_centroid_and_normal(s, region, in.centroid, in.normal);
            inputs.push_back(in);
            result.centroids.push_back(in.centroid);
            result.normals.push_back(in.normal);
            Indices r;
            r.reserve(region.size());
            for (const int k : region) r.push_back(s.filtered[static_cast<std::size_t>(k)]);
            result.regions.push_back(std::move(r));
        }
    } else {
        // No smooth region: one VFH about the centroid with the mean normal.
        detail::VfhCoreInput in = base;
        in.centroid = detail::float_centroid(cloud, points);
        in.normal = detail::float_normal_mean(cloud, points);
        inputs.push_back(in);
        result.centroids.push_back(in.centroid);
        Eigen::Vector3f n = in.normal;
        if (n.norm() > 0.0f) n.normalize();
        result.normals.push_back(n);
        result.regions.emplace_back(points.begin(), points.end());
    }
    result.descriptors = Descriptors("vfh", kVfhSize, inputs.size());
    parallel_for(0, static_cast<int64_t>(inputs.size()),
                 [&](int64_t r) {
                     const auto u = static_cast<std::size_t>(r);
                     detail::vfh_core(cloud, points, inputs[u], result.descriptors.row(u));
                 },
                 {.threads = params.threads, .grain = 1});
    return result;
}

}  // namespace pointkit
