// SPDX-License-Identifier: BSD-3-Clause
#pragma once
/// @file
/// Harris 3D key points from the covariance of surface normals (I. Sipiran, B. Bustos,
/// "Harris 3D: a robust extension of the Harris operator for interest point detection on 3D
/// meshes", The Visual Computer 2011). Matches pcl::HarrisKeypoint3D.

#include "pointkit/core/point_cloud.hpp"
#include "pointkit/core/progress.hpp"
#include "pointkit/keypoints/keypoint_result.hpp"
#include "pointkit/search/kdtree.hpp"

namespace pointkit {

/// Response of detect_harris_keypoints(), as pcl::HarrisKeypoint3D::ResponseMethod. With
/// C the mean of n n^T over the neighbours' normals:
enum class HarrisResponse {
    kHarris = 1,  ///< det(C) - 0.04 trace(C)^2 + 0.04 (PCL's constant offset kept)
    kNoble,       ///< det(C) / trace(C)
    kLowe,        ///< det(C) / trace(C)^2
    kTomasi,      ///< smallest eigenvalue of C
    kCurvature,   ///< the point's surface curvature (the cloud's, or computed)
};

/// Parameters of detect_harris_keypoints().
struct HarrisParams {
    float radius = 0.01f;  ///< neighbourhood of the normal covariance, of the normals when they
                           ///< are computed, of non-max suppression and refinement [m]; > 0
    HarrisResponse method = HarrisResponse::kHarris;
    float threshold = 0.0f;           ///< smallest response of a key point (with non_max)
    bool non_max_suppression = true;  ///< false: every point is returned with its response
    bool refine = true;  ///< move each key point to the least-squares corner of its neighbours'
                         ///< tangent planes (PCL's default; with non_max_suppression only)
    int threads = 0;     ///< 0 = default; never changes the result
    const ProgressCallback* progress = nullptr;  ///< optional; may cancel (throws Cancelled)
};

/// Harris 3D key points of `cloud`, with `tree` built over `cloud`. The cloud's normals (and
/// curvatures, for kCurvature) are used when present, else PCA normals over `radius` are
/// computed (as PCL; the normal's sign does not matter).
///
/// As pcl::HarrisKeypoint3D: the response of each finite point comes from the normals with a
/// finite x among its neighbours closer than `radius` (0 when there are none or trace(C) = 0),
/// in float, summed in order of distance. With non-max suppression a key point is a finite
/// point whose finite response is >= `threshold` and no smaller than any neighbour's; with
/// `refine` its position is then iterated (at most 10 times, until it moves by <= 1 mm) to the
/// solution x of sum(n n^T) x = sum(n n^T q) over the neighbours of the current position,
/// skipped when that system is ill-conditioned (LDLT rcond <= 1e-4). Without non-max
/// suppression every point is returned (indices 0..n-1). Results are identical for any thread
/// count.
/// @throws InvalidArgument for a radius not finite and > 0, a non-finite threshold, kCurvature
///         on a cloud with normals but no curvatures, or a tree that is not over `cloud`.
[[nodiscard]] KeypointResult detect_harris_keypoints(const PointCloud& cloud, const KdTree& tree,
                                                     const HarrisParams& params = {});

}  // namespace pointkit
