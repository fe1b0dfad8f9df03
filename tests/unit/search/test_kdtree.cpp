// SPDX-License-Identifier: BSD-3-Clause
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <limits>
#include <random>
#include <thread>
#include <utility>
#include <vector>

#include "pointkit/core/error.hpp"
#include "pointkit/search/kdtree.hpp"

namespace pk = pointkit;

namespace {

constexpr float kNaN = std::numeric_limits<float>::quiet_NaN();

float sq_dist(const Eigen::Vector3f& a, const Eigen::Vector3f& b) {
    const float dx = a.x() - b.x(), dy = a.y() - b.y(), dz = a.z() - b.z();
    float r = 0.0f;
    r += dx * dx;
    r += dy * dy;
    r += dz * dz;
    return r;
}

std::vector<Eigen::Vector3f> random_points(int n, unsigned seed, float extent = 1.0f) {
    std::mt19937 rng(seed);
    std::uniform_real_distribution<float> u(-extent, extent);
    std::vector<Eigen::Vector3f> pts(static_cast<std::size_t>(n));
    for (auto& p : pts) p = Eigen::Vector3f(u(rng), u(rng), u(rng));
    return pts;
}

/// Every finite point as (distance, index), sorted: the reference answer.
std::vector<std::pair<float, int>> brute(const std::vector<Eigen::Vector3f>& pts,
                                         const Eigen::Vector3f& q) {
    std::vector<std::pair<float, int>> all;
    for (std::size_t i = 0; i < pts.size(); ++i)
        if (pk::is_finite(pts[i])) all.emplace_back(sq_dist(q, pts[i]), static_cast<int>(i));
    std::sort(all.begin(), all.end());
    return all;
}

void expect_knn_matches(const pk::KdTree& tree, const std::vector<Eigen::Vector3f>& pts,
                        const Eigen::Vector3f& q, int k) {
    pk::Indices idx;
    std::vector<float> d;
    const int n = tree.knn(q, k, idx, d);
    const auto ref = brute(pts, q);
    const int expected = std::min<int>(k, static_cast<int>(ref.size()));
    ASSERT_EQ(n, expected);
    ASSERT_EQ(idx.size(), static_cast<std::size_t>(n));
    for (int j = 0; j < n; ++j) {
        EXPECT_EQ(idx[j], ref[j].second) << "rank " << j;
        EXPECT_EQ(d[j], ref[j].first) << "rank " << j;
    }
}

}  // namespace

TEST(KdTree, KnnMatchesBruteForce) {
    const auto pts = random_points(2000, 1);
    const pk::KdTree tree(pts);
    EXPECT_EQ(tree.size(), 2000u);
    EXPECT_EQ(tree.source_size(), 2000u);
    const auto queries = random_points(200, 2, 1.2f);
    for (int k : {1, 2, 7, 10, 33, 100}) {
        for (const auto& q : queries) expect_knn_matches(tree, pts, q, k);
    }
}

TEST(KdTree, KnnLargeKUsesHeapAndMatches) {
    const auto pts = random_points(1500, 3);
    const pk::KdTree tree(pts, {.leaf_size = 4});
    for (const auto& q : random_points(20, 4)) expect_knn_matches(tree, pts, q, 300);
}

TEST(KdTree, KGreaterThanSizeReturnsAll) {
    const auto pts = random_points(15, 5);
    const pk::KdTree tree(pts);
    expect_knn_matches(tree, pts, Eigen::Vector3f::Zero(), 50);
}

TEST(KdTree, RadiusMatchesBruteForceSortedAndUnsorted) {
    const auto pts = random_points(3000, 6);
    const pk::KdTree tree(pts);
    pk::Indices idx;
    std::vector<float> d;
    for (const auto& q : random_points(100, 7)) {
        for (float r : {0.0f, 0.05f, 0.2f, 0.5f}) {  // 0 finds nothing
            const auto all = brute(pts, q);
            std::vector<std::pair<float, int>> ref;
            for (const auto& e : all)
                if (e.first < r * r) ref.push_back(e);
            const int n = tree.radius(q, r, idx, d);
            ASSERT_EQ(n, static_cast<int>(ref.size()));
            for (int j = 0; j < n; ++j) {
                EXPECT_EQ(idx[j], ref[j].second);
                EXPECT_EQ(d[j], ref[j].first);
            }
            tree.radius(q, r, idx, d, {.sorted = false});
            std::vector<std::pair<float, int>> got;
            for (std::size_t j = 0; j < idx.size(); ++j) got.emplace_back(d[j], idx[j]);
            std::sort(got.begin(), got.end());
            EXPECT_EQ(got, ref);
        }
    }
}

TEST(KdTree, RadiusExcludesPointsExactlyAtTheRadiusAsPcl) {
    std::vector<Eigen::Vector3f> pts = {{0, 0, 0}, {1, 0, 0}, {0, 2, 0}, {0, 0, 0.5f}};
    const pk::KdTree tree(pts);
    pk::Indices idx;
    std::vector<float> d;
    EXPECT_EQ(tree.radius(Eigen::Vector3f::Zero(), 1.0f, idx, d), 2);
    EXPECT_EQ(idx, (pk::Indices{0, 3}));
    EXPECT_EQ(tree.radius(Eigen::Vector3f::Zero(), std::nextafter(1.0f, 2.0f), idx, d), 3);
    EXPECT_EQ(tree.radius(Eigen::Vector3f::Zero(), 0.0f, idx, d), 0);
    EXPECT_EQ(tree.radius_moments(Eigen::Vector3f::Zero(), 1.0f).count, 2);
}

TEST(KdTree, RadiusMaxResultsKeepsTheNearest) {
    const auto pts = random_points(2000, 8);
    const pk::KdTree tree(pts);
    pk::Indices idx;
    std::vector<float> d;
    for (const auto& q : random_points(50, 9)) {
        for (int m : {1, 5, 60}) {
            const auto all = brute(pts, q);
            std::vector<std::pair<float, int>> ref;
            for (const auto& e : all)
                if (e.first < 0.3f * 0.3f && static_cast<int>(ref.size()) < m) ref.push_back(e);
            for (bool sorted : {true, false}) {
                tree.radius(q, 0.3f, idx, d, {.max_results = m, .sorted = sorted});
                ASSERT_EQ(idx.size(), ref.size());
                for (std::size_t j = 0; j < ref.size(); ++j) EXPECT_EQ(idx[j], ref[j].second);
            }
        }
    }
}

TEST(KdTree, NanPointsAreNeverFoundAndIndicesAreOriginal) {
    auto pts = random_points(500, 10);
    for (std::size_t i = 0; i < pts.size(); i += 3) pts[i] = Eigen::Vector3f(kNaN, 0, 0);
    pts[1] = Eigen::Vector3f(std::numeric_limits<float>::infinity(), 0, 0);
    pk::PointCloud cloud;
    cloud.positions = pts;
    cloud.width = static_cast<uint32_t>(pts.size());
    const pk::KdTree tree(cloud);
    EXPECT_EQ(tree.size(), 500u - 167u - 1u);
    EXPECT_EQ(tree.source_size(), 500u);
    EXPECT_FALSE(tree.contains(0));
    EXPECT_FALSE(tree.contains(1));
    EXPECT_TRUE(tree.contains(2));
    EXPECT_EQ(tree.point(2), pts[2]);
    EXPECT_THROW((void)tree.point(3), pk::InvalidArgument);
    for (const auto& q : random_points(50, 11)) {
        expect_knn_matches(tree, pts, q, 12);
        pk::Indices idx;
        std::vector<float> d;
        tree.radius(q, 0.4f, idx, d);
        for (int i : idx) EXPECT_TRUE(pk::is_finite(pts[static_cast<std::size_t>(i)]));
    }
}

TEST(KdTree, NonFiniteQueryFindsNothing) {
    const auto pts = random_points(100, 12);
    const pk::KdTree tree(pts);
    pk::Indices idx{1, 2};
    std::vector<float> d{1, 2};
    EXPECT_EQ(tree.knn(Eigen::Vector3f(kNaN, 0, 0), 5, idx, d), 0);
    EXPECT_TRUE(idx.empty());
    EXPECT_EQ(tree.radius(Eigen::Vector3f(0, kNaN, 0), 1.0f, idx, d), 0);
}

TEST(KdTree, EmptyTree) {
    const pk::KdTree tree(std::vector<Eigen::Vector3f>{});
    EXPECT_EQ(tree.size(), 0u);
    pk::Indices idx;
    std::vector<float> d;
    EXPECT_EQ(tree.knn(Eigen::Vector3f::Zero(), 3, idx, d), 0);
    EXPECT_EQ(tree.radius(Eigen::Vector3f::Zero(), 3.0f, idx, d), 0);
    const std::vector<Eigen::Vector3f> q(4, Eigen::Vector3f::Zero());
    const auto b = tree.knn_batch(q, 3);
    EXPECT_EQ(b.num_queries(), 4u);
    EXPECT_TRUE(b.indices.empty());
    EXPECT_EQ(tree.radius_moments(Eigen::Vector3f::Zero(), 1.0f).count, 0);
    // All-NaN input is empty too.
    const pk::KdTree nan_tree(std::vector<Eigen::Vector3f>(5, Eigen::Vector3f::Constant(kNaN)));
    EXPECT_EQ(nan_tree.size(), 0u);
    EXPECT_EQ(nan_tree.knn(Eigen::Vector3f::Zero(), 3, idx, d), 0);
}

TEST(KdTree, DuplicatePointsAreOrderedByIndex) {
    std::vector<Eigen::Vector3f> pts(50, Eigen::Vector3f(0.5f, 0.5f, 0.5f));
    auto extra = random_points(100, 13);
    pts.insert(pts.end(), extra.begin(), extra.end());
    // Interleave more duplicates at the end.
    for (int i = 0; i < 10; ++i) pts.emplace_back(0.5f, 0.5f, 0.5f);
    const pk::KdTree tree(pts, {.leaf_size = 3});
    pk::Indices idx;
    std::vector<float> d;
    tree.knn(Eigen::Vector3f(0.5f, 0.5f, 0.5f), 55, idx, d);
    for (int j = 0; j < 50; ++j) EXPECT_EQ(idx[j], j);
    for (int j = 50; j < 55; ++j) EXPECT_EQ(idx[j], 150 + (j - 50));
    expect_knn_matches(tree, pts, Eigen::Vector3f(0.5f, 0.5f, 0.5f), 57);
    tree.radius(Eigen::Vector3f(0.5f, 0.5f, 0.5f), 1e-6f, idx, d);
    EXPECT_EQ(idx.size(), 60u);
    EXPECT_TRUE(std::is_sorted(idx.begin(), idx.end()));
}

TEST(KdTree, BatchEqualsSingleAndThreadCountsAgree) {
    auto pts = random_points(4000, 14);
    pts[7] = Eigen::Vector3f::Constant(kNaN);
    const pk::KdTree tree(pts);
    auto queries = random_points(1000, 15);
    queries[3] = Eigen::Vector3f::Constant(kNaN);
    const auto k1 = tree.knn_batch(queries, 8, 1);
    const auto k2 = tree.knn_batch(queries, 8, 2);
    EXPECT_EQ(k1.offsets, k2.offsets);
    EXPECT_EQ(k1.indices, k2.indices);
    EXPECT_EQ(k1.sq_distances, k2.sq_distances);
    const auto r1 = tree.radius_batch(queries, 0.15f, {.sorted = false}, 1);
    const auto r2 = tree.radius_batch(queries, 0.15f, {.sorted = false}, 2);
    EXPECT_EQ(r1.offsets, r2.offsets);
    EXPECT_EQ(r1.indices, r2.indices);
    EXPECT_EQ(r1.sq_distances, r2.sq_distances);
    pk::Indices idx;
    std::vector<float> d;
    ASSERT_EQ(k1.num_queries(), queries.size());
    EXPECT_EQ(k1.neighbors(3).size(), 0u);
    for (std::size_t q = 0; q < queries.size(); ++q) {
        tree.knn(queries[q], 8, idx, d);
        ASSERT_TRUE(
            std::equal(idx.begin(), idx.end(), k1.neighbors(q).begin(), k1.neighbors(q).end()));
        ASSERT_TRUE(std::equal(d.begin(), d.end(), k1.distances(q).begin(), k1.distances(q).end()));
        tree.radius(queries[q], 0.15f, idx, d, {.sorted = false});
        ASSERT_TRUE(
            std::equal(idx.begin(), idx.end(), r1.neighbors(q).begin(), r1.neighbors(q).end()));
    }
}

TEST(KdTree, MomentsMatchTheNeighbourSet) {
    const auto pts = random_points(3000, 16);
    const pk::KdTree tree(pts);
    pk::Indices idx;
    std::vector<float> d;
    for (const auto& q : random_points(30, 17)) {
        for (int mode = 0; mode < 2; ++mode) {
            const auto m = mode == 0 ? tree.radius_moments(q, 0.2f) : tree.knn_moments(q, 20);
            if (mode == 0)
                tree.radius(q, 0.2f, idx, d);
            else
                tree.knn(q, 20, idx, d);
            ASSERT_EQ(m.count, static_cast<int>(idx.size()));
            Eigen::Vector3d sum = Eigen::Vector3d::Zero();
            Eigen::Matrix3d outer = Eigen::Matrix3d::Zero();
            for (int i : idx) {
                const Eigen::Vector3d p =
                    pts[static_cast<std::size_t>(i)].cast<double>() - q.cast<double>();
                sum += p;
                outer += p * p.transpose();
            }
            EXPECT_LT((m.sum - sum).norm(), 1e-12);
            EXPECT_LT((m.sum_outer - outer).norm(), 1e-12);
            EXPECT_LT((m.centroid() - (q.cast<double>() + sum / m.count)).norm(), 1e-12);
        }
    }
}

TEST(KdTree, InvalidArgumentsThrow) {
    const auto pts = random_points(10, 18);
    EXPECT_THROW(pk::KdTree(pts, {.leaf_size = 0}), pk::InvalidArgument);
    const pk::KdTree tree(pts);
    pk::Indices idx;
    std::vector<float> d;
    EXPECT_THROW(tree.knn(Eigen::Vector3f::Zero(), -1, idx, d), pk::InvalidArgument);
    EXPECT_THROW(tree.radius(Eigen::Vector3f::Zero(), -1.0f, idx, d), pk::InvalidArgument);
    EXPECT_THROW(tree.radius(Eigen::Vector3f::Zero(), kNaN, idx, d), pk::InvalidArgument);
    EXPECT_THROW(tree.radius(Eigen::Vector3f::Zero(), 1.0f, idx, d, {.max_results = -2}),
                 pk::InvalidArgument);
    try {
        tree.radius(Eigen::Vector3f::Zero(), -1.0f, idx, d);
    } catch (const pk::InvalidArgument& e) {
        EXPECT_NE(std::string(e.what()).find("radius"), std::string::npos);
    }
    EXPECT_EQ(tree.knn(Eigen::Vector3f::Zero(), 0, idx, d), 0);
}

TEST(KdTree, MoveKeepsTheTreeUsable) {
    const auto pts = random_points(300, 19);
    pk::KdTree a(pts);
    pk::KdTree b(std::move(a));
    expect_knn_matches(b, pts, Eigen::Vector3f::Zero(), 5);
    pk::KdTree c(random_points(3, 20));
    c = std::move(b);
    expect_knn_matches(c, pts, Eigen::Vector3f(0.1f, 0.2f, 0.3f), 9);
}

// The search index is built by the first query; concurrent first queries (the usual case: a tree
// built, then searched by a parallel loop) must all see the finished index, and point() must
// work before any query.
TEST(KdTree, ConcurrentFirstQueriesAgreeWithBruteForce) {
    const auto pts = random_points(20000, 23);
    for (int round = 0; round < 4; ++round) {
        const pk::KdTree tree(pts);
        EXPECT_EQ(tree.size(), pts.size());
        EXPECT_EQ(tree.point(17), pts[17]);
        std::vector<int> nearest(64, -1);
        std::vector<std::thread> workers;
        for (int t = 0; t < 4; ++t) {
            workers.emplace_back([&, t] {
                pk::Indices idx;
                std::vector<float> d;
                for (int q = t; q < 64; q += 4)
                    if (tree.knn(pts[static_cast<std::size_t>(q)] + Eigen::Vector3f(1e-3f, 0, 0), 1,
                                 idx, d) == 1)
                        nearest[static_cast<std::size_t>(q)] = idx[0];
            });
        }
        for (auto& w : workers) w.join();
        for (int q = 0; q < 64; ++q) {
            const auto ref =
                brute(pts, pts[static_cast<std::size_t>(q)] + Eigen::Vector3f(1e-3f, 0, 0));
            EXPECT_EQ(nearest[static_cast<std::size_t>(q)], ref[0].second) << "query " << q;
        }
    }
}
