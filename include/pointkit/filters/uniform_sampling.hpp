// SPDX-License-Identifier: BSD-3-Clause
#pragma once
/// @file
/// Uniform sampling: from each occupied voxel keep the input point nearest the voxel centre.
/// Returns exactly the indices pcl::UniformSampling (pcl/filters/uniform_sampling.h, PCL 1.13)
/// keeps.

#include "pointkit/core/point_cloud.hpp"

namespace pointkit {

/// Parameters of uniform_sampling().
struct UniformSamplingParams {
    /// Voxel edge length [m] on all axes (PCL's setRadiusSearch value); > 0 and finite.
    float leaf_size = 0.01f;
    int threads = 0;  ///< 0 = default thread count; never changes the result
};

/// Ascending indices of the kept points: one per occupied voxel, the point nearest that
/// voxel's centre, the lowest index on ties. Distances are compared with the same float
/// arithmetic as PCL 1.13 (which includes the homogeneous coordinate in the squared norm), so
/// near-ties resolve as in PCL. Non-finite points are ignored; an empty or all-NaN cloud gives
/// no indices. Throws InvalidArgument for a leaf size <= 0 or non-finite, and (deviation from
/// PCL, which overflows silently) when the voxel index range does not fit 32 bits.
[[nodiscard]] Indices uniform_sampling(const PointCloud& cloud,
                                       const UniformSamplingParams& params = {});

}  // namespace pointkit
