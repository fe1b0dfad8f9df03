// SPDX-License-Identifier: BSD-3-Clause
#pragma once
/// @file
/// Cylinder by sample consensus with normals (pcl::SampleConsensusModelCylinder): samples of 2
/// oriented points, the axis as the shortest segment between the two normal lines, distance
/// w * angle(normal, radial) + (1 - w) * |dist(axis) - r|, Levenberg-Marquardt refinement.

#include "pointkit/segmentation/sample_consensus.hpp"

namespace pointkit {

/// Fits a cylinder (point on axis, unit axis, radius) to `cloud` (or `indices`); the cloud must
/// have normals (points with non-finite normals are skipped). See fit_sac_model.
[[nodiscard]] inline SacResult fit_cylinder(const PointCloud& cloud, const SacParams& params = {},
                                            std::span<const int> indices = {}) {
    return fit_sac_model(cloud, SacModel::kCylinder, params, indices);
}

}  // namespace pointkit
