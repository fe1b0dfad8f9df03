// SPDX-License-Identifier: BSD-3-Clause
#pragma once
/// @file
/// Radius-based Surface Descriptor (Z.-C. Marton, D. Pangercic, N. Blodow, J. Kleinehellefort,
/// M. Beetz, "General 3D Modelling of Novel Objects from a Single View", IROS 2010). Matches
/// pcl::RSDEstimation (PrincipalRadiiRSD) and pcl::computeRSD.

#include <cstddef>
#include <span>

#include "pointkit/core/point_cloud.hpp"
#include "pointkit/features/descriptor_result.hpp"
#include "pointkit/search/kdtree.hpp"

namespace pointkit {

/// Values per RSD row: r_min, r_max (PCL's PrincipalRadiiRSD).
constexpr int kRsdSize = 2;

/// Parameters of compute_rsd (defaults are PCL's, but for the radius, which PCL has none for).
struct RsdParams {
    float radius = 0.02f;       ///< neighbourhood radius [m] (strict: d < radius)
    int subdivisions = 5;       ///< distance bins over [0, radius] (PCL's setNrSubdivisions)
    double plane_radius = 0.2;  ///< radii are capped at this [m]: "plane" (setPlaneRadius)
    /// Also return each point's subdivisions x subdivisions histogram of (normal angle,
    /// distance) counts (PCL's setSaveHistograms; 17 subdivisions give 289 values).
    bool save_histograms = false;
    int threads = 0;  ///< 0 = default (see set_default_threads)
};

/// What compute_rsd returns.
struct RsdResult {
    /// Name `rsd`, dim 2: (r_min, r_max) [m] per query.
    Descriptors radii;
    /// Name `rsd_histogram`, dim subdivisions^2 (row-major: angle bin, distance bin), when
    /// save_histograms; empty otherwise.
    Descriptors histograms;
    std::size_t invalid = 0;  ///< NaN rows (non-finite query)
};

/// RSD of every query point of `cloud` (all points when `queries` is empty), from its
/// neighbours on the search surface `surface` (its normals) found by `surface_tree` (over
/// `surface`). Pass the same cloud twice for PCL's default, or e.g. voxel centroids as queries
/// with the full cloud as surface (as GRSD does).
///
/// As pcl::computeRSD: the neighbours within `radius`, nearest first; the first is the
/// reference point (the query itself when it is on the surface). Every other neighbour gives
/// the angle a = acos(n_ref . n) folded into [0, pi/2] (normal orientation ignored) and its
/// distance d to the query, binned into floor(subdivisions * d / radius); each distance bin
/// keeps its smallest and largest angle (bin 0 starts at 0, 0). With f_k the bin centres, the
/// radii are the least-squares slopes r = sum(a f) / sum(a^2) over the bins that saw a point
/// (the paper's d = r a), capped at plane_radius (plane_radius when no point), then r_min is
/// scaled by 1.1 and r_max by 0.9 (PCL's empirical correction) and the two sorted. Fewer than
/// 2 neighbours give (0, 0), as PCL.
///
/// Neighbours with a non-finite normal are left out (PCL bins NaN angles). A non-finite query
/// point gives a NaN row. Results are identical for any thread count.
/// @throws InvalidArgument when radius is not finite and > 0, subdivisions < 1, plane_radius is
///         not finite and > 0, the surface has no normals, the tree is not over the surface, or
///         a query index is out of range.
[[nodiscard]] RsdResult compute_rsd(const PointCloud& cloud, const PointCloud& surface,
                                    const KdTree& surface_tree, const RsdParams& params = {},
                                    std::span<const int> queries = {});

}  // namespace pointkit
