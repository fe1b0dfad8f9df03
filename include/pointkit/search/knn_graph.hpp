// SPDX-License-Identifier: BSD-3-Clause
#pragma once
/// @file
/// The k nearest neighbours of every point of a cloud among the cloud's own points (a k-NN
/// graph), the neighbourhoods of per-point covariances and normals. Faster than one
/// KdTree::knn per point because each point's search starts at its own leaf (the point is in
/// the tree): its neighbours are mostly there and in the leaves next to it, so the search walks
/// up from the leaf and stops as soon as an ancestor's box holds the ball of the k-th distance,
/// instead of descending from the root and backtracking (the "cached k-d tree" of Nüchter,
/// Lingemann, Hertzberg, 3DIM 2007, with a start that is known exactly). Points are visited
/// leaf by leaf, so consecutive searches touch the same memory.

#include <functional>
#include <span>

#include <Eigen/Core>

#include "pointkit/search/kdtree.hpp"

namespace pointkit {

/// One row of the graph: the neighbours of one point, nearest first.
using KnnVisitor =
    std::function<void(int point, std::span<const int> indices, std::span<const float> sq_dists)>;

/// Calls `visit` once for every finite point of `points` with its k nearest finite points,
/// exactly the row KdTree(points).knn(points[point], k, ...) returns: the same indices (into
/// `points`) and squared distances (float, ((dx^2 + dy^2) + dz^2), the tree's metric), nearest
/// first with ties broken by index (so the point itself, or its lowest-indexed duplicate,
/// comes first). A row has fewer than k entries only when there are fewer than k finite
/// points. `visit` runs on worker threads, concurrently, in an order that depends on the
/// thread count: it should write only to the slot of `point`. Non-finite points are not
/// visited.
/// @throws InvalidArgument when k < 0; rethrows the first exception thrown by `visit`.
void for_each_knn(std::span<const Eigen::Vector3f> points, int k, const KnnVisitor& visit,
                  int threads = 0);

/// The rows of for_each_knn as one batch: row i belongs to points[i] (empty when it is not
/// finite). Identical for any thread count.
/// @throws InvalidArgument when k < 0.
[[nodiscard]] NeighborhoodBatch knn_graph(std::span<const Eigen::Vector3f> points, int k,
                                          int threads = 0);

}  // namespace pointkit
