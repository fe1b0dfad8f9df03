// SPDX-License-Identifier: BSD-3-Clause
#pragma once
/// @file
/// Fast Point Feature Histograms (R. B. Rusu, N. Blodow, M. Beetz, "Fast Point Feature
/// Histograms (FPFH) for 3D Registration", ICRA 2009). Matches pcl::FPFHEstimation(OMP).

#include <span>

#include "pointkit/core/point_cloud.hpp"
#include "pointkit/features/descriptor_result.hpp"
#include "pointkit/search/kdtree.hpp"

namespace pointkit {

/// Bins per pair-feature angle (f1, f2, f3) of FPFH, as PCL's FPFHSignature33.
constexpr int kFpfhBinsPerAngle = 11;
/// Length of an FPFH descriptor.
constexpr int kFpfhSize = 3 * kFpfhBinsPerAngle;

/// Parameters of compute_fpfh.
struct FpfhParams {
    float radius = 0.05f;  ///< neighbourhood radius [m] (strict: d < radius); must exceed the
                           ///< normal radius
    int threads = 0;       ///< 0 = default (see set_default_threads)
};

/// One 33-bin FPFH (name `fpfh`) per query point of `cloud` (all points when `queries` is empty).
///
/// `tree` must be built over `cloud.positions` (the search surface is the cloud itself).
/// As pcl::FPFHEstimation: the SPFH of a point p is, over every other point q of its
/// neighbourhood, the pair feature (p, q) binned into three 11-bin histograms of f1, f2, f3, each
/// count weighted 100 / (neighbours - 1) (the query itself counted among the neighbours). The
/// SPFH is computed once for every point in the neighbourhood of some query. The FPFH of a query
/// is sum_k SPFH(p_k) / d_k^2 over its neighbours at non-zero (squared) distance d_k^2 — the
/// query's own SPFH is not added, unlike eq. (4) of the paper — with each 11-bin sub-histogram
/// then scaled to sum to 100 (left at 0 when it sums to 0).
///
/// Invalid (NaN) rows, counted in `invalid`: a non-finite query point or normal, or a query with
/// no other point within `radius`. PCL gives NaN only for a non-finite point and an all-zero row
/// for an isolated point; neighbours with a non-finite normal are skipped here, where PCL bins
/// their NaN features into bin 0. Results are identical for any thread count.
/// @throws InvalidArgument when radius is not finite and > 0, the cloud has no normals, the tree
///         is not over `cloud`, or a query index is out of range.
[[nodiscard]] DescriptorResult compute_fpfh(const PointCloud& cloud, const KdTree& tree,
                                            const FpfhParams& params = {},
                                            std::span<const int> queries = {});

}  // namespace pointkit
