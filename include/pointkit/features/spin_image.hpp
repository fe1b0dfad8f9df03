// SPDX-License-Identifier: BSD-3-Clause
#pragma once
/// @file
/// Spin images (A. E. Johnson, M. Hebert, "Using Spin Images for Efficient Object Recognition in
/// Cluttered 3D Scenes", IEEE TPAMI 21(5), 1999). Matches pcl::SpinImageEstimation.

#include <span>

#include <Eigen/Core>

#include "pointkit/core/point_cloud.hpp"
#include "pointkit/core/progress.hpp"
#include "pointkit/features/descriptor_result.hpp"
#include "pointkit/search/kdtree.hpp"

namespace pointkit {

/// Default image width W of a spin image (PCL's default).
constexpr int kSpinImageWidth = 8;
/// Values of a spin image of width W: (W + 1) alpha rows x (2W + 1) beta columns.
constexpr int spin_image_size(int width) { return (width + 1) * (2 * width + 1); }
/// Length of the default spin image (pcl::Histogram<153>).
constexpr int kSpinImageSize = spin_image_size(kSpinImageWidth);

/// Parameters of compute_spin_image.
struct SpinImageParams {
    float radius = 0.05f;  ///< support radius R [m] (strict: d < R); PCL's setRadiusSearch
    int image_width = kSpinImageWidth;  ///< W >= 1: bins along alpha (and per sign along beta)
    double support_angle_cos = 0.0;     ///< in [0, 1]: a neighbour counts only when |cos| of the
                                        ///< angle between its normal and the query's is >= this;
                                        ///< 0 = every neighbour (PCL's setSupportAngle)
    int min_neighbors = 0;              ///< fewer points within R (query included) give a NaN row
    bool radial = false;   ///< polar structure (PCL's setRadialStructure): alpha = distance,
                           ///< beta = angle to the tangent plane
    bool angular = false;  ///< bins hold the mean angle between the normals (PCL's
                           ///< setAngularDomain) instead of the normalised point count
    int threads = 0;       ///< 0 = default (see set_default_threads)
    const ProgressCallback* progress = nullptr;  ///< optional; may cancel (throws Cancelled)
};

/// One spin image per query point of `cloud` (all points when `queries` is empty), named
/// `spin_image` for the default width (written as pcl::Histogram<153>'s `histogram[153]`) and
/// `histogram` for other widths (pcl::Histogram<N>). `tree` is over `cloud` (the search surface),
/// which needs normals.
///
/// As pcl::SpinImageEstimation: the rotation axis is the query's normal (or rotation_axes[i]: one
/// per query, unit length, as setRotationAxesCloud). Each neighbour q within R (the query itself
/// and points closer than 1e-15 skipped; with support_angle_cos > 0, those whose normals differ
/// by more than the support angle too) at distance d and cos c to the axis has, rectangular:
/// beta = d c (height along the axis), alpha = d sqrt(1 - c^2) (distance from it), both within
/// the bin size b = R / (W sqrt 2) times W; radial: alpha = d, beta = asin(c), b = R / W and a
/// beta bin of pi / (2W). It is spread bilinearly over the four bins around
/// (alpha / b, beta / b + W) of the (W + 1) x (2W + 1) image, stored row by row (alpha rows).
/// The image is then scaled to sum to 1, or, with `angular`, each bin is the vote-weighted mean
/// of acos|cos(normal_q, normal_p)| over its votes (sum / (weight + DBL_EPSILON)).
///
/// Invalid (NaN) rows, counted in `invalid`: a non-finite query point or axis, fewer than
/// min_neighbors points within R (PCL throws and computes nothing), or no neighbour voting (PCL
/// gives NaN too, except when the query is alone, where it gives zeros). Neighbours with a
/// non-finite normal are skipped when normals are compared (support angle or angular); PCL's clamp
/// turns their NaN cosine into 1. Results are identical for any thread count.
/// @throws InvalidArgument when radius is not finite and > 0, image_width < 1,
///         support_angle_cos is outside [0, 1], min_neighbors < 0, the cloud has no normals, the
///         tree is not over `cloud`, a query index is out of range, or `rotation_axes` is neither
///         empty nor one per query.
[[nodiscard]] DescriptorResult compute_spin_image(
    const PointCloud& cloud, const KdTree& tree, const SpinImageParams& params = {},
    std::span<const int> queries = {}, std::span<const Eigen::Vector3f> rotation_axes = {});

}  // namespace pointkit
