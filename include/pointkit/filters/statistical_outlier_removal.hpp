// SPDX-License-Identifier: BSD-3-Clause
#pragma once
/// @file
/// Statistical outlier removal (Rusu et al., "Towards 3D Point Cloud Based Object Maps for
/// Household Environments", RAS 2008): remove the points whose mean distance to their k nearest
/// neighbours exceeds mean + stddev_mul * stddev over the cloud. Returns the same indices as
/// pcl::StatisticalOutlierRemoval (pcl/filters/statistical_outlier_removal.h) with a k-d tree.

#include "pointkit/core/point_cloud.hpp"
#include "pointkit/filters/outlier_result.hpp"
#include "pointkit/search/kdtree.hpp"

namespace pointkit {

/// Parameters of statistical_outlier_removal().
struct StatisticalOutlierParams {
    int k = 50;  ///< neighbours per point, the point itself not counted (setMeanK); >= 1
    double stddev_mul = 1.0;  ///< threshold = mean + stddev_mul * stddev (setStddevMulThresh)
    bool negative = false;    ///< keep the outliers instead (setNegative)
    int threads = 0;          ///< 0 = default thread count; never changes the result
};

/// For every finite point, d = mean distance to its k nearest other points (PCL searches k + 1
/// and drops the query). Over the finite points: mean and sample standard deviation (n - 1) of
/// d; a point is kept when d <= mean + stddev_mul * stddev. The arithmetic follows PCL (float
/// squared distances, double sums), so the kept indices are identical.
/// `tree` must have been built over `cloud`. Deviations from PCL: non-finite points are neither
/// kept nor removed (PCL 1.13 keeps them); a cloud with fewer than k + 1 finite points throws
/// InvalidArgument (PCL reads past its results). Throws InvalidArgument for k < 1, non-finite
/// stddev_mul, or a tree of another cloud.
[[nodiscard]] OutlierResult statistical_outlier_removal(
    const PointCloud& cloud, const KdTree& tree, const StatisticalOutlierParams& params = {});

/// As above, building a k-d tree over `cloud`.
[[nodiscard]] OutlierResult statistical_outlier_removal(
    const PointCloud& cloud, const StatisticalOutlierParams& params = {});

}  // namespace pointkit
