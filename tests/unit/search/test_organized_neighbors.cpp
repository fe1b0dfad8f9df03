// SPDX-License-Identifier: BSD-3-Clause
#include <gtest/gtest.h>

#include <algorithm>
#include <limits>
#include <random>
#include <vector>

#include "pointkit/core/error.hpp"
#include "pointkit/search/organized_neighbors.hpp"

namespace pk = pointkit;

namespace {

/// A 40 x 30 organized depth image of a tilted plane with a few holes.
pk::PointCloud organized_plane() {
    pk::PointCloud c;
    const uint32_t w = 40, h = 30;
    for (uint32_t r = 0; r < h; ++r)
        for (uint32_t col = 0; col < w; ++col) {
            const float x = (static_cast<float>(col) - 20.0f) * 0.01f;
            const float y = (static_cast<float>(r) - 15.0f) * 0.01f;
            c.positions.emplace_back(x, y, 1.0f + 0.3f * x);
        }
    c.set_organized(w, h);
    for (int i : {0, 45, 46, 47, 600, 1199})
        c.positions[static_cast<std::size_t>(i)] =
            Eigen::Vector3f::Constant(std::numeric_limits<float>::quiet_NaN());
    return c;
}

}  // namespace

TEST(OrganizedNeighbors, WindowIsClippedRowMajorAndSkipsNaN) {
    const auto cloud = organized_plane();
    pk::Indices idx;
    EXPECT_EQ(pk::organized_window_neighbors(cloud, 1, 5, {.half_width = 1, .half_height = 1}, idx),
              7);  // rows 0..2 x cols 4..6 minus the holes 45, 46
    EXPECT_EQ(idx, (pk::Indices{4, 5, 6, 44, 84, 85, 86}));
    EXPECT_EQ(pk::organized_window_neighbors(cloud, 0, 0, {.half_width = 2, .half_height = 2}, idx),
              8);  // 3 x 3 inside the image minus the hole at 0
    EXPECT_EQ(idx.front(), 1);
    EXPECT_EQ(
        pk::organized_window_neighbors(cloud, 29, 39, {.half_width = 0, .half_height = 0}, idx),
        0);  // the centre (1199) is a hole
}

TEST(OrganizedNeighbors, RadiusMatchesBruteForceInsideTheWindow) {
    const auto cloud = organized_plane();
    const pk::OrganizedWindow win{.half_width = 4, .half_height = 3};
    pk::Indices idx;
    std::vector<float> d;
    for (int index : {1, 100, 455, 777, 1198}) {
        const auto r = static_cast<int>(index / 40), c = static_cast<int>(index % 40);
        std::vector<std::pair<float, int>> ref;
        const Eigen::Vector3f q = cloud.positions[static_cast<std::size_t>(index)];
        for (int rr = std::max(0, r - 3); rr <= std::min(29, r + 3); ++rr)
            for (int cc = std::max(0, c - 4); cc <= std::min(39, c + 4); ++cc) {
                const int j = rr * 40 + cc;
                const auto& p = cloud.positions[static_cast<std::size_t>(j)];
                if (!pk::is_finite(p)) continue;
                const float dx = q.x() - p.x(), dy = q.y() - p.y(), dz = q.z() - p.z();
                float dd = 0.0f;
                dd += dx * dx;
                dd += dy * dy;
                dd += dz * dz;
                if (dd < 0.025f * 0.025f) ref.emplace_back(dd, j);
            }
        std::sort(ref.begin(), ref.end());
        ASSERT_EQ(pk::organized_radius(cloud, index, 0.025f, win, idx, d),
                  static_cast<int>(ref.size()));
        for (std::size_t j = 0; j < ref.size(); ++j) {
            EXPECT_EQ(idx[j], ref[j].second);
            EXPECT_EQ(d[j], ref[j].first);
        }
        EXPECT_EQ(idx.front(), index);  // the point itself, distance 0
        pk::organized_radius(cloud, index, 0.025f, win, idx, d, {.max_results = 3});
        ASSERT_EQ(idx.size(), std::min<std::size_t>(3, ref.size()));
        for (std::size_t j = 0; j < idx.size(); ++j) EXPECT_EQ(idx[j], ref[j].second);
        pk::organized_radius(cloud, index, 0.025f, win, idx, d, {.sorted = false});
        EXPECT_TRUE(std::is_sorted(idx.begin(), idx.end()));  // row-major when unsorted
        EXPECT_EQ(idx.size(), ref.size());
    }
    EXPECT_EQ(pk::organized_radius(cloud, 600, 1.0f, win, idx, d), 0);  // NaN query
}

TEST(OrganizedNeighbors, KnnIsNearestWithinTheWindow) {
    const auto cloud = organized_plane();
    pk::Indices idx;
    std::vector<float> d;
    EXPECT_EQ(pk::organized_knn(cloud, 500, 5, {.half_width = 1, .half_height = 1}, idx, d), 5);
    EXPECT_EQ(idx[0], 500);
    EXPECT_TRUE(std::is_sorted(d.begin(), d.end()));
    // The 4-neighbours come before the diagonals.
    std::vector<int> four(idx.begin() + 1, idx.end());
    std::sort(four.begin(), four.end());
    EXPECT_EQ(four, (std::vector<int>{460, 499, 501, 540}));
    EXPECT_EQ(pk::organized_knn(cloud, 500, 100, {.half_width = 1, .half_height = 1}, idx, d), 9);
}

TEST(OrganizedNeighbors, InvalidInputsThrow) {
    auto cloud = organized_plane();
    pk::Indices idx;
    std::vector<float> d;
    EXPECT_THROW(pk::organized_window_neighbors(cloud, 30, 0, {}, idx), pk::InvalidArgument);
    EXPECT_THROW(pk::organized_window_neighbors(cloud, 0, 0, {.half_width = -1}, idx),
                 pk::InvalidArgument);
    EXPECT_THROW(pk::organized_radius(cloud, 5000, 0.1f, {}, idx, d), pk::InvalidArgument);
    EXPECT_THROW(pk::organized_radius(cloud, 5, -0.1f, {}, idx, d), pk::InvalidArgument);
    EXPECT_THROW(pk::organized_knn(cloud, 5, -1, {}, idx, d), pk::InvalidArgument);
    cloud.width = 7;
    EXPECT_THROW(pk::organized_knn(cloud, 5, 3, {}, idx, d), pk::InvalidArgument);
}
