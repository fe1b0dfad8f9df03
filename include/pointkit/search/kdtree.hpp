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
    [[nodiscard]] std::size_t num_queries() const {
        return offsets.empty() ? 0 : offsets.size() - 1;
    }
    [[nodiscard]] std::span<const int> neighbors(std::size_t q) const {
        return {indices.data() + offsets[q], static_cast<std::size_t>(offsets[q + 1] - offsets[q])};
    }
    [[nodiscard]] std::span<const float> distances(std::size_t q) const {
        return {sq_distances.data() + offsets[q],
                static_cast<std::size_t>(offsets[q + 1] - offsets[q])};
    }
};

/// Zeroth, first and second moments of a neighbourhood about an origin, in double precision:
/// enough for a covariance, a centroid or a plane fit without storing the neighbours.
struct NeighborhoodMoments {
    int count = 0;                                     ///< points in the neighbourhood
    Eigen::Vector3d origin = Eigen::Vector3d::Zero();  ///< the moments are about this point
    Eigen::Vector3d sum = Eigen::Vector3d::Zero();     ///< sum of (p - origin) [m]
    Eigen::Matrix3d sum_outer =
        Eigen::Matrix3d::Zero();  ///< sum of (p - origin)(p - origin)^T [m^2]

    /// Centroid of the neighbourhood (undefined when count == 0).
    [[nodiscard]] Eigen::Vector3d centroid() const { return origin + sum / count; }
    /// Covariance normalised by count (as PCL's computeMeanAndCovarianceMatrix).
    [[nodiscard]] Eigen::Matrix3d covariance() const {
        const Eigen::Vector3d mean = sum / count;
        return sum_outer / count - mean * mean.transpose();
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
    /// Position of original point `index` (must be a finite point of the source; throws
    /// InvalidArgument otherwise).
    [[nodiscard]] const Eigen::Vector3f& point(int index) const;
    /// True when original index `index` is a finite point held by the tree.
    [[nodiscard]] bool contains(int index) const;

    /// The k nearest points of `query`, nearest first; returns how many were found (< k when
    /// the tree is smaller). Ties are broken by index, so results are deterministic.
    int knn(const Eigen::Vector3f& query, int k, Indices& indices,
            std::vector<float>& sq_distances) const;

    /// All points closer than `radius` to `query`: squared distance < radius * radius, strictly,
    /// as PCL's FLANN-based search (a point exactly at the radius is not found; radius 0 finds
    /// nothing). With `options.max_results` > 0 only the nearest are kept, and they are always
    /// sorted. Sorted results break distance ties by index; unsorted ones come in the tree's
    /// traversal order, which is deterministic. A non-finite query finds nothing; a negative or
    /// non-finite radius throws InvalidArgument.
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

    /// Moments about `query` of all points closer than `radius` (the set radius() finds),
    /// accumulated during the search without storing the neighbours. The summation order is
    /// the tree's traversal order, so the result is deterministic.
    [[nodiscard]] NeighborhoodMoments radius_moments(const Eigen::Vector3f& query,
                                                     float radius) const;
    /// Moments about `query` of its k nearest points (the set knn() finds), nearest first.
    [[nodiscard]] NeighborhoodMoments knn_moments(const Eigen::Vector3f& query, int k) const;

  private:
    struct Impl;
    std::unique_ptr<Impl> impl_;
};

}  // namespace pointkit
