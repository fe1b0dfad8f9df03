// SPDX-License-Identifier: BSD-3-Clause
#pragma once
/// @file
/// Rotation-invariant feature transform (S. Lazebnik, C. Schmid, J. Ponce, "A Sparse Texture
/// Representation Using Local Affine Regions", IEEE TPAMI 27(8), 2005). Matches
/// pcl::RIFTEstimation<pcl::PointXYZI, pcl::IntensityGradient, pcl::Histogram<32>>.

#include <span>

#include <Eigen/Core>

#include "pointkit/core/point_cloud.hpp"
#include "pointkit/core/progress.hpp"
#include "pointkit/features/descriptor_result.hpp"
#include "pointkit/search/kdtree.hpp"

namespace pointkit {

/// Default distance bins of RIFT (the PCL tutorial's and the paper's 4).
constexpr int kRiftDistanceBins = 4;
/// Default gradient-orientation bins of RIFT (8).
constexpr int kRiftGradientBins = 8;
/// Length of the default RIFT descriptor (pcl::Histogram<32>).
constexpr int kRiftSize = kRiftDistanceBins * kRiftGradientBins;

/// Parameters of compute_rift.
struct RiftParams {
    float radius = 0.05f;                        ///< support radius R [m] (strict: d < R)
    int distance_bins = kRiftDistanceBins;       ///< >= 1 rings over [0, R)
    int gradient_bins = kRiftGradientBins;       ///< >= 1 bins over the angle [0, pi]
    int threads = 0;                             ///< 0 = default (see set_default_threads)
    const ProgressCallback* progress = nullptr;  ///< optional; may cancel (throws Cancelled)
};

/// One RIFT descriptor per query point of `cloud` (all points when `queries` is empty), named
/// `rift` for 4 x 8 bins (written as pcl::Histogram<32>'s `histogram[32]`) and `histogram` for
/// other sizes. `tree` is over `cloud` (the search surface); `gradients` holds one intensity
/// gradient per point of `cloud` (compute_intensity_gradient over all points).
///
/// As pcl::RIFTEstimation: every neighbour q within R (the query included) votes its gradient
/// magnitude |g_q| at d = D |q - p| / (R + eps) and g = G theta / (pi + eps), theta the angle
/// between g_q and the direction q - p (pi / 2 for the query itself, 0 when |g_q| = 0), spread
/// linearly over the bins around (d, g) (bin centres at integers; d clipped to [0, D - 1], the
/// angle wrapping around cyclically). The D x G histogram is scaled to unit L2 norm (all zeros
/// stay zeros, as PCL) and stored gradient bin by gradient bin: value [g * D + d] (PCL copies its
/// column-major matrix).
///
/// Invalid (NaN) rows, counted in `invalid`: a non-finite query point (PCL finds no neighbours
/// there and repeats the previous row), or a neighbour whose gradient is not finite (PCL's row is
/// then partly NaN and unnormalised: its squared norm is NaN, so Eigen's normalize() skips it).
/// Results are identical for any thread count.
/// @throws InvalidArgument when radius is not finite and > 0, a bin count is < 1, `gradients` is
///         not one per point of `cloud`, the tree is not over `cloud`, or a query index is out
///         of range.
[[nodiscard]] DescriptorResult compute_rift(const PointCloud& cloud, const KdTree& tree,
                                            std::span<const Eigen::Vector3f> gradients,
                                            const RiftParams& params = {},
                                            std::span<const int> queries = {});

}  // namespace pointkit
