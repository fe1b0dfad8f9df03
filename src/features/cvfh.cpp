// SPDX-License-Identifier: BSD-3-Clause
#include "pointkit/features/cvfh.hpp"

#include <algorithm>
#include <cmath>
#include <cstdint>
#include <numbers>
#include <string>
#include <unordered_map>
#include <utility>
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
    // symmetric, so each region is a connected component of the graph "closer than
    // cluster_tolerance (the radius search's float test) and acos(n_a . n_b) < eps_angle"
    // whatever the visiting order. The edges come from a voxel grid of edge >= the tolerance,
    // each unordered pair of points in the same or adjacent voxels tested once, into a
    // union-find; this is the set PCL's radius searches would find, without a search per point.
    const std::size_t n = s.filtered.size();
    const auto& nrm = s.filtered_cloud.normals;
    const auto& pos = s.filtered_cloud.positions;
    const double cos_eps = std::cos(static_cast<double>(params.eps_angle));
    // acos is monotone; beyond 1e-9 of cos(eps) the comparison cannot change. With eps >= pi
    // every finite pair joins.
    const bool all = params.eps_angle >= std::numbers::pi;
    const double cos_hi = all ? -2.0 : cos_eps + 1e-9;
    const double cos_lo = all ? -2.0 : cos_eps - 1e-9;
    const float tol = params.cluster_tolerance;
    const float tol2 = tol * tol;
    // Voxels of edge h slightly above the tolerance, indexed in double: a pair closer than the
    // tolerance along an axis is then never more than one voxel apart.
    const double inv_h = 1.0 / (static_cast<double>(tol) * (1.0 + 1e-6));
    const auto voxel = [inv_h](float v) { return std::floor(static_cast<double>(v) * inv_h); };
    constexpr int64_t kOff = int64_t{1} << 20;
    constexpr double kLimit = static_cast<double>(kOff - 2);
    const auto key_of = [](double x, double y, double z) {
        return ((static_cast<int64_t>(x) + kOff) << 42) | ((static_cast<int64_t>(y) + kOff) << 21) |
               (static_cast<int64_t>(z) + kOff);
    };
    std::vector<std::pair<int64_t, int>> keyed(n);
    bool fits = true;
    for (std::size_t i = 0; i < n && fits; ++i) {
        const double x = voxel(pos[i].x()), y = voxel(pos[i].y()), z = voxel(pos[i].z());
        fits = std::fabs(x) < kLimit && std::fabs(y) < kLimit && std::fabs(z) < kLimit;
        if (fits) keyed[i] = {key_of(x, y, z), static_cast<int>(i)};
    }
    std::vector<int> parent(n);
    for (std::size_t i = 0; i < n; ++i) parent[i] = static_cast<int>(i);
    const auto find = [&parent](int a) {
        while (parent[static_cast<std::size_t>(a)] != a) {
            const int up = parent[static_cast<std::size_t>(parent[static_cast<std::size_t>(a)])];
            parent[static_cast<std::size_t>(a)] = up;
            a = up;
        }
        return a;
    };
    const auto try_join = [&](int a, int b) {
        const auto ua = static_cast<std::size_t>(a);
        const auto ub = static_cast<std::size_t>(b);
        const float dx = pos[ua].x() - pos[ub].x();
        const float dy = pos[ua].y() - pos[ub].y();
        const float dz = pos[ua].z() - pos[ub].z();
        float d2 = dx * dx;
        d2 += dy * dy;
        d2 += dz * dz;
        if (!(d2 < tol2)) return;
        int ra = find(a);
        int rb = find(b);
        if (ra == rb) return;
        // A point without a new normal joins nothing (PCL would make it a region of one).
        const double dot = dot3(nrm[ua], nrm[ub]);
        // acos(dot) < eps_angle, with acos evaluated only near the boundary (NaN: false).
        const bool joins = dot > cos_hi   ? true
                           : dot < cos_lo ? false
                                          : std::acos(dot) < params.eps_angle;
        if (!joins) return;
        if (ra > rb) std::swap(ra, rb);
        parent[static_cast<std::size_t>(rb)] = ra;
    };
    if (fits) {
        std::sort(keyed.begin(), keyed.end());
        // Runs of equal keys are the occupied voxels.
        std::vector<std::size_t> first;
        std::unordered_map<int64_t, std::size_t> run_of;
        for (std::size_t k = 0; k < n; ++k) {
            if (k == 0 || keyed[k].first != keyed[k - 1].first) {
                run_of.emplace(keyed[k].first, first.size());
                first.push_back(k);
            }
        }
        first.push_back(n);
        for (std::size_t r = 0; r + 1 < first.size(); ++r) {
            const std::size_t a0 = first[r], a1 = first[r + 1];
            for (std::size_t i = a0; i < a1; ++i)
                for (std::size_t j = i + 1; j < a1; ++j) try_join(keyed[i].second, keyed[j].second);
            // The 13 neighbour voxels after this one (the other 13 see this one).
            const int64_t key = keyed[a0].first;
            for (int d = 14; d < 27; ++d) {
                const int64_t dz = d % 3 - 1, dy = d / 3 % 3 - 1, dx = d / 9 - 1;
                const auto it =
                    run_of.find(key + dx * (int64_t{1} << 42) + dy * (int64_t{1} << 21) + dz);
                if (it == run_of.end()) continue;
                const std::size_t b0 = first[it->second], b1 = first[it->second + 1];
                for (std::size_t i = a0; i < a1; ++i)
                    for (std::size_t j = b0; j < b1; ++j)
                        try_join(keyed[i].second, keyed[j].second);
            }
        }
    } else {
        // Coordinates beyond the packed key range (kilometres at millimetre tolerances): the
        // k-d tree gives the same edges.
        Indices nn;
        std::vector<float> d2;
        for (std::size_t i = 0; i < n; ++i) {
            tree.radius(pos[i], tol, nn, d2, {.sorted = false});
            for (const int j : nn)
                if (static_cast<std::size_t>(j) > i) try_join(static_cast<int>(i), j);
        }
    }
    // Components in the order of their smallest point, members ascending; points without a
    // finite new normal form none.
    std::vector<int> region_of(n, -1);
    std::vector<std::vector<int>> regions;
    for (std::size_t i = 0; i < n; ++i) {
        if (!is_finite(nrm[i])) continue;
        const auto root = static_cast<std::size_t>(find(static_cast<int>(i)));
        if (region_of[root] < 0) {
            region_of[root] = static_cast<int>(regions.size());
            regions.emplace_back();
        }
        regions[static_cast<std::size_t>(region_of[root])].push_back(static_cast<int>(i));
    }
    for (auto& region : regions)
        if (region.size() >= static_cast<std::size_t>(params.min_points))
            s.regions.push_back(std::move(region));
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
