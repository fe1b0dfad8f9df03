// SPDX-License-Identifier: BSD-3-Clause
// ICP's grid search for a query with a known candidate returns exactly the k-d tree's nearest
// point (ties by index), gathers the points nearest to the query, and its lower bound on every
// other point holds.
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <limits>
#include <random>
#include <vector>

#include "awkward_cloud.hpp"
#include "pointkit/search/kdtree.hpp"
#include "registration/detail/match_grid.hpp"

namespace pk = pointkit;

namespace {

using pk::testing::awkward_cloud;

/// The metric of the trees: ((dx^2 + dy^2) + dz^2) in float.
float sq_distance(const Eigen::Vector3f& q, const Eigen::Vector3f& p) {
    const float dx = q.x() - p.x();
    const float dy = q.y() - p.y();
    const float dz = q.z() - p.z();
    return dx * dx + dy * dy + dz * dz;
}

}  // namespace

TEST(MatchGrid, SameNearestAsTheKdTreeAndAValidBoundOnThePointsNotGathered) {
    const pk::PointCloud cloud = awkward_cloud(3);
    const pk::KdTree tree(cloud);
    const pk::detail::MatchGrid grid(tree);
    ASSERT_FALSE(grid.empty());
    std::mt19937 rng(7);
    std::normal_distribution<float> noise(0.0f, 0.004f);
    std::uniform_int_distribution<int> pick(0, static_cast<int>(cloud.size()) - 2);
    std::uniform_int_distribution<int> lattice(-5, 5);
    std::uniform_int_distribution<int> rank(0, 3);
    const int n = static_cast<int>(cloud.size()) - 1;  // the last point is NaN
    std::vector<std::pair<float, int>> by_distance(static_cast<std::size_t>(n));
    int answered = 0;
    int ties = 0;
    int gathered_several = 0;
    for (int i = 0; i < 3000; ++i) {
        // Queries near cloud points (ICP's case), on lattice points (exact ties between
        // duplicates) and half-way between lattice points (ties between different points).
        Eigen::Vector3f q = cloud.positions[static_cast<std::size_t>(pick(rng))] +
                            Eigen::Vector3f(noise(rng), noise(rng), noise(rng));
        if (i % 3 == 1)
            q = 0.02f * Eigen::Vector3f(static_cast<float>(lattice(rng)),
                                        static_cast<float>(lattice(rng)),
                                        static_cast<float>(lattice(rng)));
        if (i % 3 == 2)
            q = 0.02f * Eigen::Vector3f(static_cast<float>(lattice(rng)) + 0.5f,
                                        static_cast<float>(lattice(rng)),
                                        static_cast<float>(lattice(rng)));
        for (int j = 0; j < n; ++j)
            by_distance[static_cast<std::size_t>(j)] = {
                sq_distance(q, cloud.positions[static_cast<std::size_t>(j)]), j};
        std::sort(by_distance.begin(), by_distance.end());
        const int nearest = by_distance[0].second;  // smallest (distance, index)
        if (by_distance[1].first == by_distance[0].first) ++ties;
        // The candidate the caller knows: the nearest or one of the next few points.
        const float bound2 = by_distance[static_cast<std::size_t>(rank(rng))].first;
        const float extra = static_cast<float>(i % 3) * 0.25f * grid.side();
        pk::detail::MatchGrid::Hit hit;
        pk::detail::MatchGrid::Near near;
        if (!grid.nearest(q, bound2, extra, hit, near)) continue;
        ++answered;
        ASSERT_EQ(hit.id, nearest) << "query " << i;
        EXPECT_EQ(hit.d2, by_distance[0].first) << "query " << i;
        EXPECT_TRUE(hit.position == tree.point(hit.id)) << "query " << i;
        // The gathered points are cloud points, distinct, the nearest among them; every other
        // point is at least hit.second away.
        std::vector<int> in_near;
        for (int k = 0; k < pk::detail::MatchGrid::Near::kSize; ++k) {
            if (near.id[k] < 0) {
                EXPECT_EQ(near.x[k], std::numeric_limits<float>::infinity());
                continue;
            }
            EXPECT_TRUE(Eigen::Vector3f(near.x[k], near.y[k], near.z[k]) == tree.point(near.id[k]))
                << "query " << i;
            in_near.push_back(near.id[k]);
        }
        std::sort(in_near.begin(), in_near.end());
        EXPECT_TRUE(std::adjacent_find(in_near.begin(), in_near.end()) == in_near.end());
        EXPECT_TRUE(std::binary_search(in_near.begin(), in_near.end(), nearest)) << "query " << i;
        gathered_several += in_near.size() > 1 ? 1 : 0;
        for (const auto& [d, j] : by_distance) {
            if (std::binary_search(in_near.begin(), in_near.end(), j)) continue;
            ASSERT_GE(d, hit.second) << "query " << i << " point " << j;
            break;  // sorted: the first point not gathered is the nearest of them
        }
        EXPECT_GE(hit.second, hit.d2);
    }
    EXPECT_GT(answered,
              1000);       // the grid answered the queries near points (the others go to the tree)
    EXPECT_GT(ties, 100);  // the tie rule was exercised
    EXPECT_GT(gathered_several, 300);
}

TEST(MatchGrid, EmptyWhenNoPointIsFinite) {
    pk::PointCloud cloud;
    cloud.positions.emplace_back(std::numeric_limits<float>::quiet_NaN(), 0.0f, 0.0f);
    const pk::KdTree tree(cloud);
    const pk::detail::MatchGrid grid(tree);
    EXPECT_TRUE(grid.empty());
    pk::detail::MatchGrid::Hit hit;
    pk::detail::MatchGrid::Near near;
    EXPECT_FALSE(grid.nearest(Eigen::Vector3f::Zero(), 1.0f, 0.0f, hit, near));
}
