// SPDX-License-Identifier: BSD-3-Clause
#pragma once
/// @file
/// Global PFH: the Point Feature Histogram of a whole cluster, over every pair of its points
/// (the "PFH" global descriptor of Aldoma et al., "Point Cloud Library: Three-Dimensional Object
/// Recognition and 6 DoF Pose Estimation", IEEE RAM 2012, Table 1). Matches
/// pcl::PFHEstimation::computePointPFHSignature over all the cluster's indices, i.e. a PFH
/// whose radius exceeds the cluster's diameter.

#include <span>

#include "pointkit/core/point_cloud.hpp"
#include "pointkit/core/progress.hpp"
#include "pointkit/features/descriptor_result.hpp"
#include "pointkit/features/pfh.hpp"

namespace pointkit {

/// Parameters of compute_global_pfh.
struct GlobalPfhParams {
    int threads = 0;                             ///< 0 = default; never changes the result
    const ProgressCallback* progress = nullptr;  ///< optional; may cancel (throws Cancelled)
};

/// The 125-bin PFH (name `pfh`, PCL's PFHSignature125) of the cluster `indices` of `cloud` (all
/// points when empty), one row: as compute_pfh for a neighbourhood holding the whole cluster —
/// every unordered pair (i, j), j before i in the cluster's order, adds 100 / (n (n - 1) / 2)
/// to the joint bin of its (f1, f2, f3); undefined pairs are skipped. O(n^2): sub-sample large
/// clusters first (a 5 mm voxel grid is usual).
///
/// Points with a non-finite position or normal are left out (PCL skips non-finite positions and
/// bins the NaN features of non-finite normals). Fewer than 2 points give a NaN row.
/// Results are identical for any thread count.
/// @throws InvalidArgument when the cloud has no normals or an index is out of range.
[[nodiscard]] DescriptorResult compute_global_pfh(const PointCloud& cloud,
                                                  const GlobalPfhParams& params = {},
                                                  std::span<const int> indices = {});

}  // namespace pointkit
