// SPDX-License-Identifier: BSD-3-Clause
#pragma once
/// @file
/// Global Radius-based Surface Descriptor (Z.-C. Marton, D. Pangercic, N. Blodow, M. Beetz,
/// "Combined 2D-3D Categorization and Classification for Multimodal Perception Systems", IJRR
/// 2011). Matches pcl::GRSDEstimation (GRSDSignature21).

#include <span>

#include "pointkit/core/point_cloud.hpp"
#include "pointkit/features/descriptor_result.hpp"
#include "pointkit/search/kdtree.hpp"

namespace pointkit {

/// Surface classes of GRSD, from a voxel's RSD radii (PCL's getSimpleType), plus "empty".
enum class RsdSurfaceType : int {
    kNoiseOrCorner = 0,
    kPlane = 1,
    kCylinder = 2,
    kSphere = 3,
    kEdge = 4,
    kEmpty = 5,
};

/// Length of a GRSD descriptor: the upper triangle of the 6 x 6 transition counts.
constexpr int kGrsdSize = 21;

/// Parameters of compute_grsd (PCL's defaults; PCL's setRadiusSearch sets `width`).
struct GrsdParams {
    float width = 0.01f;        ///< voxel edge and RSD radius [m]
    int subdivisions = 5;       ///< RSD distance bins
    double plane_radius = 0.2;  ///< RSD radius cap [m]
    int threads = 0;            ///< 0 = default; results never depend on it
};

/// The surface type of a voxel from its radii (PCL's GRSDEstimation::getSimpleType with its
/// default thresholds): r_min > 0.1 plane, else r_max > 0.175 cylinder, else r_min < 0.015
/// noise/corner, else r_max - r_min < 0.05 sphere, else edge.
[[nodiscard]] RsdSurfaceType rsd_surface_type(float r_min, float r_max);

/// The 21-bin GRSD (name `grsd`) of `cloud` (with normals), one row.
///
/// As pcl::GRSDEstimation: the finite points are put in a voxel grid of edge `width` (PCL's
/// VoxelGrid: voxel floor(p / width), centroids in voxel order); the RSD of each centroid over
/// the cloud (radius `width`) gives its surface type; every voxel counts the types of its 26
/// neighbours (kEmpty for unoccupied ones) into a 6 x 6 transition matrix T, and the
/// descriptor is T(i, j) + T(j, i) for i <= j, row by row (so the diagonal counts twice).
/// An empty cloud gives a NaN row.
///
/// The RSD neighbours of a centroid are gathered from the voxel grid itself (no k-d tree):
/// the same set a radius search finds. Results are identical for any thread count.
///
/// Deviation: each voxel's RSD reference point is its nearest surface point. PCL's
/// GRSDEstimation runs RSDEstimation on a k-d tree it builds unsorted, so its reference is the
/// first point FLANN's traversal returns, which depends on FLANN's tree layout (measured:
/// 6-39% relative L1 against the sorted variant on the parity clouds); with a sorted search PCL
/// gives exactly pointkit's numbers.
/// @throws InvalidArgument when width is not finite and > 0, subdivisions < 1, plane_radius is
///         not finite and > 0, or the non-empty cloud has no normals.
[[nodiscard]] DescriptorResult compute_grsd(const PointCloud& cloud, const GrsdParams& params = {});

/// As compute_grsd(cloud, params); `tree` (over `cloud`) is only checked, not searched: kept for
/// callers that pass the cloud's shared tree.
/// @throws InvalidArgument as above, or when the tree is not over `cloud`.
[[nodiscard]] DescriptorResult compute_grsd(const PointCloud& cloud, const KdTree& tree,
                                            const GrsdParams& params = {});

}  // namespace pointkit
