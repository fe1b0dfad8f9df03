// SPDX-License-Identifier: BSD-3-Clause
#pragma once
/// @file
/// Shared pieces of the global (whole-cluster) descriptors: input checks, the cluster's valid
/// points, and the float arithmetic of PCL's Eigen::Vector4f code that parity depends on.

#include <cmath>
#include <cstddef>
#include <span>
#include <string>
#include <vector>

#include "fast_math.hpp"
#include "pointkit/core/error.hpp"
#include "pointkit/core/point_cloud.hpp"

namespace pointkit::detail {

/// Throws InvalidArgument unless the cloud has normals and every index is in range.
inline void validate_cluster_input(const char* function, const PointCloud& cloud,
                                   std::span<const int> indices, bool need_normals = true) {
    const std::string name(function);
    if (need_normals && !cloud.empty() && !cloud.has_normals())
        throw InvalidArgument(name + ": the cloud has no normals");
    for (const int q : indices) {
        if (q < 0 || static_cast<std::size_t>(q) >= cloud.size()) {
            throw InvalidArgument(name + ": index " + std::to_string(q) + " out of range for " +
                                  std::to_string(cloud.size()) + " points");
        }
    }
}

/// The points of the cluster (all points when `indices` is empty) with a finite position and,
/// when `need_normals`, a finite normal, in the given order.
inline std::vector<int> valid_cluster(const PointCloud& cloud, std::span<const int> indices,
                                      bool need_normals = true) {
    std::vector<int> out;
    const std::size_t n = indices.empty() ? cloud.size() : indices.size();
    out.reserve(n);
    for (std::size_t k = 0; k < n; ++k) {
        const int i = indices.empty() ? static_cast<int>(k) : indices[k];
        const auto u = static_cast<std::size_t>(i);
        if (!is_finite(cloud.positions[u])) continue;
        if (need_normals && !is_finite(cloud.normals[u])) continue;
        out.push_back(i);
    }
    return out;
}

/// pcl::compute3DCentroid: float sums in index order, divided by the count.
inline Eigen::Vector3f float_centroid(const PointCloud& cloud, std::span<const int> points) {
    float sx = 0.0f, sy = 0.0f, sz = 0.0f;
    for (const int i : points) {
        const Eigen::Vector3f& p = cloud.positions[static_cast<std::size_t>(i)];
        sx += p.x();
        sy += p.y();
        sz += p.z();
    }
    const auto n = static_cast<float>(points.size());
    return {sx / n, sy / n, sz / n};
}

/// Mean of the normals of `points`, float sums in index order (PCL's VFH normal centroid).
inline Eigen::Vector3f float_normal_mean(const PointCloud& cloud, std::span<const int> points) {
    float sx = 0.0f, sy = 0.0f, sz = 0.0f;
    for (const int i : points) {
        const Eigen::Vector3f& p = cloud.normals[static_cast<std::size_t>(i)];
        sx += p.x();
        sy += p.y();
        sz += p.z();
    }
    const auto n = static_cast<float>(points.size());
    return {sx / n, sy / n, sz / n};
}

}  // namespace pointkit::detail

namespace pointkit::detail {

/// Dot product of two Eigen::Vector3f as Eigen computes it (a0 b0 + (a1 b1 + a2 b2)).
inline float dot3(const Eigen::Vector3f& a, const Eigen::Vector3f& b) {
    return a.x() * b.x() + (a.y() * b.y() + a.z() * b.z());
}

}  // namespace pointkit::detail
