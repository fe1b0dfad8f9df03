// SPDX-License-Identifier: BSD-3-Clause
#pragma once
/// @file
/// Nearest neighbours in descriptor space: the feature correspondences of global alignment and
/// recognition (as pcl::KdTreeFLANN<FeatureT>::nearestKSearch with its default exact index).

#include <span>
#include <vector>

#include "pointkit/core/descriptors.hpp"

namespace pointkit {

/// The k nearest reference rows of every query row, row-major: entries [q*k, (q+1)*k) belong to
/// query row q, nearest first. Missing entries (an invalid query row, or fewer valid reference
/// rows than k) have index -1 and distance +inf.
struct FeatureMatches {
    int k = 1;
    std::vector<int> indices;         ///< reference row indices
    std::vector<float> sq_distances;  ///< squared L2 distances in descriptor space
    [[nodiscard]] std::size_t num_queries() const {
        return k > 0 ? indices.size() / static_cast<std::size_t>(k) : 0;
    }
    [[nodiscard]] std::span<const int> neighbors(std::size_t q) const {
        return {indices.data() + q * static_cast<std::size_t>(k), static_cast<std::size_t>(k)};
    }
    [[nodiscard]] std::span<const float> distances(std::size_t q) const {
        return {sq_distances.data() + q * static_cast<std::size_t>(k), static_cast<std::size_t>(k)};
    }
};

/// For every row of `queries`, its k nearest valid rows of `reference` by squared Euclidean
/// distance, exactly (a k-d tree over the valid reference rows; ties broken by row index).
/// Invalid (NaN) rows are never matched and never matched to. Identical for any thread count.
/// @throws InvalidArgument when k < 1 or the dimensions differ (and both are non-empty).
[[nodiscard]] FeatureMatches match_features(const Descriptors& queries,
                                            const Descriptors& reference, int k = 1,
                                            int threads = 0);

}  // namespace pointkit
