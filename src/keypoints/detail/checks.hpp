// SPDX-License-Identifier: BSD-3-Clause
#pragma once
// Parameter checks shared by the key-point detectors.

#include <cmath>
#include <string>

#include "pointkit/core/error.hpp"
#include "pointkit/core/point_cloud.hpp"
#include "pointkit/search/kdtree.hpp"

namespace pointkit::keypoints_detail {

/// Throws InvalidArgument "<who>: <name> must be finite and > 0, got <value>" unless it is.
inline void check_positive(const char* who, const char* name, double value) {
    if (!(value > 0.0 && std::isfinite(value))) {
        throw InvalidArgument(std::string(who) + ": " + name + " must be finite and > 0, got " +
                              std::to_string(value));
    }
}

/// Throws InvalidArgument unless `tree` was built over `cloud`.
inline void check_tree(const char* who, const PointCloud& cloud, const KdTree& tree) {
    if (tree.source_size() != cloud.size()) {
        throw InvalidArgument(std::string(who) + ": the k-d tree is over " +
                              std::to_string(tree.source_size()) + " points, the cloud has " +
                              std::to_string(cloud.size()));
    }
}

}  // namespace pointkit::keypoints_detail
