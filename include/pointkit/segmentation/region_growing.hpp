// SPDX-License-Identifier: BSD-3-Clause
#pragma once
/// @file
/// Smoothness-constrained region growing (Rabbani, van den Heuvel, Vosselman, "Segmentation of
/// point clouds using smoothness constraint", ISPRS Archives 36(5), 2006). Follows
/// pcl::RegionGrowing (pcl/segmentation/region_growing.h): seeds in order of increasing
/// curvature, a neighbour joins when its normal is within the smoothness angle, and it grows the
/// region further when its curvature (and optionally its residual) is below the threshold.

#include <cstddef>
#include <limits>
#include <numbers>
#include <span>
#include <vector>

#include "pointkit/core/point_cloud.hpp"
#include "pointkit/core/progress.hpp"
#include "pointkit/search/kdtree.hpp"

namespace pointkit {

/// Parameters of segment_region_growing; the defaults are pcl::RegionGrowing's.
struct RegionGrowingParams {
    int k = 30;  ///< nearest neighbours of each point (the point itself included), >= 1
    /// Largest angle between the normals of neighbours in one region [rad] (PCL: 30 degrees).
    float smoothness_threshold = 30.0f / 180.0f * std::numbers::pi_v<float>;
    float curvature_threshold = 0.05f;  ///< a point with larger curvature joins but does not grow
    bool curvature_test = true;         ///< apply curvature_threshold (PCL's curvature flag)
    float residual_threshold = 0.05f;   ///< |n . (p - q)| limit for growing [m] (when tested)
    bool residual_test = false;         ///< apply residual_threshold (PCL's residual flag)
    /// Compare a neighbour's normal with the point it is reached from (true, PCL's smooth mode)
    /// or with the region's initial seed (false).
    bool smooth_mode = true;
    bool sort_seeds_by_curvature = true;  ///< seeds by increasing curvature (PCL's normal flag)
    int min_cluster_size = 1;             ///< smaller regions are dropped
    int max_cluster_size = std::numeric_limits<int>::max();  ///< larger ones too
    int threads = 0;  ///< for the neighbour search; results never depend on it
    const ProgressCallback* progress = nullptr;  ///< optional; may cancel (throws Cancelled)
};

/// Regions found.
struct RegionGrowingResult {
    /// Point indices of each kept region, ascending; regions in the order they were grown (as
    /// PCL returns them).
    std::vector<Indices> clusters;
    std::size_t regions = 0;  ///< regions grown before the size limits
    std::size_t dropped = 0;  ///< regions outside [min_cluster_size, max_cluster_size]
};

/// Region growing over the points of `cloud` (or `indices`), which must have normals and
/// curvatures (e.g. from compute_normals). `tree` is a k-d tree over `cloud`; with `indices`, the
/// neighbours are searched among those points only (a tree over them is built), as PCL does.
///
/// Exactly PCL's algorithm: seeds are taken in the order std::sort gives (curvature, point) pairs
/// compared by curvature, so results agree with PCL given the same normals and neighbour lists.
/// Points with a non-finite position are left out (PCL makes each a one-point region). Normals
/// that are NaN compare as PCL's do (they pass the angle test); NaN curvatures sort last.
/// @throws InvalidArgument for a bad parameter, missing normals or curvatures, a tree over
///         another cloud, or an index out of range.
[[nodiscard]] RegionGrowingResult segment_region_growing(const PointCloud& cloud,
                                                         const KdTree& tree,
                                                         const RegionGrowingParams& params = {},
                                                         std::span<const int> indices = {});

}  // namespace pointkit
