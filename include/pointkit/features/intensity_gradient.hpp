// SPDX-License-Identifier: BSD-3-Clause
#pragma once
/// @file
/// Intensity gradients on a surface (the texture input of RIFT: S. Lazebnik, C. Schmid, J. Ponce,
/// "A Sparse Texture Representation Using Local Affine Regions", IEEE TPAMI 27(8), 2005). Matches
/// pcl::IntensityGradientEstimation<pcl::PointXYZI, pcl::Normal, pcl::IntensityGradient>.

#include <span>
#include <vector>

#include <Eigen/Core>

#include "pointkit/core/point_cloud.hpp"
#include "pointkit/core/progress.hpp"
#include "pointkit/core/types.hpp"
#include "pointkit/search/kdtree.hpp"

namespace pointkit {

/// Grey level of an RGB colour as pcl::PointXYZRGBtoXYZI computes it, in float:
/// 0.299 r + 0.587 g + 0.114 b (0..255).
[[nodiscard]] float intensity_from_rgb(const Color& c);

/// One intensity per point: `cloud.intensities` when present, otherwise intensity_from_rgb of
/// `cloud.colors`. @throws InvalidArgument when the cloud has neither (and is not empty).
[[nodiscard]] std::vector<float> point_intensities(const PointCloud& cloud);

/// Parameters of compute_intensity_gradient.
struct IntensityGradientParams {
    float radius = 0.01f;  ///< neighbourhood radius [m] (strict: d < radius); PCL's setRadiusSearch
    int threads = 0;       ///< 0 = default (see set_default_threads)
    const ProgressCallback* progress = nullptr;  ///< optional; may cancel (throws Cancelled)
};

/// Gradients, one per query, and how many are NaN.
struct IntensityGradientResult {
    std::vector<Eigen::Vector3f> gradients;  ///< intensity units per metre, in the tangent plane
    std::size_t invalid = 0;                 ///< gradients that are NaN
};

/// The intensity gradient at each query point of `cloud` (all points when `queries` is empty),
/// projected onto the tangent plane of the query's normal. `tree` is over `cloud` (the search
/// surface), which needs normals and intensities (see point_intensities).
///
/// As PCL: with the N neighbours within `radius` (the query included), their centroid c and mean
/// intensity m, the least-squares gradient x solves A x = b with A = sum (p - c)(p - c)^T and
/// b = sum (p - c)(I_p - m) over the neighbours with a finite intensity, through PCL's float
/// eigen decomposition of A (pcl::eigen33; a zero eigenvalue contributes nothing), and the result
/// is (I - n n^T) x for the query's normal n.
///
/// NaN gradients, counted in `invalid`: a non-finite query point, fewer than 3 neighbours, or a
/// non-finite normal (NaN propagates as in PCL). Results are identical for any thread count.
/// @throws InvalidArgument when radius is not finite and > 0, the cloud has no normals or no
///         intensity source, the tree is not over `cloud`, or a query index is out of range.
[[nodiscard]] IntensityGradientResult compute_intensity_gradient(
    const PointCloud& cloud, const KdTree& tree, const IntensityGradientParams& params = {},
    std::span<const int> queries = {});

}  // namespace pointkit
