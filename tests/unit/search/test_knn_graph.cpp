// SPDX-License-Identifier: BSD-3-Clause
#include <gtest/gtest.h>

#include <atomic>
#include <cmath>
#include <limits>
#include <random>
#include <vector>

#include "pointkit/core/error.hpp"
#include "pointkit/search/kdtree.hpp"
#include "pointkit/search/knn_graph.hpp"

namespace pk = pointkit;

namespace {

constexpr float kNaN = std::numeric_limits<float>::quiet_NaN();

/// A wavy surface patch sampled on a jittered grid (what covariances and normals are computed
/// on), some duplicated points (distance ties) and some NaN points.
std::vector<Eigen::Vector3f> surface_points(int side, unsigned seed) {
    std::mt19937 rng(seed);
    std::uniform_real_distribution<float> jitter(-0.3f, 0.3f);
    std::vector<Eigen::Vector3f> pts;
    for (int i = 0; i < side; ++i)
        for (int j = 0; j < side; ++j) {
            const float x = (static_cast<float>(i) + jitter(rng)) * 0.01f;
            const float y = (static_cast<float>(j) + jitter(rng)) * 0.01f;
            pts.emplace_back(x, y, 0.02f * std::sin(20.0f * x) * std::cos(15.0f * y));
        }
    for (std::size_t i = 0; i < pts.size(); i += 37) pts.push_back(pts[i]);
    for (std::size_t i = 5; i < pts.size(); i += 101) pts[i] = Eigen::Vector3f(kNaN, 0, 0);
    return pts;
}

/// Row by row against one KdTree::knn per point: same indices and bitwise the same distances.
void expect_rows_match_knn(const std::vector<Eigen::Vector3f>& pts, int k, int threads) {
    const pk::KdTree tree(pts);
    const pk::NeighborhoodBatch graph = pk::knn_graph(pts, k, threads);
    ASSERT_EQ(graph.num_queries(), pts.size());
    pk::Indices idx;
    std::vector<float> d;
    for (std::size_t i = 0; i < pts.size(); ++i) {
        const int n = tree.knn(pts[i], k, idx, d);
        const auto row = graph.neighbors(i);
        const auto dist = graph.distances(i);
        ASSERT_EQ(row.size(), static_cast<std::size_t>(pk::is_finite(pts[i]) ? n : 0))
            << "point " << i;
        for (std::size_t j = 0; j < row.size(); ++j) {
            EXPECT_EQ(row[j], idx[j]) << "point " << i << " rank " << j;
            EXPECT_EQ(dist[j], d[j]) << "point " << i << " rank " << j;
        }
    }
}

}  // namespace

TEST(KnnGraph, RowsAreKdTreeKnnOnASurfaceWithTiesAndNaNs) {
    const auto pts = surface_points(60, 1);
    for (const int k : {1, 3, 10, 20, 33}) expect_rows_match_knn(pts, k, 1);
}

TEST(KnnGraph, RowsAreKdTreeKnnOnALatticeFullOfDistanceTies) {
    // Exact lattice coordinates: many neighbours at exactly the k-th distance, across leaves,
    // so the ties must go to the lower indices as in KdTree::knn.
    std::vector<Eigen::Vector3f> pts;
    for (int i = 0; i < 40; ++i)
        for (int j = 0; j < 30; ++j)
            for (int l = 0; l < 3; ++l)
                pts.emplace_back(0.25f * static_cast<float>(i), 0.25f * static_cast<float>(j),
                                 0.5f * static_cast<float>(l));
    for (const int k : {4, 9, 20}) expect_rows_match_knn(pts, k, 1);
}

TEST(KnnGraph, RowsAreKdTreeKnnOnAVolumeAndForTwoThreads) {
    std::mt19937 rng(7);
    std::uniform_real_distribution<float> u(-1.0f, 1.0f);
    std::vector<Eigen::Vector3f> pts(3000);
    for (auto& p : pts) p = Eigen::Vector3f(u(rng), u(rng), u(rng));
    expect_rows_match_knn(pts, 20, 2);
    expect_rows_match_knn(pts, 64, 2);
}

TEST(KnnGraph, IdenticalForOneAndTwoThreads) {
    const auto pts = surface_points(80, 3);
    const pk::NeighborhoodBatch a = pk::knn_graph(pts, 20, 1);
    const pk::NeighborhoodBatch b = pk::knn_graph(pts, 20, 2);
    EXPECT_EQ(a.offsets, b.offsets);
    EXPECT_EQ(a.indices, b.indices);
    EXPECT_EQ(a.sq_distances, b.sq_distances);
}

TEST(KnnGraph, SmallCloudsAndBadK) {
    // Fewer finite points than k: every row holds them all; k = 0: empty rows.
    const std::vector<Eigen::Vector3f> pts = {
        {0, 0, 0}, {1, 0, 0}, {kNaN, 0, 0}, {0, 2, 0}, {0, 0, 0}};
    const pk::NeighborhoodBatch g = pk::knn_graph(pts, 10);
    ASSERT_EQ(g.num_queries(), 5u);
    EXPECT_EQ(g.neighbors(2).size(), 0u);
    ASSERT_EQ(g.neighbors(4).size(), 4u);
    EXPECT_EQ(g.neighbors(4)[0], 0);  // the duplicate with the lower index first
    EXPECT_EQ(g.neighbors(4)[1], 4);
    EXPECT_EQ(pk::knn_graph(pts, 0).indices.size(), 0u);
    EXPECT_EQ(pk::knn_graph(std::vector<Eigen::Vector3f>{}, 5).num_queries(), 0u);
    EXPECT_THROW((void)pk::knn_graph(pts, -1), pk::InvalidArgument);
}

TEST(KnnGraph, VisitsEveryFinitePointOnce) {
    const auto pts = surface_points(40, 5);
    std::vector<std::atomic<int>> seen(pts.size());
    pk::for_each_knn(
        pts, 8,
        [&](int i, std::span<const int> idx, std::span<const float> d2) {
            seen[static_cast<std::size_t>(i)].fetch_add(1);
            EXPECT_EQ(idx.size(), 8u);
            EXPECT_EQ(d2.size(), 8u);
        },
        2);
    for (std::size_t i = 0; i < pts.size(); ++i)
        EXPECT_EQ(seen[i].load(), pk::is_finite(pts[i]) ? 1 : 0) << i;
}

TEST(KnnGraph, AVisitorRunningForEachKnnItselfGetsCorrectRowsInBoth) {
    // The searches' per-thread buffers are taken by the outer call; the inner call, on the same
    // thread, must not share them (its rows would overwrite the outer rows being read).
    const auto outer_pts = surface_points(30, 3);
    const auto inner_pts = surface_points(12, 4);
    const pk::NeighborhoodBatch outer_rows = pk::knn_graph(outer_pts, 10, 1);
    const pk::NeighborhoodBatch inner_rows = pk::knn_graph(inner_pts, 6, 1);
    int visited = 0;
    pk::for_each_knn(
        outer_pts, 10,
        [&](int i, std::span<const int> idx, std::span<const float>) {
            const std::vector<int> before(idx.begin(), idx.end());
            if (visited++ % 97 == 0) {
                pk::for_each_knn(
                    inner_pts, 6,
                    [&](int j, std::span<const int> jdx, std::span<const float>) {
                        const auto b = inner_rows.offsets[static_cast<std::size_t>(j)];
                        for (std::size_t m = 0; m < jdx.size(); ++m)
                            ASSERT_EQ(jdx[m], inner_rows.indices[static_cast<std::size_t>(b) + m]);
                    },
                    1);
            }
            const auto b = outer_rows.offsets[static_cast<std::size_t>(i)];
            for (std::size_t m = 0; m < idx.size(); ++m) {
                ASSERT_EQ(idx[m], before[m]);
                ASSERT_EQ(idx[m], outer_rows.indices[static_cast<std::size_t>(b) + m]);
            }
        },
        1);
    EXPECT_GT(visited, 97);
}
