// SPDX-License-Identifier: BSD-3-Clause
#pragma once
/// @file
/// Euclidean cluster extraction: connected components of the graph linking points closer than a
/// tolerance (R. B. Rusu, "Semantic 3D Object Maps for Everyday Manipulation in Human Living
/// Environments", PhD thesis, TU Muenchen 2009, section 6.2). Gives exactly the partition of
/// pcl::EuclideanClusterExtraction (pcl/segmentation/extract_clusters.h) on the same input.

#include <cstddef>
#include <cstdint>
#include <limits>
#include <span>
#include <vector>

#include "pointkit/core/point_cloud.hpp"
#include "pointkit/core/progress.hpp"
#include "pointkit/search/kdtree.hpp"

namespace pointkit {

/// Parameters of extract_euclidean_clusters (PCL's defaults for the sizes).
struct EuclideanClusterParams {
    float tolerance =
        0.02f;  ///< points closer than this (<=, as the tree's radius search) join [m]
    int min_cluster_size = 1;  ///< smaller components are dropped (>= 1)
    int max_cluster_size = std::numeric_limits<int>::max();  ///< larger ones are dropped too
    int threads = 0;                             ///< 0 = default; the partition never depends on it
    const ProgressCallback* progress = nullptr;  ///< optional; may cancel (throws Cancelled)
};

/// Clusters found, in PCL's order.
struct ClusterResult {
    /// Point indices (into the cloud) of each kept cluster, each ascending; clusters by
    /// decreasing size, equal sizes by increasing first index (PCL leaves ties unspecified).
    std::vector<Indices> clusters;
    std::size_t components = 0;         ///< connected components before the size limits
    std::size_t dropped_too_small = 0;  ///< components below min_cluster_size
    std::size_t dropped_too_large = 0;  ///< components above max_cluster_size (dropped whole)
    std::size_t clustered_points = 0;   ///< points in the kept clusters
};

/// Euclidean clusters of the finite points of `cloud` (or of `indices`); `tree` must be built
/// over `cloud` (any cloud with the same size; typically KdTree(cloud)).
///
/// Two points are linked when their distance is <= tolerance; a cluster is a connected
/// component of that graph (exactly what PCL's flood fill from each unprocessed point finds).
/// With `indices`, only points in `indices` take part, neither as members nor as bridges (as
/// PCL builds its tree over the indices). A component larger than max_cluster_size is dropped
/// whole, its points not reused, exactly as PCL. Non-finite points are never clustered (PCL
/// would report each as a one-point cluster when min_cluster_size is 1).
///
/// Implementation: radius searches for all points in parallel (blocks, unsorted), then a serial
/// union-find; the result is identical for any thread count.
/// @throws InvalidArgument for tolerance not finite and > 0, min_cluster_size < 1,
///         max_cluster_size < min_cluster_size, a tree over a cloud of another size, or an
///         index out of range.
[[nodiscard]] ClusterResult extract_euclidean_clusters(const PointCloud& cloud, const KdTree& tree,
                                                       const EuclideanClusterParams& params = {},
                                                       std::span<const int> indices = {});

/// Per-point labels from clusters: label c + 1 for points of clusters[c], 0 for the rest (the
/// layout written to PointCloud::labels by the CLI).
[[nodiscard]] std::vector<uint32_t> cluster_labels(std::size_t cloud_size,
                                                   const std::vector<Indices>& clusters);

}  // namespace pointkit
