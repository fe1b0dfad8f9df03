// SPDX-License-Identifier: BSD-3-Clause
#pragma once
/// @file
/// SHOT, Signature of Histograms of OrienTations (F. Tombari, S. Salti, L. Di Stefano, "Unique
/// Signatures of Histograms for Local Surface Description", ECCV 2010), and its colour variant
/// (F. Tombari, S. Salti, L. Di Stefano, "A Combined Texture-Shape Descriptor for Enhanced 3D
/// Feature Matching", ICIP 2011). Match pcl::SHOTEstimation(OMP) and pcl::SHOTColorEstimation(OMP).

#include <span>

#include <Eigen/Core>

#include "pointkit/core/point_cloud.hpp"
#include "pointkit/core/progress.hpp"
#include "pointkit/features/descriptor_result.hpp"
#include "pointkit/search/kdtree.hpp"

namespace pointkit {

/// Spatial volumes of the SHOT grid: 8 azimuth x 2 elevation x 2 radial sectors.
constexpr int kShotVolumes = 32;
/// Cosine bins per volume of the shape histogram (PCL stores one more slot per volume).
constexpr int kShotShapeBins = 10;
/// Colour-distance bins per volume of the colour histogram (likewise one more slot).
constexpr int kShotColorBins = 30;
/// Length of SHOT (pcl::SHOT352).
constexpr int kShotSize = kShotVolumes * (kShotShapeBins + 1);
/// Length of colour SHOT (pcl::SHOT1344): the shape part, then the colour part.
constexpr int kShotColorSize = kShotSize + kShotVolumes * (kShotColorBins + 1);

/// Parameters of compute_shot and compute_shot_color.
struct ShotParams {
    float radius = 0.05f;     ///< support radius R [m] (strict: d < R)
    float lrf_radius = 0.0f;  ///< radius of the SHOT local reference frame [m]; 0 = radius
    int threads = 0;          ///< 0 = default (see set_default_threads)
    const ProgressCallback* progress = nullptr;  ///< optional; may cancel (throws Cancelled)
};

/// One 352-value SHOT (name `shot`) per query point of `cloud` (all points when `queries` is
/// empty). `tree` is over `cloud` (the search surface); the neighbours' normals are used.
///
/// As pcl::SHOTEstimation: each query gets its SHOT local reference frame (compute_shot_lrf with
/// `lrf_radius`), unless `frames` gives one per query (row 0 x, row 1 y, row 2 z axis; e.g. from
/// compute_board_lrf). Every neighbour q closer than R, other than the query itself, votes with
/// cos(angle between its normal and the frame's z axis) into one of 32 volumes (8 azimuth
/// sectors of 45 deg, 2 elevations, 2 radii split at R/2) and one of 10 cosine bins, with
/// quadrilinear interpolation over cosine, radius, elevation and azimuth; the histogram is then
/// scaled to unit L2 norm. Neighbours with a non-finite normal are skipped.
///
/// The descriptor's frames (Descriptors::frames) hold each row's frame (NaN when invalid).
/// Invalid (NaN) rows, counted in `invalid`: a non-finite query point, an invalid frame (fewer
/// than 5 neighbours besides the query within lrf_radius, as SHOT LRF), fewer than 5 neighbours
/// within R (query included), or an all-zero histogram (every neighbour's normal non-finite).
/// Results are identical for any thread count.
/// @throws InvalidArgument when radius or lrf_radius is not finite and > 0 (lrf_radius may be 0),
///         the cloud has no normals, the tree is not over `cloud`, a query index is out of range,
///         or `frames` is neither empty nor one per query.
[[nodiscard]] DescriptorResult compute_shot(const PointCloud& cloud, const KdTree& tree,
                                            const ShotParams& params = {},
                                            std::span<const int> queries = {},
                                            std::span<const Eigen::Matrix3f> frames = {});

/// One 1344-value colour SHOT (name `shot_color`) per query: the 352 shape values of
/// compute_shot, then 32 volumes x (30 + 1) slots of the colour histogram, interpolated alike, on
/// the distance |L - L_p| + (|a - a_p| + |b - b_p|) / 2, divided by 3, between the CIELab colours
/// (L / 100, a / 120, b / 120; D65 white; PCL's look-up tables) of the neighbour and the query;
/// the whole 1344 vector is scaled to unit L2 norm. As pcl::SHOTColorEstimation, except that
/// colours at the top of the XYZ range, where PCL reads past its 4000-entry table, use the last
/// entry. Needs `cloud.colors`; otherwise as compute_shot.
[[nodiscard]] DescriptorResult compute_shot_color(const PointCloud& cloud, const KdTree& tree,
                                                  const ShotParams& params = {},
                                                  std::span<const int> queries = {},
                                                  std::span<const Eigen::Matrix3f> frames = {});

}  // namespace pointkit
