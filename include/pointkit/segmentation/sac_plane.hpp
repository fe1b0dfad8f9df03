// SPDX-License-Identifier: BSD-3-Clause
#pragma once
/// @file
/// Plane by sample consensus (pcl::SampleConsensusModelPlane): samples of 3 non-collinear
/// points, distance |n . p + d|, refinement by PCA of the inliers.

#include "pointkit/segmentation/sample_consensus.hpp"

namespace pointkit {

/// Fits a plane a x + b y + c z + d = 0 ((a, b, c) unit) to `cloud` (or `indices`); see
/// fit_sac_model for the algorithm, the parameters and the errors.
[[nodiscard]] inline SacResult fit_plane(const PointCloud& cloud, const SacParams& params = {},
                                         std::span<const int> indices = {}) {
    return fit_sac_model(cloud, SacModel::kPlane, params, indices);
}

}  // namespace pointkit
