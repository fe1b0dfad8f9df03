// SPDX-License-Identifier: BSD-3-Clause
#pragma once
/// @file
/// Intrinsic Shape Signatures key points (Y. Zhong, "Intrinsic Shape Signatures: A Shape
/// Descriptor for 3D Object Recognition", ICCV Workshops 2009). Matches pcl::ISSKeypoint3D.

#include <numbers>

#include "pointkit/core/point_cloud.hpp"
#include "pointkit/core/progress.hpp"
#include "pointkit/keypoints/keypoint_result.hpp"
#include "pointkit/search/kdtree.hpp"

namespace pointkit {

/// Parameters of detect_iss_keypoints(). PCL's usual choice is salient 6 and non-max 4 times
/// the cloud resolution.
struct IssParams {
    float salient_radius = 0.0f;  ///< scatter-matrix neighbourhood [m]; required, > 0
    float non_max_radius = 0.0f;  ///< non-maximum suppression neighbourhood [m]; required, > 0
    double gamma_21 = 0.975;      ///< upper bound on l2 / l1 (eigenvalues l1 >= l2 >= l3); > 0
    double gamma_32 = 0.975;      ///< upper bound on l3 / l2; > 0
    int min_neighbors = 5;        ///< fewest points (query included) in either neighbourhood
    /// Border removal: 0 = off; else points within this radius [m] of a boundary point (an
    /// angular gap > `angle_threshold` among the neighbours projected on the tangent plane,
    /// pcl::BoundaryEstimation) are not key points. Needs normals: the cloud's, or computed with
    /// `normal_radius` when it has none.
    float border_radius = 0.0f;
    float normal_radius = 0.0f;  ///< [m]; used only with border removal on a cloud without normals
    float angle_threshold = static_cast<float>(std::numbers::pi / 2.0);  ///< boundary gap [rad]
    int threads = 0;                             ///< 0 = default; never changes the result
    const ProgressCallback* progress = nullptr;  ///< optional; may cancel (throws Cancelled)
};

/// ISS 3D key points of `cloud`, with `tree` built over `cloud`.
///
/// As pcl::ISSKeypoint3D: for each finite point p, the scatter matrix
/// S = sum (q - p)(q - p)^T over the points q closer than `salient_radius` (p included; not
/// normalised, about p rather than the centroid, as PCL) has eigenvalues l1 >= l2 >= l3 (S = 0
/// when fewer than `min_neighbors` points). p is a candidate when it is not near a border,
/// l2 / l1 < gamma_21, l3 / l2 < gamma_32 and l3 > 0, and a key point when, in addition, it has
/// at least `min_neighbors` points within `non_max_radius` and none of them has a larger l3.
/// `responses` are the l3 values. Results are identical for any thread count.
/// @throws InvalidArgument naming the parameter for a non-positive or non-finite radius or
///         threshold, min_neighbors < 1, border removal without normals or normal_radius, or a
///         tree that is not over `cloud`.
[[nodiscard]] KeypointResult detect_iss_keypoints(const PointCloud& cloud, const KdTree& tree,
                                                  const IssParams& params);

}  // namespace pointkit
