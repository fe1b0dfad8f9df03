// SPDX-License-Identifier: BSD-3-Clause
#pragma once
// Nearest model descriptor of every scene descriptor, exactly as match_features(k = 1) but by
// blocks of a matrix product: for high-dimensional descriptors (SHOT: 352 values) an exact k-d
// tree visits most leaves, so brute force through GEMM is several times faster.

#include <cmath>
#include <cstddef>
#include <span>
#include <vector>

#include "pointkit/core/descriptors.hpp"

namespace pointkit::detail {

struct NearestDescriptor {
    std::vector<int> index;      ///< nearest reference row per query row; -1 when none / invalid
    std::vector<float> sq_dist;  ///< its squared distance (+inf when none)
};

/// Rows of descriptors borrowed from elsewhere (a Descriptors or a model library's arrays).
struct DescriptorRows {
    std::span<const float> data;  ///< rows() * dim values, row-major
    int dim = 0;
    [[nodiscard]] std::size_t rows() const {
        return dim > 0 ? data.size() / static_cast<std::size_t>(dim) : 0;
    }
    [[nodiscard]] const float* row(std::size_t i) const {
        return data.data() + i * static_cast<std::size_t>(dim);
    }
    /// Invalid rows are NaN (Descriptors' convention).
    [[nodiscard]] bool is_valid(std::size_t i) const { return std::isfinite(row(i)[0]); }
};

/// For each valid row of `queries`, the valid row of `reference` at the smallest squared L2
/// distance, the lower index on ties. Candidates are found from |q|^2 + |r|^2 - 2 q.r (one GEMM
/// per block of queries) and every candidate within a rounding margin of the smallest is
/// re-measured with match_features' own arithmetic (a float sum of squared differences in
/// order), so the result is match_features' result. Identical for any thread count.
[[nodiscard]] NearestDescriptor nearest_descriptor(const Descriptors& queries,
                                                   const Descriptors& reference, int threads);
/// The same against borrowed reference rows.
[[nodiscard]] NearestDescriptor nearest_descriptor(const Descriptors& queries,
                                                   DescriptorRows reference, int threads);

}  // namespace pointkit::detail
