// SPDX-License-Identifier: BSD-3-Clause
#pragma once
/// @file
/// 3-D line by sample consensus (pcl::SampleConsensusModelLine): samples of 2 distinct points,
/// distance |(p - p0) x u|, refinement by PCA of the inliers.

#include "pointkit/segmentation/sample_consensus.hpp"

namespace pointkit {

/// Fits a line (point, unit direction) to `cloud` (or `indices`). See fit_sac_model.
[[nodiscard]] inline SacResult fit_line(const PointCloud& cloud, const SacParams& params = {},
                                        std::span<const int> indices = {}) {
    return fit_sac_model(cloud, SacModel::kLine, params, indices);
}

}  // namespace pointkit
