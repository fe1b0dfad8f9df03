// SPDX-License-Identifier: BSD-3-Clause
#pragma once
/// @file
/// Viewpoint Feature Histogram of a cluster (R. B. Rusu, G. Bradski, R. Thibaux, J. Hsu, "Fast 3D
/// Recognition and Pose Using the Viewpoint Feature Histogram", IROS 2010). Matches
/// pcl::VFHEstimation.

#include <optional>
#include <span>

#include "pointkit/core/point_cloud.hpp"
#include "pointkit/features/descriptor_result.hpp"

namespace pointkit {

/// Bins of each of the four pair-feature histograms of VFH (f1, f2, f3, distance).
constexpr int kVfhBinsPerFeature = 45;
/// Bins of the viewpoint component of VFH.
constexpr int kVfhViewpointBins = 128;
/// Length of a VFH descriptor (PCL's VFHSignature308).
constexpr int kVfhSize = 4 * kVfhBinsPerFeature + kVfhViewpointBins;

/// Parameters of compute_vfh. Defaults are PCL's.
struct VfhParams {
    Eigen::Vector3f viewpoint = Eigen::Vector3f::Zero();  ///< sensor position [m]
    /// Scale the pair-feature bins by 100 / (n - 1) and the viewpoint bins by 100 / n (n
    /// points); otherwise every point counts 1 (PCL's setNormalizeBins).
    bool normalize_bins = true;
    /// Distance bins over [0, d_max] (scale invariant; see compute_vfh for d_max) instead of
    /// 1 cm bins (PCL's setNormalizeDistance).
    bool normalize_distances = false;
    /// Fill the distance histogram (PCL's setFillSizeComponent); it stays 0 otherwise.
    bool size_component = false;
    /// Use this point instead of the cluster's centroid [m] (PCL's setCentroidToUse).
    std::optional<Eigen::Vector3f> centroid = std::nullopt;
    /// Use this vector instead of the mean of the normals (PCL's setNormalToUse).
    std::optional<Eigen::Vector3f> normal = std::nullopt;
};

/// The 308-bin VFH (name `vfh`) of the cluster `indices` of `cloud` (all points when empty), as
/// one descriptor row.
///
/// As pcl::VFHEstimation: with c the centroid of the cluster's points (float sums, as PCL) and
/// n_c the mean of their normals (not renormalised), every point p_i gives the pair feature of
/// (c, n_c) and (p_i, n_i) (compute_pair_features); f1, f2 and f3 are each binned into 45 bins
/// as angles over [-pi, pi] — PCL's binning of all three, which leaves the cosines f2 and f3 in
/// the middle 15 bins — each count weighted 100 / (n - 1). The distance histogram (bins 135 to
/// 179) bins |p_i - c| with 1 cm bins (rounded, clamped to 44) or, with normalize_distances,
/// floor(45 |p_i - c| / d_max). The viewpoint component (bins 180 to 307) bins
/// (n_i . d + 1) / 2 over 128 bins, weighted 100 / n, with d the unit direction from c to the
/// viewpoint. Points whose pair feature is undefined (at c, or with n_c along p_i - c) are left
/// out of the first four histograms but not of the viewpoint component.
///
/// PCL's homogeneous coordinates are reproduced, since they change the numbers: with the
/// computed centroid (whose fourth coordinate PCL sets to 1), d is the unit vector of
/// (viewpoint - c, -1) and d_max = sqrt(max_i |p_i - c|^2 + 1) [m]; with a given centroid both
/// are the plain 3-D quantities.
///
/// Only points with a finite position and normal take part (PCL has no such check and bins NaN
/// features); fewer than 2 such points give a NaN row (`invalid` = 1).
/// @throws InvalidArgument when the cloud has no normals, an index is out of range, or the
///         viewpoint, centroid or normal given is not finite.
[[nodiscard]] DescriptorResult compute_vfh(const PointCloud& cloud, const VfhParams& params = {},
                                           std::span<const int> indices = {});

}  // namespace pointkit
