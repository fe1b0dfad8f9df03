// SPDX-License-Identifier: BSD-3-Clause
#pragma once
/// @file
/// Sphere by sample consensus (pcl::SampleConsensusModelSphere): samples of 4 non-coplanar
/// points, distance | |p - c| - r |, radius limits, Levenberg-Marquardt refinement.

#include "pointkit/segmentation/sample_consensus.hpp"

namespace pointkit {

/// Fits a sphere (cx, cy, cz, r) to `cloud` (or `indices`); hypotheses with a radius outside
/// [params.radius_min, params.radius_max] are rejected. See fit_sac_model.
[[nodiscard]] inline SacResult fit_sphere(const PointCloud& cloud, const SacParams& params = {},
                                          std::span<const int> indices = {}) {
    return fit_sac_model(cloud, SacModel::kSphere, params, indices);
}

}  // namespace pointkit
