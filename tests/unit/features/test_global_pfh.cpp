// SPDX-License-Identifier: BSD-3-Clause
#include <gtest/gtest.h>

#include <cmath>
#include <random>
#include <vector>

#include "pointkit/core/error.hpp"
#include "pointkit/features/global_pfh.hpp"
#include "pointkit/features/pfh.hpp"

namespace pk = pointkit;

namespace {

pk::PointCloud blob(int n = 600, unsigned seed = 9) {
    std::mt19937 rng(seed);
    std::normal_distribution<float> g(0.0f, 1.0f);
    pk::PointCloud c;
    for (int i = 0; i < n; ++i) {
        Eigen::Vector3f d(g(rng), g(rng), g(rng));
        d.normalize();
        const Eigen::Vector3f p(0.1f * d.x(), 0.05f * d.y(), 0.03f * d.z());  // ellipsoid
        c.positions.push_back(p);
        c.normals.push_back(
            Eigen::Vector3f(p.x() / 0.01f, p.y() / 0.0025f, p.z() / 0.0009f).normalized());
    }
    c.width = static_cast<uint32_t>(c.size());
    return c;
}

TEST(GlobalPfh, IsPfhOfTheWholeCluster) {
    const pk::PointCloud c = blob();
    const auto g = pk::compute_global_pfh(c);
    ASSERT_EQ(g.descriptors.rows(), 1u);
    EXPECT_EQ(g.descriptors.name, "pfh");
    float s = 0.0f;
    for (const float v : g.descriptors.row(0)) s += v;
    EXPECT_NEAR(s, 100.0f, 0.01f);
    // A PFH whose neighbourhood holds every point sees the same pairs.
    const pk::KdTree tree(c);
    const std::vector<int> q{0};
    const auto local = pk::compute_pfh(c, tree, {.radius = 1.0f}, q);
    double diff = 0.0;
    for (int b = 0; b < pk::kPfhSize; ++b)
        diff += std::fabs(g.descriptors.row(0)[static_cast<std::size_t>(b)] -
                          local.descriptors.row(0)[static_cast<std::size_t>(b)]);
    EXPECT_LT(diff / 100.0, 1e-3);
}

TEST(GlobalPfh, ThreadsIndicesAndErrors) {
    const pk::PointCloud c = blob();
    EXPECT_EQ(pk::compute_global_pfh(c, {.threads = 1}).descriptors.data,
              pk::compute_global_pfh(c, {.threads = 2}).descriptors.data);
    std::vector<int> idx;
    for (int i = 0; i < 300; ++i) idx.push_back(i);
    pk::PointCloud sub = c;
    sub.positions.resize(300);
    sub.normals.resize(300);
    sub.width = 300;
    EXPECT_EQ(pk::compute_global_pfh(c, {}, idx).descriptors.data,
              pk::compute_global_pfh(sub).descriptors.data);
    EXPECT_EQ(pk::compute_global_pfh(pk::PointCloud{}).invalid, 1u);
    const std::vector<int> bad{-1};
    EXPECT_THROW((void)pk::compute_global_pfh(c, {}, bad), pk::InvalidArgument);
}

}  // namespace
