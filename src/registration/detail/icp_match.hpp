// SPDX-License-Identifier: BSD-3-Clause
#pragma once
// Nearest-neighbour matches of a posed source within a maximum distance, for the multi-view
// pipeline's overlap tests and loop-closure information matrices.

#include <cmath>
#include <vector>

#include <Eigen/Core>
#include <Eigen/Geometry>

#include "pointkit/core/parallel.hpp"
#include "pointkit/core/point_cloud.hpp"
#include "pointkit/search/kdtree.hpp"

namespace pointkit::detail {

/// Matches at pose T: per source point the nearest target index within max_distance, or -1.
inline void icp_match(std::span<const Eigen::Vector3f> source, const KdTree& tree,
                      const Eigen::Isometry3d& T, float max_distance, std::vector<int>& match,
                      std::vector<float>& sq_dist, int threads) {
    const Eigen::Matrix3f R = T.linear().cast<float>();
    const Eigen::Vector3f t = T.translation().cast<float>();
    const float max_sq = max_distance * max_distance;
    match.assign(source.size(), -1);
    sq_dist.assign(source.size(), 0.0f);
    parallel_for(0, static_cast<int64_t>(source.size()),
                 [&](int64_t i) {
                     const Eigen::Vector3f& p = source[static_cast<std::size_t>(i)];
                     if (!is_finite(p)) return;
                     thread_local Indices idx;
                     thread_local std::vector<float> d2;
                     if (tree.knn(R * p + t, 1, idx, d2) == 1 && d2[0] < max_sq) {
                         match[static_cast<std::size_t>(i)] = idx[0];
                         sq_dist[static_cast<std::size_t>(i)] = d2[0];
                     }
                 },
                 {.threads = threads, .grain = 512});
}

}  // namespace pointkit::detail
