// SPDX-License-Identifier: BSD-3-Clause
#pragma once
/// @file
/// Voxel-grid downsampling: one point per occupied voxel, the centroid of its points with every
/// attribute averaged. Matches pcl::VoxelGrid (pcl/filters/voxel_grid.h) with
/// setDownsampleAllData(true), up to the float rounding of the sums.

#include "pointkit/core/point_cloud.hpp"

namespace pointkit {

/// Parameters of voxel_grid().
struct VoxelGridParams {
    /// Voxel edge lengths along x, y, z [m]; each > 0 and finite.
    Eigen::Vector3f leaf_size = Eigen::Vector3f::Constant(0.01f);
    int min_points_per_voxel = 1;  ///< voxels with fewer points give no output point; >= 1
    int threads = 0;               ///< 0 = default thread count; never changes the result
};

/// The centroid of each occupied voxel, ordered by voxel index (x fastest, then y, then z), as
/// an unorganized cloud with the input's attributes:
/// - positions, intensities, curvatures and extra fields: arithmetic means (extra fields of
///   integer type are averaged too); non-finite curvatures are left out of their mean;
/// - normals: the normalised sum of the finite normals (PCL's AccumulatorNormal), NaN if none;
/// - colours: per-channel means truncated to 8 bits (PCL's AccumulatorRGBA, alpha included);
/// - labels: the most frequent label, the smallest on ties (PCL's AccumulatorLabel).
/// The voxel of p is floor(p * (1 / leaf_size)) in float arithmetic, as in PCL, so the same
/// points share a voxel. Points with non-finite positions are ignored; an empty or all-NaN
/// cloud gives an empty cloud.
///
/// Deliberate deviation from PCL: where pcl::VoxelGrid warns that "integer indices would
/// overflow" and returns the input unchanged (or, just below that test, silently merges voxels),
/// this throws InvalidArgument naming the leaf size and the bounds. Also throws InvalidArgument
/// for a leaf size <= 0 or non-finite and for min_points_per_voxel < 1.
[[nodiscard]] PointCloud voxel_grid(const PointCloud& cloud, const VoxelGridParams& params = {});

}  // namespace pointkit
