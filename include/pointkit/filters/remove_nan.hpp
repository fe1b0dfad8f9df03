// SPDX-License-Identifier: BSD-3-Clause
#pragma once
/// @file
/// Removing non-finite points while keeping an index map, and converting between organized and
/// unorganized clouds. Matches pcl::removeNaNFromPointCloud (pcl/filters/filter.h).

#include <cstdint>

#include "pointkit/core/point_cloud.hpp"

namespace pointkit {

/// The finite points of a cloud and where each came from.
struct RemoveNanResult {
    PointCloud cloud;   ///< unorganized, finite positions only, all attributes kept
    Indices index_map;  ///< index_map[j] = index in the input of output point j (ascending)
};

/// Drops the points with a non-finite position coordinate (as pcl::removeNaNFromPointCloud;
/// NaN normals or other attributes do not count). The result is unorganized.
[[nodiscard]] RemoveNanResult remove_nan(const PointCloud& cloud);

/// The same points (NaN included) as an unorganized cloud: width = size(), height = 1.
[[nodiscard]] PointCloud to_unorganized(const PointCloud& cloud);

/// Scatters `points` back into a width x height organized cloud: point j goes to row-major slot
/// index_map[j] (e.g. the map of remove_nan()); the other slots get a NaN position, NaN normal
/// and curvature, zero intensity and label, and colour {0, 0, 0, 255}; extra fields are zero.
/// Throws InvalidArgument when index_map has a different size from points, an index is outside
/// [0, width * height) or repeated, or width * height is 0.
[[nodiscard]] PointCloud to_organized(const PointCloud& points, uint32_t width, uint32_t height,
                                      const Indices& index_map);

}  // namespace pointkit
