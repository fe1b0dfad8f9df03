// SPDX-License-Identifier: BSD-3-Clause
#pragma once
/// @file
/// Rotational Projection Statistics (Y. Guo, F. Sohel, M. Bennamoun, M. Lu, J. Wan, "Rotational
/// Projection Statistics for 3D Local Surface Description and Object Recognition", IJCV 2013).
/// Matches pcl::ROPSEstimation.

#include <span>

#include "pointkit/core/mesh.hpp"
#include "pointkit/features/descriptor_result.hpp"
#include "pointkit/search/kdtree.hpp"

namespace pointkit {

/// Parameters of compute_rops (PCL's defaults for bins and rotations; the radius has none).
struct RopsParams {
    float support_radius = 0.0285f;  ///< [m] (PCL tutorial value; strict: d < radius)
    int bins = 5;                    ///< partition bins per side of each projection (PCL default)
    int rotations = 3;  ///< rotations about each LRF axis, by k * 90 / (rotations + 1)°
    int threads = 0;    ///< 0 = default (see set_default_threads)
};

/// Length of a RoPS descriptor: 3 axes x rotations x 3 projections x 5 statistics (135 by default).
[[nodiscard]] constexpr int rops_size(int rotations) { return 3 * rotations * 3 * 5; }

/// One RoPS descriptor per query vertex of `mesh` (all vertices when `queries` is empty). Named
/// `rops` (written as PCL's Histogram<135>, field `histogram[135]`) for 3 rotations; for any other
/// count named `histogram` (Histogram<N>, the same field with N = rops_size(rotations) values).
///
/// `tree` must be built over `mesh.vertices`. As pcl::ROPSEstimation: the local surface of a query
/// p is every vertex within `support_radius` and every triangle that has one of them as a vertex.
/// Its LRF is the eigenbasis of the scatter matrix of the triangles (each integrated over its area,
/// weighted by its area and by (radius - |p - centroid|)^2), the major and minor axes oriented
/// towards the side where the weighted vertices lie, the middle axis minor x major. The support
/// points, in the LRF, are rotated about each axis by 22.5°, 45°, 67.5° (for 3 rotations); each
/// rotated set is projected on the xy, xz and yz planes, binned in a bins x bins grid over its own
/// extent, and the normalised grid described by its central moments mu11, mu21, mu12, mu22 and its
/// Shannon entropy. The 135 numbers are scaled to unit L1 norm.
///
/// Invalid (NaN) rows, counted in `invalid`: a non-finite query vertex, no triangle in the support,
/// or a support with no extent along a projection axis (a single point): PCL divides by zero there.
/// Deliberate deviation: PCL's scatter-matrix normalisation by the total area is inverted in its
/// code (it is applied only when the area is ~0, making the frame NaN); the scale does not change
/// the frame, so pointkit simply does not normalise. Results are identical for any thread count.
/// @throws InvalidArgument for a non-positive radius, bins < 1, rotations < 1, a triangle index out
///         of range, a tree not over the mesh vertices, or a query index out of range.
[[nodiscard]] DescriptorResult compute_rops(const Mesh& mesh, const KdTree& tree,
                                            const RopsParams& params = {},
                                            std::span<const int> queries = {});

}  // namespace pointkit
