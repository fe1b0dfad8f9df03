// SPDX-License-Identifier: BSD-3-Clause
#pragma once
/// @file
/// The smooth regions of CVFH and OUR-CVFH (pcl::CVFHEstimation::computeFeature, steps 0-1).

#include <span>
#include <vector>

#include "pointkit/core/point_cloud.hpp"
#include "pointkit/features/cvfh.hpp"

namespace pointkit::detail {

/// Low-curvature points with their recomputed normals, and the regions grown on them.
struct SmoothRegions {
    std::vector<int> filtered;              ///< cloud index of each low-curvature point
    PointCloud filtered_cloud;              ///< their positions and recomputed normals
    std::vector<std::vector<int>> regions;  ///< positions in `filtered`, ascending
};

/// Checks parameters and the cloud (throws InvalidArgument naming `function`).
void validate_cvfh(const char* function, const PointCloud& cloud, const CvfhParams& params,
                   std::span<const int> indices);

/// Steps 0 and 1 of CVFH on the valid points `points` of `cloud`.
SmoothRegions smooth_regions(const PointCloud& cloud, std::span<const int> points,
                             const CvfhParams& params);

/// Float mean of `region`'s positions and normalised float mean of its (recomputed) normals,
/// as PCL sums Vector4f.
void region_centroid_and_normal(const SmoothRegions& s, std::span<const int> region,
                                Eigen::Vector3f& centroid, Eigen::Vector3f& normal);

}  // namespace pointkit::detail
