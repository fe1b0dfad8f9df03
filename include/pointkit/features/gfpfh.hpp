// SPDX-License-Identifier: BSD-3-Clause
#pragma once
/// @file
/// Global Fast Point Feature Histogram (R. B. Rusu, A. Holzbach, M. Beetz, G. Bradski, "Detecting
/// and Segmenting Objects for Mobile Manipulation", ICCV Workshops 2009). Matches
/// pcl::GFPFHEstimation (GFPFHSignature16).

#include <cstdint>
#include <span>
#include <vector>

#include "pointkit/core/point_cloud.hpp"
#include "pointkit/core/progress.hpp"
#include "pointkit/features/descriptor_result.hpp"
#include "pointkit/features/grsd.hpp"
#include "pointkit/search/kdtree.hpp"

namespace pointkit {

/// Length of a GFPFH descriptor (PCL's GFPFHSignature16).
constexpr int kGfpfhSize = 16;

/// Parameters of compute_gfpfh (PCL's defaults).
struct GfpfhParams {
    double leaf_size = 0.01;  ///< octree leaf edge [m] (setOctreeLeafSize)
    /// Point labels run from 1 to `classes`; 0 is also the label of an empty cell, so a point
    /// labelled 0 makes its cell look empty to its neighbours (setNumberOfClasses).
    uint32_t classes = 16;
    int threads = 0;  ///< 0 = default; results never depend on it
    const ProgressCallback* progress = nullptr;
};

/// The 16-bin GFPFH (name `gfpfh`) of the whole `cloud`, one row, from one label per point.
///
/// As pcl::GFPFHEstimation: the finite points go into PCL's octree of leaf `leaf_size` (its
/// bounding box grown from the first point exactly as pcl::octree::OctreePointCloud does, so
/// the cells are PCL's); each occupied cell takes the most frequent label of its points (the
/// smallest on a tie). For every pair of occupied cells (i < j in the octree's depth-first
/// order) the segment between their centres is walked in steps of half a leaf, and the labels
/// of the cells it crosses (0 for empty ones) give a transition histogram: the counts of
/// consecutive label pairs {a, b}, a <= b, over the (classes + 1) x (classes + 1) upper
/// triangle. Each line's histogram-intersection similarity to the mean of all lines' histograms
/// (sum of min(h, mean) over the bins, divided by their number) is then binned over [min, max]
/// of all lines into 16 bins, and the descriptor is those counts (it sums to the number of
/// cell pairs, n (n - 1) / 2).
///
/// Fewer than two occupied cells give a NaN row (PCL reads past an empty vector). When every
/// line has the same similarity, all counts go to the last bin (what PCL's 0 / 0 bin index
/// gives on x86-64). Time is quadratic in the number of occupied cells, as PCL's; memory is
/// linear in the number of transitions found.
/// @throws InvalidArgument when leaf_size is not finite and > 0, classes is 0, `labels` does
///         not have one entry per point, or a label exceeds `classes`.
[[nodiscard]] DescriptorResult compute_gfpfh(const PointCloud& cloud,
                                             std::span<const uint32_t> labels,
                                             const GfpfhParams& params = {});

/// Per-point surface-type labels for GFPFH from RSD (the labelling GRSD uses): the RSD radii of
/// every point over `cloud` (with normals; `tree` over it) at `radius`, classified by
/// rsd_surface_type, plus 1 so that no point is labelled 0 (empty): 1 noise/corner, 2 plane,
/// 3 cylinder, 4 sphere, 5 edge; 0 for non-finite points. Use with classes >= 5.
/// @throws InvalidArgument as compute_rsd.
[[nodiscard]] std::vector<uint32_t> rsd_surface_labels(const PointCloud& cloud, const KdTree& tree,
                                                       float radius, int threads = 0);

}  // namespace pointkit
