// SPDX-License-Identifier: BSD-3-Clause
#pragma once
/// @file
/// Local reference frames (LRFs): a repeatable orthonormal frame per key point, the basis of the
/// SHOT, USC and RoPS descriptors.
///
/// SHOT LRF: F. Tombari, S. Salti, L. Di Stefano, "Unique Signatures of Histograms for Local
/// Surface Description", ECCV 2010, section 4. Matches pcl::SHOTLocalReferenceFrameEstimation.
/// BOARD: A. Petrelli, L. Di Stefano, "On the repeatability of the local reference frame for
/// partial shape matching", ICCV 2011. Matches pcl::BOARDLocalReferenceFrameEstimation.

#include <cstddef>
#include <span>
#include <vector>

#include <Eigen/Core>

#include "pointkit/core/point_cloud.hpp"
#include "pointkit/core/progress.hpp"
#include "pointkit/search/kdtree.hpp"

namespace pointkit {

/// One frame per query: row 0 of each matrix is the x axis, row 1 the y axis, row 2 the z axis
/// (unit vectors in the cloud's frame, right-handed), as PCL's ReferenceFrame x_axis / y_axis /
/// z_axis. An invalid frame is all NaN.
struct LrfResult {
    std::vector<Eigen::Matrix3f> frames;
    std::size_t invalid = 0;  ///< frames that are NaN

    /// The frames flattened as Descriptors::frames (x axis, y axis, z axis per row).
    [[nodiscard]] std::vector<float> flattened() const;
};

/// Parameters of compute_shot_lrf.
struct ShotLrfParams {
    float radius = 0.05f;                        ///< neighbourhood radius [m] (strict: d < radius)
    int threads = 0;                             ///< 0 = default (see set_default_threads)
    const ProgressCallback* progress = nullptr;  ///< optional; may cancel (throws Cancelled)
};

/// The SHOT local reference frame of every query point of `cloud` (all points when `queries` is
/// empty); `tree` is over `cloud` (the search surface). Normals are not used.
///
/// As pcl::SHOTLocalReferenceFrameEstimation: the neighbours p_i closer than R = radius, the query
/// p itself and exact duplicates of it left out, give the weighted covariance
/// M = sum (R - d_i)(p_i - p)(p_i - p)^T / sum (R - d_i) (ECCV 2010, eq. (5); in double). Its
/// eigenvectors of the largest and smallest eigenvalue are x and z; each is flipped unless at
/// least half of the p_i - p have a non-negative component along it (eq. (6)); on an exact tie
/// the 5 neighbours around the median distance vote (strictly positive components). y = z x x.
///
/// Invalid (NaN) frames, counted in `invalid`: a non-finite query point, fewer than 5 neighbours
/// other than the query, or a non-finite eigen decomposition. Results are identical for any
/// thread count.
/// @throws InvalidArgument when radius is not finite and > 0, the tree is not over `cloud`, or a
///         query index is out of range.
[[nodiscard]] LrfResult compute_shot_lrf(const PointCloud& cloud, const KdTree& tree,
                                         const ShotLrfParams& params = {},
                                         std::span<const int> queries = {});

/// Parameters of compute_board_lrf.
struct BoardLrfParams {
    float radius = 0.05f;         ///< support radius of the z axis (plane fit) [m] (strict)
    float tangent_radius = 0.0f;  ///< support radius of the x axis [m]; 0 = radius
    float margin = 0.85f;         ///< x comes from points beyond margin * tangent_radius, in (0, 1]
    int threads = 0;              ///< 0 = default (see set_default_threads)
    const ProgressCallback* progress = nullptr;  ///< optional; may cancel (throws Cancelled)
};

/// The BOARD local reference frame (Board Of Aligned Reference Directions) of every query point
/// of `cloud` (all points when `queries` is empty); `tree` is over `cloud`, which needs normals.
///
/// As pcl::BOARDLocalReferenceFrameEstimation without hole search (its default): z is the normal
/// of the least-squares plane through the neighbours closer than `radius` (the query included),
/// oriented along the mean of their normals. x points from the query to the projection, on the
/// plane through the query orthogonal to z, of the neighbour within `tangent_radius` whose normal
/// is most inclined to z (smallest cosine) among those farther than margin * tangent_radius (among
/// the nearer ones when there are none); on equal cosines the nearer one (then the lower index)
/// wins, as PCL's sorted search. y = z x x.
///
/// Deviations from PCL (on purpose, see docs/descriptors-shot.md): a tangent_radius of 0 means
/// `radius` for the margin too (PCL documents that but squares 0 into a zero margin, so its
/// default takes x from any neighbour but the query); neighbours with a non-finite normal are left
/// out of the mean normal (PCL's mean becomes NaN and z keeps an arbitrary sign); a frame whose x
/// cannot be defined (the chosen point projects onto the query) is NaN (PCL gives zero axes);
/// PCL's hole search (setFindHoles), which draws a random axis with rand(), is not offered.
///
/// Invalid (NaN) frames, counted in `invalid`: a non-finite query point, fewer than 6 neighbours
/// within `radius`, no neighbour with a finite normal, or an undefined x as above. Results are
/// identical for any thread count.
/// @throws InvalidArgument when radius is not finite and > 0, tangent_radius is negative or not
///         finite, margin is not in (0, 1], the cloud has no normals, the tree is not over
///         `cloud`, or a query index is out of range.
[[nodiscard]] LrfResult compute_board_lrf(const PointCloud& cloud, const KdTree& tree,
                                          const BoardLrfParams& params = {},
                                          std::span<const int> queries = {});

}  // namespace pointkit
