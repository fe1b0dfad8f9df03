// SPDX-License-Identifier: BSD-3-Clause
#pragma once
/// @file
/// Point Feature Histograms (R. B. Rusu, N. Blodow, Z. C. Marton, M. Beetz, "Aligning Point
/// Cloud Views using Persistent Feature Histograms", IROS 2008). Matches pcl::PFHEstimation.

#include <span>

#include "pointkit/core/point_cloud.hpp"
#include "pointkit/features/descriptor_result.hpp"
#include "pointkit/search/kdtree.hpp"

namespace pointkit {

/// Bins per pair-feature angle of PFH (5^3 = 125 joint bins, PCL's PFHSignature125).
constexpr int kPfhBinsPerAngle = 5;
/// Length of a PFH descriptor.
constexpr int kPfhSize = kPfhBinsPerAngle * kPfhBinsPerAngle * kPfhBinsPerAngle;

/// Parameters of compute_pfh.
struct PfhParams {
    float radius = 0.05f;  ///< neighbourhood radius [m] (strict: d < radius)
    int threads = 0;       ///< 0 = default (see set_default_threads)
};

/// One 125-bin PFH (name `pfh`) per query point of `cloud` (all points when `queries` is empty).
///
/// `tree` must be built over `cloud.positions`. As pcl::PFHEstimation: every unordered pair of
/// points in the query's neighbourhood (query included) gives a pair feature whose (f1, f2, f3)
/// select one of 5 x 5 x 5 joint bins (index f1 + 5 f2 + 25 f3), each pair adding
/// 100 / (n (n - 1) / 2) for n neighbours; pairs whose feature is undefined (coincident points,
/// line parallel to the normal) are skipped, so a row may sum to less than 100. The distance f4
/// is not used.
///
/// Invalid (NaN) rows, counted in `invalid`: a non-finite query point or normal, or fewer than
/// 2 points in the neighbourhood (PCL: NaN for a non-finite point, all zeros for an isolated one).
/// Pairs involving a non-finite normal are skipped. Results are identical for any thread count.
/// @throws InvalidArgument as compute_fpfh.
[[nodiscard]] DescriptorResult compute_pfh(const PointCloud& cloud, const KdTree& tree,
                                           const PfhParams& params = {},
                                           std::span<const int> queries = {});

}  // namespace pointkit
