// SPDX-License-Identifier: BSD-3-Clause
#pragma once
/// @file
/// Nearest-neighbour correspondence estimation between a source and a target cloud, optionally
/// reciprocal, with a maximum distance. Matches pcl::registration::CorrespondenceEstimation
/// (determineCorrespondences / determineReciprocalCorrespondences).

#include <limits>
#include <span>

#include "pointkit/core/point_cloud.hpp"
#include "pointkit/core/types.hpp"
#include "pointkit/search/kdtree.hpp"

namespace pointkit {

/// Parameters of nearest-neighbour correspondence estimation.
struct CorrespondenceParams {
    /// Pairs farther apart than this are dropped [m] (kept when distance <= max_distance, as
    /// PCL's `distance > max_distance^2 -> skip`). Infinity keeps every nearest neighbour.
    float max_distance = std::numeric_limits<float>::infinity();
    /// Keep a pair (s, t) only when s is also the nearest source point of t (PCL's
    /// determineReciprocalCorrespondences). Needs a tree over the source points.
    bool reciprocal = false;
    int threads = 0;  ///< 0 = default (see set_default_threads)
};

/// For every finite source point (or every index of `source_indices`), its nearest target point
/// in `target_tree`, after mapping the source point by `T_target_source`.
///
/// Each Correspondence has query = source index, match = target index (an index into the cloud
/// the target tree was built from) and distance = the **squared** Euclidean distance [m^2], as
/// PCL's CorrespondenceEstimation stores it. The output is ordered by source index (the order of
/// `source_indices` when given). Non-finite source points have no correspondence.
///
/// Reciprocal (params.reciprocal): `source_tree` must be a tree over `source` in the source's own
/// frame; the target point is mapped back by T_target_source^-1 and its nearest source point must
/// be the query itself (and within max_distance). The tree is built once by the caller, so ICP
/// need not rebuild it each iteration as PCL does.
///
/// Results are identical for any thread count. An empty target tree gives no correspondences.
/// @throws InvalidArgument when max_distance is negative or NaN, a source index is out of range,
///         or reciprocal is requested without a source tree.
[[nodiscard]] Correspondences estimate_correspondences(
    std::span<const Eigen::Vector3f> source, const KdTree& target_tree,
    const CorrespondenceParams& params = {},
    const Isometry3f& T_target_source = Isometry3f::Identity(), const KdTree* source_tree = nullptr,
    std::span<const int> source_indices = {});

/// Overload for clouds.
[[nodiscard]] inline Correspondences estimate_correspondences(
    const PointCloud& source, const KdTree& target_tree, const CorrespondenceParams& params = {},
    const Isometry3f& T_target_source = Isometry3f::Identity(), const KdTree* source_tree = nullptr,
    std::span<const int> source_indices = {}) {
    return estimate_correspondences(std::span<const Eigen::Vector3f>(source.positions), target_tree,
                                    params, T_target_source, source_tree, source_indices);
}

}  // namespace pointkit
