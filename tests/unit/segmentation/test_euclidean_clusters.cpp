// SPDX-License-Identifier: BSD-3-Clause
#include <algorithm>
#include <limits>
#include <random>
#include <set>

#include <gtest/gtest.h>

#include "pointkit/core/error.hpp"
#include "pointkit/segmentation/euclidean_cluster_extraction.hpp"
#include "synthetic.hpp"

namespace pointkit {
namespace {

/// PCL's flood fill, brute force, with its size rule (reference implementation).
std::set<Indices> brute_force_clusters(const PointCloud& cloud, float tol, int min_size,
                                       int max_size) {
    const std::size_t n = cloud.size();
    std::vector<bool> processed(n, false);
    std::set<Indices> out;
    for (std::size_t i = 0; i < n; ++i) {
        if (processed[i] || !is_finite(cloud.positions[i])) continue;
        Indices queue{static_cast<int>(i)};
        processed[i] = true;
        for (std::size_t q = 0; q < queue.size(); ++q) {
            const auto& p = cloud.positions[static_cast<std::size_t>(queue[q])];
            for (std::size_t j = 0; j < n; ++j) {
                if (processed[j] || !is_finite(cloud.positions[j])) continue;
                if ((cloud.positions[j] - p).squaredNorm() <= tol * tol) {
                    processed[j] = true;
                    queue.push_back(static_cast<int>(j));
                }
            }
        }
        const auto s = static_cast<int>(queue.size());
        if (s >= min_size && s <= max_size) {
            std::sort(queue.begin(), queue.end());
            out.insert(queue);
        }
    }
    return out;
}

PointCloud blobs(std::mt19937& rng) {
    PointCloud cloud;
    std::normal_distribution<float> g(0.0f, 0.05f);
    const int sizes[] = {400, 250, 120, 30, 5, 1};
    for (int b = 0; b < 6; ++b) {
        const Eigen::Vector3f c(static_cast<float>(b), 0.0f, 0.0f);
        for (int i = 0; i < sizes[b]; ++i)
            cloud.positions.push_back(c + Eigen::Vector3f(g(rng), g(rng), g(rng)));
    }
    std::shuffle(cloud.positions.begin(), cloud.positions.end(), rng);
    cloud.positions[7] = Eigen::Vector3f::Constant(std::numeric_limits<float>::quiet_NaN());
    testing::finish(cloud, rng);
    return cloud;
}

TEST(EuclideanClusters, MatchesBruteForceFloodFill) {
    std::mt19937 rng(11);
    const PointCloud cloud = blobs(rng);
    const KdTree tree(cloud);
    for (const float tol : {0.02f, 0.05f, 0.1f}) {
        for (const auto& [mn, mx] : {std::pair{1, 100000}, std::pair{10, 200}, std::pair{50, 50}}) {
            const ClusterResult r = extract_euclidean_clusters(
                cloud, tree, {.tolerance = tol, .min_cluster_size = mn, .max_cluster_size = mx});
            const std::set<Indices> expected = brute_force_clusters(cloud, tol, mn, mx);
            const std::set<Indices> got(r.clusters.begin(), r.clusters.end());
            EXPECT_EQ(got, expected) << "tol " << tol << " min " << mn << " max " << mx;
            for (std::size_t c = 1; c < r.clusters.size(); ++c)
                EXPECT_GE(r.clusters[c - 1].size(), r.clusters[c].size());
            for (const auto& c : r.clusters) EXPECT_TRUE(std::is_sorted(c.begin(), c.end()));
            EXPECT_EQ(r.components, r.clusters.size() + r.dropped_too_small + r.dropped_too_large);
        }
    }
}

TEST(EuclideanClusters, OversizedSeedClusterDroppedWhole) {
    std::mt19937 rng(12);
    const PointCloud cloud = blobs(rng);
    const KdTree tree(cloud);
    const ClusterResult r = extract_euclidean_clusters(
        cloud, tree, {.tolerance = 0.1f, .min_cluster_size = 1, .max_cluster_size = 300});
    EXPECT_GE(r.dropped_too_large, 1u);
    for (const auto& c : r.clusters) EXPECT_LE(c.size(), 300u);
    // The 400-point blob's points are not re-clustered into smaller pieces.
    std::size_t total = 0;
    for (const auto& c : r.clusters) total += c.size();
    EXPECT_LT(total, cloud.size() - 390);
}

TEST(EuclideanClusters, ThreadCountDoesNotMatter) {
    std::mt19937 rng(13);
    const PointCloud cloud = blobs(rng);
    const KdTree tree(cloud);
    const auto a = extract_euclidean_clusters(cloud, tree, {.tolerance = 0.05f, .threads = 1});
    const auto b = extract_euclidean_clusters(cloud, tree, {.tolerance = 0.05f, .threads = 2});
    EXPECT_EQ(a.clusters, b.clusters);
}

TEST(EuclideanClusters, IndicesAreTheOnlyBridges) {
    PointCloud cloud;
    for (int i = 0; i < 5; ++i) cloud.positions.emplace_back(0.01f * i, 0.0f, 0.0f);
    cloud.width = 5;
    const KdTree tree(cloud);
    const auto all = extract_euclidean_clusters(cloud, tree, {.tolerance = 0.011f});
    ASSERT_EQ(all.clusters.size(), 1u);
    const std::vector<int> gap{0, 1, 3, 4};  // without point 2 the chain breaks
    const auto part = extract_euclidean_clusters(cloud, tree, {.tolerance = 0.011f}, gap);
    ASSERT_EQ(part.clusters.size(), 2u);
    EXPECT_EQ(part.clusters[0], (Indices{0, 1}));
    EXPECT_EQ(part.clusters[1], (Indices{3, 4}));
    const auto labels = cluster_labels(cloud.size(), part.clusters);
    EXPECT_EQ(labels, (std::vector<uint32_t>{1, 1, 0, 2, 2}));
}

TEST(EuclideanClusters, BadParameters) {
    PointCloud cloud;
    cloud.positions = {Eigen::Vector3f::Zero()};
    cloud.width = 1;
    const KdTree tree(cloud);
    EXPECT_THROW((void)extract_euclidean_clusters(cloud, tree, {.tolerance = 0.0f}),
                 InvalidArgument);
    EXPECT_THROW((void)extract_euclidean_clusters(cloud, tree, {.min_cluster_size = 0}),
                 InvalidArgument);
    EXPECT_THROW((void)extract_euclidean_clusters(cloud, tree,
                                                  {.min_cluster_size = 5, .max_cluster_size = 4}),
                 InvalidArgument);
    PointCloud other;
    other.positions.assign(3, Eigen::Vector3f::Zero());
    EXPECT_THROW((void)extract_euclidean_clusters(other, tree), InvalidArgument);
    PointCloud empty;
    const KdTree empty_tree(empty);
    EXPECT_TRUE(extract_euclidean_clusters(empty, empty_tree).clusters.empty());
}

}  // namespace
}  // namespace pointkit
