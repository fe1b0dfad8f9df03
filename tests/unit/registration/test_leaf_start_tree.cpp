// SPDX-License-Identifier: BSD-3-Clause
// ICP's leaf-started nearest-neighbour search returns exactly the k-d tree's nearest point
// (ties by index) from any start leaf, and its lower bound on the other points holds.
#include <gtest/gtest.h>

#include <array>
#include <cmath>
#include <limits>
#include <random>
#include <vector>

#include "awkward_cloud.hpp"
#include "pointkit/search/kdtree.hpp"
#include "registration/detail/leaf_start_tree.hpp"

namespace pk = pointkit;

namespace {

using pk::testing::awkward_cloud;

}  // namespace

TEST(LeafStartTree, SameNearestAsTheKdTreeFromAnyStartAndAValidLowerBound) {
    const pk::PointCloud cloud = awkward_cloud(3);
    const pk::KdTree tree(cloud);
    const pk::detail::LeafStartTree leafy(tree);
    ASSERT_FALSE(leafy.empty());
    std::mt19937 rng(7);
    std::uniform_real_distribution<float> u(-0.15f, 0.15f);
    std::uniform_int_distribution<int> pick(0, static_cast<int>(cloud.size()) - 2);
    std::uniform_int_distribution<int> lattice(-5, 5);
    pk::Indices idx;
    std::vector<float> d2;
    int ties = 0;
    int misses = 0;
    for (int i = 0; i < 3000; ++i) {
        // Random queries, queries on lattice points (exact ties between duplicates) and
        // queries half-way between lattice points (ties between different points).
        Eigen::Vector3f q(u(rng), u(rng), u(rng));
        if (i % 3 == 1)
            q = 0.02f * Eigen::Vector3f(static_cast<float>(lattice(rng)),
                                        static_cast<float>(lattice(rng)),
                                        static_cast<float>(lattice(rng)));
        if (i % 3 == 2)
            q = 0.02f * Eigen::Vector3f(static_cast<float>(lattice(rng)) + 0.5f,
                                        static_cast<float>(lattice(rng)),
                                        static_cast<float>(lattice(rng)));
        const float r = i % 2 == 0 ? 0.03f : std::numeric_limits<float>::infinity();
        const int found = std::isfinite(r) ? tree.radius(q, r, idx, d2, {.max_results = 1})
                                           : tree.knn(q, 1, idx, d2);
        // Brute force: the squared distance of the closest point other than the answer.
        float other = r * r;
        for (std::size_t j = 0; j + 1 < cloud.size(); ++j) {
            if (found > 0 && static_cast<int>(j) == idx[0]) continue;
            const Eigen::Vector3f& p = cloud.positions[j];
            const float dx = q.x() - p.x();
            const float dy = q.y() - p.y();
            const float dz = q.z() - p.z();
            other = std::min(other, dx * dx + dy * dy + dz * dz);
        }
        if (found > 0 && other == d2[0]) ++ties;
        if (found == 0) ++misses;
        for (int start : {-1, leafy.leaf_of(pick(rng)), leafy.leaf_of(pick(rng))}) {
            const auto hit = leafy.nearest(q, r * r, start);
            ASSERT_EQ(hit.id, found > 0 ? idx[0] : -1) << "query " << i << " start " << start;
            if (found > 0) {
                EXPECT_EQ(hit.d2, d2[0]);
                EXPECT_TRUE(hit.position == tree.point(hit.id)) << "query " << i;
            }
            EXPECT_LE(hit.second, other) << "query " << i;
            EXPECT_GE(hit.second, hit.id >= 0 ? hit.d2 : 0.0f);
        }
    }
    EXPECT_GT(ties, 100);   // the tie rule was exercised
    EXPECT_GT(misses, 10);  // and queries with nothing within the radius
}

// Large enough for the parallel build (the top levels on one thread, the subtrees below on
// several): the tree is the same at any thread count (every point in the same leaf, the same
// answers and lower bounds from the same starts), and its answers are the k-d tree's.
TEST(LeafStartTree, SameTreeAtAnyThreadCount) {
    const pk::PointCloud cloud = awkward_cloud(5, 40000);
    const pk::KdTree tree(cloud);
    const pk::detail::LeafStartTree one(tree, 1);
    const pk::detail::LeafStartTree two(tree, 2);
    const pk::detail::LeafStartTree three(tree, 3);
    for (std::size_t i = 0; i + 1 < cloud.size(); ++i) {
        const int id = static_cast<int>(i);
        ASSERT_EQ(one.leaf_of(id), two.leaf_of(id)) << "point " << i;
        ASSERT_EQ(one.leaf_of(id), three.leaf_of(id)) << "point " << i;
    }
    std::mt19937 rng(11);
    std::uniform_real_distribution<float> u(-0.12f, 0.12f);
    std::uniform_int_distribution<int> pick(0, static_cast<int>(cloud.size()) - 2);
    pk::Indices idx;
    std::vector<float> d2;
    for (int i = 0; i < 2000; ++i) {
        const Eigen::Vector3f q(u(rng), u(rng), u(rng));
        const int start = i % 2 == 0 ? -1 : one.leaf_of(pick(rng));
        const auto a = one.nearest(q, 0.1f * 0.1f, start);
        const auto b = two.nearest(q, 0.1f * 0.1f, start);
        const auto c = three.nearest(q, 0.1f * 0.1f, start);
        ASSERT_EQ(a.id, b.id) << "query " << i;
        ASSERT_EQ(a.id, c.id) << "query " << i;
        EXPECT_EQ(a.second, b.second) << "query " << i;
        EXPECT_EQ(a.second, c.second) << "query " << i;
        const int found = tree.radius(q, 0.1f, idx, d2, {.max_results = 1});
        ASSERT_EQ(a.id, found > 0 ? idx[0] : -1) << "query " << i;
        if (found > 0) {
            EXPECT_EQ(a.d2, d2[0]);
        }
    }
}

// ICP seeds a search at the leaf near a predicted match: found from any leaf, it is the same
// leaf (the one whose cell holds the point), and a search started there gives the answer.
TEST(LeafStartTree, LeafNearIsTheSameFromAnyStart) {
    const pk::PointCloud cloud = awkward_cloud(9, 20000);
    const pk::KdTree tree(cloud);
    const pk::detail::LeafStartTree leafy(tree);
    std::mt19937 rng(13);
    std::uniform_real_distribution<float> u(-0.13f, 0.13f);
    std::uniform_int_distribution<int> pick(0, static_cast<int>(cloud.size()) - 2);
    pk::Indices idx;
    std::vector<float> d2;
    int moved = 0;
    for (int i = 0; i < 2000; ++i) {
        const Eigen::Vector3f p(u(rng), u(rng), u(rng));
        const int from = leafy.leaf_of(pick(rng));
        const int leaf = leafy.leaf_near(from, p);
        moved += leaf != from ? 1 : 0;
        for (int k = 0; k < 3; ++k)
            ASSERT_EQ(leafy.leaf_near(leafy.leaf_of(pick(rng)), p), leaf) << "point " << i;
        const auto hit = leafy.nearest(p, 0.05f * 0.05f, leaf);
        const int found = tree.radius(p, 0.05f, idx, d2, {.max_results = 1});
        ASSERT_EQ(hit.id, found > 0 ? idx[0] : -1) << "point " << i;
    }
    EXPECT_GT(moved, 1900);  // from a random leaf, the point's own leaf is elsewhere
    // A point of the cloud is found in its own leaf's cell.
    for (int i = 0; i < 200; ++i) {
        const int id = pick(rng);
        const Eigen::Vector3f& p = tree.point(id);
        EXPECT_EQ(leafy.leaf_near(leafy.leaf_of(pick(rng)), p),
                  leafy.leaf_near(leafy.leaf_of(id), p));
    }
}

// The leaf scan runs with eight lanes (AVX2) when the CPU has them, else four (SSE2): both give
// the same answer, the same lower bound and the same position bit for bit, from the same starts,
// on clouds with exact ties and with many points on the split planes (a lattice: the medians
// are lattice coordinates shared by many points), and on clouds of one and two full leaves
// (64 points: every lane of the scan in use); both answers are the k-d tree's.
TEST(LeafStartTree, EightAndFourLaneScansGiveTheSameBits) {
    if (!pk::detail::LeafStartTree::avx2_available()) GTEST_SKIP() << "no AVX2 on this CPU";
    std::mt19937 rng(17);
    std::uniform_int_distribution<int> lattice(-6, 6);
    for (int variant = 0; variant < 5; ++variant) {
        pk::PointCloud cloud;
        if (variant == 0) {
            cloud = awkward_cloud(21);
        } else {
            // Lattice points (variant 1 dense: many duplicates; variant 2 sparse), so leaves of
            // every fill and boxes that touch the split planes; 3 and 4: one and two full leaves.
            const int n = std::array{0, 6000, 1500, 64, 128}[static_cast<std::size_t>(variant)];
            for (int i = 0; i < n; ++i)
                cloud.positions.emplace_back(0.01f * static_cast<float>(lattice(rng)),
                                             0.01f * static_cast<float>(lattice(rng)),
                                             0.01f * static_cast<float>(lattice(rng)));
        }
        const pk::KdTree tree(cloud);
        const pk::detail::LeafStartTree sse(tree, 1, pk::detail::LeafScanPath::kSse2);
        const pk::detail::LeafStartTree avx(tree, 1, pk::detail::LeafScanPath::kAvx2);
        std::uniform_real_distribution<float> u(-0.13f, 0.13f);
        // The last point of awkward_cloud is NaN (not in the tree).
        std::uniform_int_distribution<int> pick(0, static_cast<int>(cloud.size()) - 2);
        pk::Indices idx;
        std::vector<float> d2;
        int hits = 0;
        for (int i = 0; i < 3000; ++i) {
            Eigen::Vector3f q(u(rng), u(rng), u(rng));
            if (i % 2 == 1)  // on a lattice point or half-way between two: ties
                q = 0.005f * Eigen::Vector3f(static_cast<float>(2 * lattice(rng) + i % 4 / 2),
                                             static_cast<float>(2 * lattice(rng)),
                                             static_cast<float>(2 * lattice(rng)));
            const float r = i % 3 == 0 ? std::numeric_limits<float>::infinity() : 0.02f;
            const int found = std::isfinite(r) ? tree.radius(q, r, idx, d2, {.max_results = 1})
                                               : tree.knn(q, 1, idx, d2);
            for (int start : {-1, sse.leaf_of(pick(rng))}) {
                const auto a = sse.nearest(q, r * r, start);
                const auto b = avx.nearest(q, r * r, start);
                ASSERT_EQ(a.id, found > 0 ? idx[0] : -1) << "variant " << variant << " query " << i;
                ASSERT_EQ(b.id, a.id) << "variant " << variant << " query " << i;
                EXPECT_EQ(b.d2, a.d2) << "variant " << variant << " query " << i;
                EXPECT_EQ(b.second, a.second) << "variant " << variant << " query " << i;
                EXPECT_TRUE(b.position == a.position) << "variant " << variant << " query " << i;
                hits += a.id >= 0 ? 1 : 0;
            }
        }
        EXPECT_GT(hits, 1000) << "variant " << variant;
    }
}
