// SPDX-License-Identifier: BSD-3-Clause
#pragma once
/// @file
/// Input checks shared by the local descriptors and frames: each throws InvalidArgument with a
/// one-line message that starts with the function's name.

#include <cmath>
#include <cstddef>
#include <span>
#include <string>

#include "pointkit/core/error.hpp"
#include "pointkit/core/point_cloud.hpp"
#include "pointkit/search/kdtree.hpp"

namespace pointkit::detail {

/// Unless `value` is finite and > 0 (or == 0 when `zero_ok`): "<fn>: <name> must be ...".
inline void check_radius(const std::string& fn, const char* name, float value, bool zero_ok) {
    if (!(std::isfinite(value) && (value > 0.0f || (zero_ok && value == 0.0f))))
        throw InvalidArgument(fn + ": " + name + " must be finite and " +
                              (zero_ok ? ">= 0" : "> 0") + ", got " + std::to_string(value));
}

/// Unless the (non-empty) cloud has normals when `needs_normals`, `tree` is over `cloud` and
/// every query index is a point of it.
inline void check_search_input(const std::string& fn, const PointCloud& cloud, const KdTree& tree,
                               std::span<const int> queries, bool needs_normals) {
    if (needs_normals && !cloud.empty() && !cloud.has_normals())
        throw InvalidArgument(fn + ": the cloud has no normals");
    if (tree.source_size() != cloud.size())
        throw InvalidArgument(fn + ": the k-d tree is over " + std::to_string(tree.source_size()) +
                              " points, the cloud has " + std::to_string(cloud.size()));
    for (const int q : queries)
        if (q < 0 || static_cast<std::size_t>(q) >= cloud.size())
            throw InvalidArgument(fn + ": query index " + std::to_string(q) + " out of range for " +
                                  std::to_string(cloud.size()) + " points");
}

}  // namespace pointkit::detail
