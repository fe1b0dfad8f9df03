// SPDX-License-Identifier: BSD-3-Clause
#pragma once
/// @file
/// Pass-through filter: keep the points whose value of one field lies within limits.
/// Matches pcl::PassThrough (pcl/filters/passthrough.h).

#include <limits>
#include <string>

#include "pointkit/core/point_cloud.hpp"

namespace pointkit {

/// Parameters of pass_through().
struct PassThroughParams {
    /// Field to test: "x", "y", "z", "normal_x", "normal_y", "normal_z", "intensity",
    /// "curvature", "label", or the name of an extra field with count 1.
    std::string field = "z";
    float min = -std::numeric_limits<float>::max();  ///< lower limit (inclusive), field units
    float max = std::numeric_limits<float>::max();   ///< upper limit (inclusive), field units
    bool negative = false;  ///< keep the points *outside* [min, max] instead
};

/// Indices (ascending) of the points whose `field` value v satisfies min <= v <= max (or, with
/// `negative`, v < min or v > max). As in PCL, points with a non-finite position or a
/// non-finite field value are never kept, in either mode. Use select() for the filtered cloud.
/// Throws InvalidArgument when the field does not exist in the cloud (naming it and listing
/// the fields that do), or when min > max or a limit is NaN.
[[nodiscard]] Indices pass_through(const PointCloud& cloud, const PassThroughParams& params);

}  // namespace pointkit
