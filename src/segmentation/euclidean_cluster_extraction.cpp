// SPDX-License-Identifier: BSD-3-Clause
// Euclidean clusters as connected components (pcl::extractEuclideanClusters computes the same
// components by a breadth-first flood fill, one sorted radius search per point, serially).
#include "pointkit/segmentation/euclidean_cluster_extraction.hpp"

#include <algorithm>
#include <cmath>
#include <numeric>
#include <string>

#include "pointkit/core/error.hpp"
#include "pointkit/core/parallel.hpp"

namespace pointkit {

namespace {

/// Queries per radius_batch call: bounds the memory of the neighbour lists (dense scans have
/// hundreds of neighbours per point) while keeping the threads busy.
constexpr std::size_t kBlock = 16384;
constexpr std::string_view kStage = "euclidean clusters";

/// Disjoint sets with path halving and union by size.
class DisjointSets {
  public:
    explicit DisjointSets(std::size_t n) : parent_(n), size_(n, 1) {
        std::iota(parent_.begin(), parent_.end(), 0);
    }
    int find(int x) {
        while (parent_[static_cast<std::size_t>(x)] != x) {
            auto& p = parent_[static_cast<std::size_t>(x)];
            p = parent_[static_cast<std::size_t>(p)];
            x = p;
        }
        return x;
    }
    void unite(int a, int b) {
        a = find(a);
        b = find(b);
        if (a == b) return;
        if (size_[static_cast<std::size_t>(a)] < size_[static_cast<std::size_t>(b)])
            std::swap(a, b);
        parent_[static_cast<std::size_t>(b)] = a;
        size_[static_cast<std::size_t>(a)] += size_[static_cast<std::size_t>(b)];
    }

  private:
    std::vector<int> parent_;
    std::vector<int> size_;
};

void validate(const PointCloud& cloud, const KdTree& tree, const EuclideanClusterParams& p) {
    const std::string who = "extract_euclidean_clusters: ";
    if (!(p.tolerance > 0.0f) || !std::isfinite(p.tolerance))
        throw InvalidArgument(who + "tolerance must be finite and > 0, got " +
                              std::to_string(p.tolerance));
    if (p.min_cluster_size < 1)
        throw InvalidArgument(who + "min_cluster_size must be >= 1, got " +
                              std::to_string(p.min_cluster_size));
    if (p.max_cluster_size < p.min_cluster_size)
        throw InvalidArgument(who + "max_cluster_size (" + std::to_string(p.max_cluster_size) +
                              ") must be >= min_cluster_size (" +
                              std::to_string(p.min_cluster_size) + ")");
    if (tree.source_size() != cloud.size())
        throw InvalidArgument(who + "the tree was built over " +
                              std::to_string(tree.source_size()) + " points, the cloud has " +
                              std::to_string(cloud.size()));
}

}  // namespace

ClusterResult extract_euclidean_clusters(const PointCloud& cloud, const KdTree& tree,
                                         const EuclideanClusterParams& params,
                                         std::span<const int> indices) {
    validate(cloud, tree, params);
    const std::size_t n = cloud.size();

    // Members: finite points (in `indices` when given), in increasing index order.
    std::vector<uint8_t> member(n, 0);
    if (indices.empty()) {
        for (std::size_t i = 0; i < n; ++i) member[i] = is_finite(cloud.positions[i]) ? 1 : 0;
    } else {
        for (const int i : indices) {
            if (i < 0 || static_cast<std::size_t>(i) >= n)
                throw InvalidArgument("extract_euclidean_clusters: index " + std::to_string(i) +
                                      " out of range for " + std::to_string(n) + " points");
            const auto u = static_cast<std::size_t>(i);
            member[u] = is_finite(cloud.positions[u]) ? 1 : 0;
        }
    }
    Indices points;
    for (std::size_t i = 0; i < n; ++i)
        if (member[i] != 0) points.push_back(static_cast<int>(i));

    ClusterResult result;
    if (points.empty()) return result;

    DisjointSets sets(n);
    RadiusSearchOptions ropt;
    ropt.sorted = false;
    std::vector<Eigen::Vector3f> queries;
    queries.reserve(std::min(kBlock, points.size()));
    const bool report = params.progress != nullptr && *params.progress;
    for (std::size_t begin = 0; begin < points.size(); begin += kBlock) {
        const std::size_t end = std::min(points.size(), begin + kBlock);
        queries.clear();
        for (std::size_t q = begin; q < end; ++q)
            queries.push_back(cloud.positions[static_cast<std::size_t>(points[q])]);
        const NeighborhoodBatch batch =
            tree.radius_batch(queries, params.tolerance, ropt, params.threads);
        for (std::size_t q = 0; q < queries.size(); ++q) {
            const int self = points[begin + q];
            for (const int j : batch.neighbors(q)) {
                // Each edge is seen from both ends; unite once, from the larger index.
                if (j < self && member[static_cast<std::size_t>(j)] != 0) sets.unite(self, j);
            }
        }
        if (report) {
            report_progress(*params.progress,
                            static_cast<double>(end) / static_cast<double>(points.size()), kStage);
        }
    }

    // Components in order of their smallest index; members come out ascending.
    std::vector<int> slot(n, -1);
    std::vector<Indices> components;
    for (const int p : points) {
        const int root = sets.find(p);
        auto& s = slot[static_cast<std::size_t>(root)];
        if (s < 0) {
            s = static_cast<int>(components.size());
            components.emplace_back();
        }
        components[static_cast<std::size_t>(s)].push_back(p);
    }
    result.components = components.size();
    for (auto& c : components) {
        const auto size = static_cast<int64_t>(c.size());
        if (size < params.min_cluster_size) {
            ++result.dropped_too_small;
        } else if (size > params.max_cluster_size) {
            ++result.dropped_too_large;
        } else {
            result.clustered_points += c.size();
            result.clusters.push_back(std::move(c));
        }
    }
    // PCL sorts by decreasing size; the stable sort keeps equal sizes by first index.
    std::stable_sort(result.clusters.begin(), result.clusters.end(),
                     [](const Indices& a, const Indices& b) { return a.size() > b.size(); });
    return result;
}

std::vector<uint32_t> cluster_labels(std::size_t cloud_size, const std::vector<Indices>& clusters) {
    std::vector<uint32_t> labels(cloud_size, 0);
    for (std::size_t c = 0; c < clusters.size(); ++c) {
        for (const int i : clusters[c]) {
            if (i < 0 || static_cast<std::size_t>(i) >= cloud_size)
                throw InvalidArgument("cluster_labels: index " + std::to_string(i) +
                                      " out of range for " + std::to_string(cloud_size) +
                                      " points");
            labels[static_cast<std::size_t>(i)] = static_cast<uint32_t>(c + 1);
        }
    }
    return labels;
}

}  // namespace pointkit
