// SPDX-License-Identifier: BSD-3-Clause
#pragma once
/// @file
/// Radius outlier removal: remove the points with fewer than `min_neighbors` other points within
/// `radius`. Matches pcl::RadiusOutlierRemoval (pcl/filters/radius_outlier_removal.h).

#include "pointkit/core/point_cloud.hpp"
#include "pointkit/filters/outlier_result.hpp"
#include "pointkit/search/kdtree.hpp"

namespace pointkit {

/// Parameters of radius_outlier_removal().
struct RadiusOutlierParams {
    float radius = 0.05f;   ///< neighbourhood radius [m] (setRadiusSearch); > 0
    int min_neighbors = 2;  ///< other points required within radius (setMinNeighborsInRadius); >= 0
    bool negative = false;  ///< keep the outliers instead
    int threads = 0;        ///< 0 = default thread count; never changes the result
};

/// A finite point is kept when at least `min_neighbors` points other than itself lie within
/// `radius` (distance <= radius). This is PCL's convention: PCL counts the query point among its
/// neighbours and keeps it when the count exceeds min_neighbors. Non-finite points are neither
/// kept nor removed. `tree` must have been built over `cloud`. Throws InvalidArgument for
/// radius <= 0 or non-finite, min_neighbors < 0, or a tree of another cloud.
[[nodiscard]] OutlierResult radius_outlier_removal(const PointCloud& cloud, const KdTree& tree,
                                                   const RadiusOutlierParams& params = {});

/// As above, building a k-d tree over `cloud`.
[[nodiscard]] OutlierResult radius_outlier_removal(const PointCloud& cloud,
                                                   const RadiusOutlierParams& params = {});

}  // namespace pointkit
