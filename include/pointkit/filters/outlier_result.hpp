// SPDX-License-Identifier: BSD-3-Clause
#pragma once
/// @file
/// Result of the outlier-removal filters (statistical_outlier_removal, radius_outlier_removal).

#include <cstddef>

#include "pointkit/core/types.hpp"

namespace pointkit {

/// What an outlier filter decided. Every finite point is in exactly one of `kept` and `removed`
/// (both ascending); points with non-finite positions are in neither and counted in `invalid`.
struct OutlierResult {
    Indices kept;
    Indices removed;
    std::size_t invalid = 0;  ///< points skipped because their position is not finite
    /// Statistical outlier removal only: mean and standard deviation of the per-point mean
    /// neighbour distances, and the threshold mean + stddev_mul * stddev [m].
    double mean_distance = 0.0;
    double stddev_distance = 0.0;
    double threshold = 0.0;
};

}  // namespace pointkit
