// SPDX-License-Identifier: BSD-3-Clause
#pragma once
/// @file
/// 3D Shape Context (A. Frome, D. Huber, R. Kolluri, T. Bulow, J. Malik, "Recognizing Objects in
/// Range Data Using Regional Point Descriptors", ECCV 2004) and Unique Shape Context (F. Tombari,
/// S. Salti, L. Di Stefano, "Unique Shape Context for 3D Data Description", ACM 3DOR 2010).
/// Match pcl::ShapeContext3DEstimation and pcl::UniqueShapeContext.

#include <cstdint>
#include <span>

#include <Eigen/Core>

#include "pointkit/core/point_cloud.hpp"
#include "pointkit/core/progress.hpp"
#include "pointkit/features/descriptor_result.hpp"
#include "pointkit/search/kdtree.hpp"

namespace pointkit {

/// Azimuth bins of 3DSC (30 deg each), as pcl::ShapeContext3DEstimation.
constexpr int k3dscAzimuthBins = 12;
/// Elevation bins of 3DSC (180 / 11 deg each).
constexpr int k3dscElevationBins = 11;
/// Log-spaced radial shells of 3DSC.
constexpr int k3dscRadiusBins = 15;
/// Length of 3DSC (pcl::ShapeContext1980).
constexpr int k3dscSize = k3dscAzimuthBins * k3dscElevationBins * k3dscRadiusBins;
/// Seed of PCL's x-axis generator (std::mt19937) when ShapeContext3DEstimation(random = false).
constexpr uint32_t k3dscPclSeed = 12345u;

/// Parameters of compute_3dsc.
struct ShapeContextParams {
    float radius = 0.05f;     ///< support radius R [m] (strict: d < R); PCL's setRadiusSearch
    float min_radius = 0.0f;  ///< inner radius r_min of the first shell [m], in (0, R); 0 = R / 10
    float point_density_radius = 0.0f;  ///< radius of the local density count [m]; 0 = R / 5
    uint32_t seed = k3dscPclSeed;       ///< seed of the random x axes (see compute_3dsc)
    int threads = 0;                    ///< 0 = default (see set_default_threads)
    const ProgressCallback* progress = nullptr;  ///< optional; may cancel (throws Cancelled)
};

/// One 1980-value 3D shape context (name `3dsc`) per query point of `cloud` (all points when
/// `queries` is empty). `tree` is over `cloud` (the search surface), which needs normals.
///
/// As pcl::ShapeContext3DEstimation: the frame's z axis is the normal of the query's nearest
/// neighbour within R (the query itself when it is in the cloud); its x axis is a random direction
/// orthogonal to z. Every neighbour q with 0 < |q - p| < R falls into bin (azimuth l, elevation k,
/// shell j) = index l * 165 + k * 15 + j: azimuth of q's projection on the tangent plane from x
/// (12 bins over [0, 360) deg, counter-clockwise about z), angle between q - p and z (11 bins over
/// [0, 180] deg) and |q - p| against the shells r_j = exp(ln r_min + j / 15 ln(R / r_min)) (the
/// first shell also holds d < r_min). It adds 1 / (rho_q V^(1/3)), rho_q the number of cloud
/// points closer than point_density_radius to q (q included) and V the bin's volume (eq. (1)).
/// The descriptor is not normalised and, as in PCL 1.13, not shifted over the 12 azimuth
/// rotations (the paper's matching compares all 12; PCL's code for that is commented out).
///
/// The x axes: with `x_axes` empty, PCL's draws are reproduced exactly: a std::mt19937 seeded with
/// `seed` gives, for each valid query in order, three uniform floats u in [0, 1) (libstdc++'s
/// std::uniform_real_distribution<float>: u = float(g()) / 2^32, g() the 32-bit output); x = u
/// with one coordinate solved for x . z = 0 (z, else y, else x: the first where z is non-zero),
/// normalised. Rows therefore depend on which other rows are valid, but not on the thread count
/// (the draws are made before the parallel pass). With `x_axes` (one per query, each orthogonal to
/// that query's normal; a query's axis is used as given, only y = z x x is derived) the caller
/// fixes the frames, e.g. to make the descriptor repeatable under motion. The frames are not
/// returned (PCL writes zeros into rf because they are not repeatable); Descriptors::frames stays
/// empty.
///
/// Invalid (NaN) rows, counted in `invalid`, as PCL: a non-finite query point, no cloud point
/// within R, or a non-finite normal at the nearest one. A query whose only neighbour is itself
/// has a valid all-zero row (as PCL). Results are identical for any thread count.
/// @throws InvalidArgument when radius, min_radius or point_density_radius is not finite and > 0
///         (the last two may be 0), min_radius >= radius, the cloud has no normals, the tree is
///         not over `cloud`, a query index is out of range, or `x_axes` is neither empty nor one
///         per query.
[[nodiscard]] DescriptorResult compute_3dsc(const PointCloud& cloud, const KdTree& tree,
                                            const ShapeContextParams& params = {},
                                            std::span<const int> queries = {},
                                            std::span<const Eigen::Vector3f> x_axes = {});

/// Azimuth bins of USC (360 / 14 deg each), as pcl::UniqueShapeContext.
constexpr int kUscAzimuthBins = 14;
/// Elevation bins of USC (180 / 14 deg each).
constexpr int kUscElevationBins = 14;
/// Log-spaced radial shells of USC.
constexpr int kUscRadiusBins = 10;
/// Length of USC (pcl::UniqueShapeContext1960).
constexpr int kUscSize = kUscAzimuthBins * kUscElevationBins * kUscRadiusBins;

/// Parameters of compute_usc.
struct UniqueShapeContextParams {
    float radius = 0.05f;     ///< support radius R [m] (strict: d < R); PCL's setRadiusSearch
    float min_radius = 0.0f;  ///< inner radius r_min of the first shell [m], in (0, R); 0 = R / 10
    float point_density_radius = 0.0f;  ///< radius of the local density count [m]; 0 = R / 5
    float lrf_radius = 0.0f;            ///< radius of the SHOT local reference frame [m] (PCL's
                                        ///< setLocalRadius); 0 = radius
    int threads = 0;                    ///< 0 = default (see set_default_threads)
    const ProgressCallback* progress = nullptr;  ///< optional; may cancel (throws Cancelled)
};

/// One 1960-value unique shape context (name `usc`) per query point of `cloud` (all points when
/// `queries` is empty). `tree` is over `cloud` (the search surface); normals are not used.
///
/// As pcl::UniqueShapeContext: each query gets its SHOT local reference frame (compute_shot_lrf
/// with `lrf_radius`), unless `frames` gives one per query (row 0 x, row 1 y, row 2 z axis). The
/// neighbours are binned as in compute_3dsc with that frame's x and z axes, on a 14 azimuth x 14
/// elevation x 10 shell grid (index l * 140 + k * 10 + j) with the same density and volume
/// weights; being in a repeatable frame, the descriptor is invariant under rigid motion. The
/// frames are returned in Descriptors::frames (NaN when invalid; PCL writes zeros there).
///
/// Invalid (NaN) rows, counted in `invalid`, as PCL: a non-finite query point or an invalid frame
/// (fewer than 5 neighbours besides the query within lrf_radius). A query whose only neighbour
/// within R is itself has a valid all-zero row (as PCL). Results are identical for any thread
/// count.
/// @throws InvalidArgument when radius, min_radius, point_density_radius or lrf_radius is not
///         finite and > 0 (all but radius may be 0), min_radius >= radius, the tree is not over
///         `cloud`, a query index is out of range, or `frames` is neither empty nor one per query.
[[nodiscard]] DescriptorResult compute_usc(const PointCloud& cloud, const KdTree& tree,
                                           const UniqueShapeContextParams& params = {},
                                           std::span<const int> queries = {},
                                           std::span<const Eigen::Matrix3f> frames = {});

}  // namespace pointkit
