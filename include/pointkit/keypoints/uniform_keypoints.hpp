// SPDX-License-Identifier: BSD-3-Clause
#pragma once
/// @file
/// Uniform-sampling key points: one per occupied voxel, the point nearest the voxel centre
/// (pcl::UniformSampling as the PCL recognition tutorial uses it for key points; 15 mm in
/// Aldoma et al., "Point Cloud Library: Three-Dimensional Object Recognition and 6 DoF Pose
/// Estimation", IEEE RAM 2012).

#include "pointkit/core/point_cloud.hpp"

namespace pointkit {

/// Parameters of uniform_keypoints().
struct UniformKeypointParams {
    /// Voxel edge length [m] on all axes (PCL's setRadiusSearch value); > 0 and finite.
    float radius = 0.015f;
    int threads = 0;  ///< reserved (one serial hash pass, about 1 ms per 100k points)
};

/// Ascending indices of the key points: for each occupied voxel of edge `radius` (PCL's lattice
/// floor(p / radius)), the point nearest the voxel centre, the lowest index on ties. The same
/// set as filters' uniform_sampling() and pcl::UniformSampling (distances compared in PCL's
/// float arithmetic, so near-ties resolve as PCL resolves them); PCL returns them in hash order,
/// pointkit sorted. Non-finite points are ignored; an empty or all-NaN cloud gives none.
/// @throws InvalidArgument for a radius <= 0 or non-finite, or (deviation: PCL's 32-bit voxel
///         index overflows silently) a lattice of more than 2^63 voxels.
[[nodiscard]] Indices uniform_keypoints(const PointCloud& cloud,
                                        const UniformKeypointParams& params = {});

}  // namespace pointkit
