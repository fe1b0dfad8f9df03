// SPDX-License-Identifier: BSD-3-Clause
#pragma once
// The nearest neighbour of a query within a maximum distance, on a KdTree.

#include <cmath>
#include <limits>
#include <vector>

#include "pointkit/search/kdtree.hpp"

namespace pointkit::detail {

/// Nearest point of `tree` to a query, kept only when its squared distance is <= max_distance^2
/// (PCL's CorrespondenceEstimation keeps `distance <= max^2`). Thread-safe (per-call buffers).
class NearestSearch {
  public:
    NearestSearch(const KdTree& tree, float max_distance)
        : tree_(tree),
          max_sq_(static_cast<double>(max_distance) * static_cast<double>(max_distance)),
          bounded_(std::isfinite(max_distance)),
          // The radius search is strict (<); widen it by a relative ulp-scale margin and apply
          // the exact <= test afterwards.
          search_radius_(bounded_ ? max_distance * (1.0f + 1e-5f) + 1e-30f : 0.0f) {}

    /// Index of the nearest point, or -1 when there is none within the maximum distance.
    int nearest(const Eigen::Vector3f& query, float& sq_distance) const {
        thread_local Indices indices;
        thread_local std::vector<float> d2;
        int found = 0;
        if (bounded_) {
            found = tree_.radius(query, search_radius_, indices, d2, {.max_results = 1});
        } else {
            found = tree_.knn(query, 1, indices, d2);
        }
        if (found < 1) return -1;
        if (static_cast<double>(d2[0]) > max_sq_ && bounded_) return -1;
        sq_distance = d2[0];
        return indices[0];
    }

  private:
    const KdTree& tree_;
    double max_sq_;
    bool bounded_;
    float search_radius_;
};

}  // namespace pointkit::detail
