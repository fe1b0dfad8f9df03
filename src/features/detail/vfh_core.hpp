// SPDX-License-Identifier: BSD-3-Clause
#pragma once
/// @file
/// The VFH of a set of valid points about a given centre, shared by VFH, CVFH and OUR-CVFH.

#include <span>

#include "pointkit/core/point_cloud.hpp"

namespace pointkit::detail {

/// What pcl::VFHEstimation::computeFeature does once the centroid and normal are known.
struct VfhCoreInput {
    Eigen::Vector3f centroid = Eigen::Vector3f::Zero();
    /// PCL's fourth (homogeneous) coordinate of the centroid: 1 when VFH computed it, 0 when it
    /// was given. It enters the viewpoint direction and the distance normalisation.
    float centroid_w = 1.0f;
    Eigen::Vector3f normal = Eigen::Vector3f::Zero();
    Eigen::Vector3f viewpoint = Eigen::Vector3f::Zero();
    bool normalize_bins = true;
    bool normalize_distances = false;
    bool size_component = false;
};

/// Writes the 308 bins of the VFH of `points` (finite positions and normals, at least 2) into
/// `out` (zeroed here).
void vfh_core(const PointCloud& cloud, std::span<const int> points, const VfhCoreInput& in,
              std::span<float> out);

}  // namespace pointkit::detail
