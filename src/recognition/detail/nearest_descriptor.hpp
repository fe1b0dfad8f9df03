// SPDX-License-Identifier: BSD-3-Clause
#pragma once
// Nearest model descriptor of every scene descriptor, exactly as match_features(k = 1) but by
// blocks of a matrix product: for high-dimensional descriptors (SHOT: 352 values) an exact k-d
// tree visits most leaves, so brute force through GEMM is several times faster.

#include <vector>

#include "pointkit/core/descriptors.hpp"

namespace pointkit::detail {

struct NearestDescriptor {
    std::vector<int> index;      ///< nearest reference row per query row; -1 when none / invalid
    std::vector<float> sq_dist;  ///< its squared distance (+inf when none)
};

/// For each valid row of `queries`, the valid row of `reference` at the smallest squared L2
/// distance, the lower index on ties. Candidates are found from |q|^2 + |r|^2 - 2 q.r (one GEMM
/// per block of queries) and every candidate within a rounding margin of the smallest is
/// re-measured with match_features' own arithmetic (a float sum of squared differences in
/// order), so the result is match_features' result. Identical for any thread count.
[[nodiscard]] NearestDescriptor nearest_descriptor(const Descriptors& queries,
                                                   const Descriptors& reference, int threads);

}  // namespace pointkit::detail
