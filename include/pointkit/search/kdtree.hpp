// SPDX-License-Identifier: BSD-3-Clause
#pragma once
/// @file
/// 3-D k-d tree over a cloud's finite points (nanoflann underneath).

#include <cstdint>
#include <memory>
#include <span>
#include <vector>

#include "pointkit/core/point_cloud.hpp"

namespace pointkit {

struct KdTreeParams {
    int leaf_size = 10;  ///< max points per leaf; 10-20 is a good trade-off for 3-D
};

/// Options of a radius search.
struct RadiusSearchOptions {
    int max_results = 0;  ///< keep only the nearest max_results points (0 = all within radius)
    bool sorted = true;   ///< sort by increasing distance (unsorted is faster)
};

/// Neighbourhoods of many queries in one flat (CSR) layout: the neighbours of query q are
/// indices[offsets[q] .. offsets[q+1]), with their squared distances alongside.
struct NeighborhoodBatch {
    std::vector<int64_t> offsets;  ///< queries + 1 entries
    Indices indices;
    std::vector<float> sq_distances;
    [[nodiscard]] std::size_t num_queries() const { return offsets.empty() ? 0 : offsets.size() - 1; }
    [[nodiscard]] std::span<const int> neighbors(std::size_t q) const {
        return {indices.data() + offsets[q], static_cast<std::size_t>(offsets[q + 1] - offsets[q])};
    }
    [[nodiscard]] std::span<const float> distances(std::size_t q) const {
        return {sq_distances.data() + offsets[q],
                static_cast<std::size_t>(offsets[q + 1] - offsets[q])};
    }
};

/// A k-d tree over the finite points of a cloud. It keeps its own compact copy of those points
/// (it borrows nothing), and every index it returns is an index into the original cloud, so NaN
/// points are simply never found (as PCL's KdTreeFLANN). Distances are squared, as in PCL.
/// Queries are const and thread-safe.
class KdTree {
public:
    /// Builds over the finite positions of `cloud`.
    explicit KdTree(const PointCloud& cloud, const KdTreeParams& params = {});
    /// Builds over the finite entries of `points`.
    explicit KdTree(std::span<const Eigen::Vector3f> points, const KdTreeParams& params = {});
    ~KdTree();
    KdTree(KdTree&&) noexcept;
    KdTree& operator=(KdTree&&) noexcept;
    KdTree(const KdTree&) = delete;
    KdTree& operator=(const KdTree&) = delete;

    /// Number of (finite) points in the tree.
    [[nodiscard]] std::size_t size() const;
    /// Size of the cloud the tree was built from (indices are < this).
    [[nodiscard]] std::size_t source_size() const;
    /// Position of original point `index` (must be a finite point of the source).
    [[nodiscard]] const Eigen::Vector3f& point(int index) const;

    /// The k nearest points of `query`, nearest first; returns how many were found (< k when
    /// the tree is smaller). Ties are broken by index, so results are deterministic.
    int knn(const Eigen::Vector3f& query, int k, Indices& indices,
            std::vector<float>& sq_distances) const;

    /// All points within `radius` of `query` (distance <= radius, as PCL).
    int radius(const Eigen::Vector3f& query, float radius, Indices& indices,
               std::vector<float>& sq_distances, const RadiusSearchOptions& options = {}) const;

    /// kNN for every query (threads: 0 = default). Row q of the result is query q.
    [[nodiscard]] NeighborhoodBatch knn_batch(std::span<const Eigen::Vector3f> queries, int k,
                                              int threads = 0) const;
    /// Radius search for every query.
    [[nodiscard]] NeighborhoodBatch radius_batch(std::span<const Eigen::Vector3f> queries,
                                                 float radius,
                                                 const RadiusSearchOptions& options = {},
                                                 int threads = 0) const;

private:
    struct Impl;
    std::unique_ptr<Impl> impl_;
};

}  // namespace pointkit
