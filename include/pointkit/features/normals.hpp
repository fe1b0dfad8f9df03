// SPDX-License-Identifier: BSD-3-Clause
#pragma once
/// @file
/// Surface normals and curvature by principal component analysis of each point's neighbourhood
/// (R. B. Rusu, "Semantic 3D Object Maps for Everyday Manipulation in Human Living
/// Environments", PhD thesis, TU Muenchen 2009, section 4.3). Matches pcl::NormalEstimation.

#include <cstddef>
#include <optional>
#include <span>
#include <vector>

#include "pointkit/core/point_cloud.hpp"
#include "pointkit/core/progress.hpp"
#include "pointkit/search/kdtree.hpp"

namespace pointkit {

/// Neighbourhood and orientation of PCA normals. Set exactly one of `radius` and `k`.
struct NormalParams {
    float radius =
        0.0f;   ///< neighbourhood radius [m] (surface points closer than it, query included)
    int k = 0;  ///< or: number of nearest surface points (>= 3)
    /// Normals are flipped to face this point [m]; default: the query cloud's sensor_origin
    /// (PCD VIEWPOINT; (0, 0, 0) unless the file says otherwise), as PCL.
    std::optional<Eigen::Vector3f> viewpoint = std::nullopt;
    int threads = 0;                             ///< 0 = default (see set_default_threads)
    const ProgressCallback* progress = nullptr;  ///< optional; may cancel (throws Cancelled)
};

/// Normals and curvatures, one row per query.
struct NormalResult {
    std::vector<Eigen::Vector3f> normals;  ///< unit, facing the viewpoint; NaN when invalid
    std::vector<float> curvatures;         ///< surface variation l0 / (l0 + l1 + l2); see below
    std::size_t invalid = 0;               ///< rows whose normal is NaN
    Eigen::Vector3f viewpoint = Eigen::Vector3f::Zero();  ///< the viewpoint used [m]
};

/// PCA normal of every query point of `cloud` (all points when `queries` is empty), computed
/// from its neighbours in `surface_tree` (the search surface: usually a tree over `cloud`
/// itself, but it may be any cloud, as PCL's setSearchSurface).
///
/// For each query: the neighbourhood is every surface point closer than `radius` (strictly, as
/// PCL; the query itself included when it is on the surface) or its `k` nearest surface points. The
/// covariance C of the neighbourhood (normalised by the count, computed in double about the
/// query point for precision) gives the normal as the eigenvector of its smallest eigenvalue
/// l0, flipped so that dot(viewpoint - p, n) >= 0, and the curvature as l0 / trace(C) (0 when
/// the trace is 0), exactly as pcl::NormalEstimation.
///
/// Invalid rows (counted in `invalid`): a non-finite query point or fewer than 3 neighbours give a
/// NaN normal and NaN curvature; a degenerate neighbourhood (all points on one line or
/// identical) has no plane: NaN normal, curvature as computed (PCL gives the same).
/// Results are identical for any thread count.
/// @throws InvalidArgument when not exactly one of radius/k is set, radius is not finite and
///         positive, k < 3, or a query index is out of range. An empty tree gives
///         all-NaN rows.
[[nodiscard]] NormalResult compute_normals(const PointCloud& cloud, const KdTree& surface_tree,
                                           const NormalParams& params = {},
                                           std::span<const int> queries = {});

/// A copy of `cloud` with `normals` and `curvatures` filled by compute_normals over a k-d tree
/// that this function builds over `cloud` itself.
[[nodiscard]] PointCloud with_normals(const PointCloud& cloud, const NormalParams& params);

/// Flips every finite normal in place so that dot(viewpoint - point, normal) >= 0
/// (PCL's flipNormalTowardsViewpoint). `points` and `normals` must have the same size.
void flip_normals_towards_viewpoint(std::span<const Eigen::Vector3f> points,
                                    std::span<Eigen::Vector3f> normals,
                                    const Eigen::Vector3f& viewpoint);

/// Flips the normals of `cloud` toward `viewpoint` (default: cloud.sensor_origin).
/// @throws InvalidArgument when the cloud has no normals.
void flip_normals_towards_viewpoint(PointCloud& cloud,
                                    std::optional<Eigen::Vector3f> viewpoint = std::nullopt);

}  // namespace pointkit
