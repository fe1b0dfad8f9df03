// SPDX-License-Identifier: BSD-3-Clause
#pragma once
/// @file
/// Approximate voxel grid: a one-pass downsampling through a small hash table of voxels, where a
/// collision flushes the previous voxel's centroid. Matches pcl::ApproximateVoxelGrid
/// (pcl/filters/approximate_voxel_grid.h): same hash, same 512-entry table, same output order.

#include "pointkit/core/point_cloud.hpp"

namespace pointkit {

/// Entries of the voxel hash table (PCL's histsize_).
inline constexpr int kApproximateVoxelHashSize = 512;

/// Parameters of approximate_voxel_grid().
struct ApproximateVoxelGridParams {
    /// Voxel edge lengths along x, y, z [m]; each > 0 and finite.
    Eigen::Vector3f leaf_size = Eigen::Vector3f::Constant(0.01f);
};

/// Points are visited in order; each goes to table slot
/// (ix * 7171 + iy * 3079 + iz * 4231) mod 512 of its voxel (ix, iy, iz) = floor(p / leaf).
/// When the slot holds another voxel, that voxel's centroid is emitted first; the remaining
/// slots are emitted in table order at the end. A voxel can therefore appear more than once
/// (that is the approximation). Attributes are averaged as in voxel_grid(). Deviation from PCL:
/// points with non-finite positions are skipped (PCL hashes them as garbage voxels).
/// Throws InvalidArgument for a leaf size <= 0 or non-finite.
[[nodiscard]] PointCloud approximate_voxel_grid(const PointCloud& cloud,
                                                const ApproximateVoxelGridParams& params = {});

}  // namespace pointkit
