// SPDX-License-Identifier: BSD-3-Clause
#include "pointkit/keypoints/uniform_keypoints.hpp"

#include <algorithm>
#include <cmath>
#include <cstdint>
#include <limits>
#include <string>
#include <utility>
#include <vector>

#include "pointkit/core/error.hpp"
#include "pointkit/core/parallel.hpp"

namespace pointkit {

namespace {

/// PCL 1.13 compares (p - c).squaredNorm() on 4-vectors whose fourth coordinates are 1 (the
/// point) and 0 (the centre); Eigen's SSE reduction adds (x^2 + z^2) + (y^2 + 1). The constant 1
/// swallows the low bits of small distances, so many near-ties exist only in this arithmetic,
/// and reproducing it is what makes the kept set PCL's (filters' uniform_sampling does the same).
float pcl_center_distance(const Eigen::Vector3f& p, const Eigen::Vector3f& c) {
    const float dx = p.x() - c.x();
    const float dy = p.y() - c.y();
    const float dz = p.z() - c.z();
    const float xz = dx * dx + dz * dz;
    const float y1 = dy * dy + 1.0f;
    return xz + y1;
}

}  // namespace

Indices uniform_keypoints(const PointCloud& cloud, const UniformKeypointParams& params) {
    if (!(params.radius > 0.0f && std::isfinite(params.radius))) {
        throw InvalidArgument("uniform_keypoints: radius must be finite and > 0, got " +
                              std::to_string(params.radius));
    }
    cloud.validate();
    const Bounds bounds = compute_bounds(cloud);
    if (bounds.empty()) return {};
    // PCL's lattice: ijk = floor(p * (1 / leaf)) in float, centre (ijk + 0.5) * leaf.
    const float inverse_leaf = 1.0f / params.radius;
    auto cell = [&](const Eigen::Vector3f& p) {
        return Eigen::Array3i(static_cast<int>(std::floor(p.x() * inverse_leaf)),
                              static_cast<int>(std::floor(p.y() * inverse_leaf)),
                              static_cast<int>(std::floor(p.z() * inverse_leaf)));
    };
    const Eigen::Array3i min_b = cell(bounds.min);
    const Eigen::Array3i max_b = cell(bounds.max);
    const Eigen::Array3<int64_t> div = (max_b - min_b).cast<int64_t>() + 1;
    const double voxels =
        static_cast<double>(div.x()) * static_cast<double>(div.y()) * static_cast<double>(div.z());
    if (!(voxels < 9.0e18)) {
        throw InvalidArgument("uniform_keypoints: radius " + std::to_string(params.radius) +
                              " gives a voxel lattice too large to index");
    }

    const std::size_t n = cloud.size();
    std::vector<std::pair<int64_t, int>> keyed;
    keyed.reserve(n);
    for (std::size_t i = 0; i < n; ++i) {
        const Eigen::Vector3f& p = cloud.positions[i];
        if (!is_finite(p)) continue;
        const Eigen::Array3<int64_t> c = (cell(p) - min_b).cast<int64_t>();
        keyed.emplace_back(c.x() + div.x() * (c.y() + div.y() * c.z()), static_cast<int>(i));
    }
    // By voxel, then by index: within a voxel the first of equals is the lowest index, as PCL.
    std::sort(keyed.begin(), keyed.end());
    std::vector<std::size_t> starts;
    for (std::size_t b = 0; b < keyed.size(); ++b)
        if (b == 0 || keyed[b].first != keyed[b - 1].first) starts.push_back(b);
    starts.push_back(keyed.size());

    const std::size_t occupied = starts.size() - 1;
    Indices kept(occupied);
    const float leaf = params.radius;
    parallel_for(0, static_cast<int64_t>(occupied),
                 [&](int64_t v) {
                     const std::size_t b = starts[static_cast<std::size_t>(v)];
                     const std::size_t e = starts[static_cast<std::size_t>(v) + 1];
                     int best = keyed[b].second;
                     if (e - b > 1) {
                         const Eigen::Vector3f& p0 =
                             cloud.positions[static_cast<std::size_t>(best)];
                         const Eigen::Array3i ijk = cell(p0);
                         const Eigen::Vector3f center((static_cast<float>(ijk.x()) + 0.5f) * leaf,
                                                      (static_cast<float>(ijk.y()) + 0.5f) * leaf,
                                                      (static_cast<float>(ijk.z()) + 0.5f) * leaf);
                         float best_d = pcl_center_distance(p0, center);
                         for (std::size_t m = b + 1; m < e; ++m) {
                             const int i = keyed[m].second;
                             const float d = pcl_center_distance(
                                 cloud.positions[static_cast<std::size_t>(i)], center);
                             if (d < best_d) {
                                 best_d = d;
                                 best = i;
                             }
                         }
                     }
                     kept[static_cast<std::size_t>(v)] = best;
                 },
                 {.threads = params.threads, .grain = 1024});
    std::sort(kept.begin(), kept.end());
    return kept;
}

}  // namespace pointkit
