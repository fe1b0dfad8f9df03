// SPDX-License-Identifier: BSD-3-Clause
// Voxel grid, approximate voxel grid, uniform and random sampling: closed-form expectations.

#include <algorithm>
#include <array>
#include <cmath>
#include <limits>
#include <map>
#include <random>

#include <gtest/gtest.h>

#include "pointkit/core/error.hpp"
#include "pointkit/filters/approximate_voxel_grid.hpp"
#include "pointkit/filters/random_sampling.hpp"
#include "pointkit/filters/uniform_sampling.hpp"
#include "pointkit/filters/voxel_grid.hpp"

namespace pointkit {
namespace {

constexpr float kNaN = std::numeric_limits<float>::quiet_NaN();

PointCloud cloud_of(std::vector<Eigen::Vector3f> pts) {
    PointCloud c;
    c.positions = std::move(pts);
    c.width = static_cast<uint32_t>(c.size());
    return c;
}

PointCloud random_cloud(std::size_t n, uint32_t seed, float extent = 1.0f) {
    std::mt19937 rng(seed);
    std::uniform_real_distribution<float> u(-extent, extent);
    PointCloud c;
    for (std::size_t i = 0; i < n; ++i) c.positions.emplace_back(u(rng), u(rng), u(rng));
    c.width = static_cast<uint32_t>(n);
    return c;
}

TEST(VoxelGrid, CentroidOfKnownPointsWithAttributes) {
    // Two voxels of 1 m: {0.1, 0.3} x ... in voxel (0,0,0), one point in voxel (1,0,0).
    PointCloud c = cloud_of({{0.1f, 0.2f, 0.3f}, {0.3f, 0.4f, 0.5f}, {1.5f, 0.5f, 0.5f}});
    c.normals = {{0, 0, 1}, {0, 1, 0}, {1, 0, 0}};
    c.colors = {{10, 20, 30, 255}, {11, 21, 31, 255}, {200, 100, 50, 255}};
    c.intensities = {1.0f, 3.0f, 7.0f};
    c.curvatures = {0.1f, kNaN, 0.5f};
    c.labels = {4, 4, 9};
    c.extra_fields.push_back({"range", ScalarType::kFloat32, 1, {2.0, 4.0, 8.0}});
    const PointCloud v = voxel_grid(c, {.leaf_size = Eigen::Vector3f::Constant(1.0f)});
    ASSERT_EQ(v.size(), 2u);
    EXPECT_NEAR(v.positions[0].x(), 0.2f, 1e-6f);
    EXPECT_NEAR(v.positions[0].y(), 0.3f, 1e-6f);
    EXPECT_NEAR(v.positions[0].z(), 0.4f, 1e-6f);
    EXPECT_TRUE(v.positions[1].isApprox(Eigen::Vector3f(1.5f, 0.5f, 0.5f)));
    const float s = std::sqrt(0.5f);
    EXPECT_TRUE(v.normals[0].isApprox(Eigen::Vector3f(0, s, s), 1e-6f));
    EXPECT_EQ(v.colors[0], (Color{10, 20, 30, 255}));  // 10.5 truncated, as PCL
    EXPECT_FLOAT_EQ(v.intensities[0], 2.0f);
    EXPECT_FLOAT_EQ(v.curvatures[0], 0.1f);  // the NaN curvature is left out
    EXPECT_EQ(v.labels[0], 4u);
    EXPECT_EQ(v.labels[1], 9u);
    ASSERT_EQ(v.extra_fields.size(), 1u);
    EXPECT_DOUBLE_EQ(v.extra_fields[0].values[0], 3.0);
    EXPECT_DOUBLE_EQ(v.extra_fields[0].values[1], 8.0);
    EXPECT_NO_THROW(v.validate());
}

TEST(VoxelGrid, PerAxisLeafAndMinPoints) {
    // Leaf 1 x 1 x 10: points at z 0 and 5 share a voxel; a lone point is dropped with min 2.
    const PointCloud c = cloud_of({{0.5f, 0.5f, 0.0f}, {0.5f, 0.5f, 5.0f}, {3.5f, 0.5f, 0.0f}});
    const PointCloud v =
        voxel_grid(c, {.leaf_size = {1.0f, 1.0f, 10.0f}, .min_points_per_voxel = 2});
    ASSERT_EQ(v.size(), 1u);
    EXPECT_TRUE(v.positions[0].isApprox(Eigen::Vector3f(0.5f, 0.5f, 2.5f)));
}

TEST(VoxelGrid, OrderedByVoxelIndexXFastest) {
    const PointCloud c =
        cloud_of({{0.5f, 1.5f, 0.5f}, {1.5f, 0.5f, 0.5f}, {0.5f, 0.5f, 1.5f}, {0.5f, 0.5f, 0.5f}});
    const PointCloud v = voxel_grid(c, {.leaf_size = Eigen::Vector3f::Ones()});
    ASSERT_EQ(v.size(), 4u);
    EXPECT_EQ(v.positions[0], Eigen::Vector3f(0.5f, 0.5f, 0.5f));
    EXPECT_EQ(v.positions[1], Eigen::Vector3f(1.5f, 0.5f, 0.5f));
    EXPECT_EQ(v.positions[2], Eigen::Vector3f(0.5f, 1.5f, 0.5f));
    EXPECT_EQ(v.positions[3], Eigen::Vector3f(0.5f, 0.5f, 1.5f));
}

TEST(VoxelGrid, EmptyAndAllNaN) {
    EXPECT_TRUE(voxel_grid(PointCloud{}).empty());
    PointCloud nan = cloud_of({Eigen::Vector3f::Constant(kNaN), {kNaN, 0, 0}});
    nan.intensities = {1, 2};
    const PointCloud v = voxel_grid(nan);
    EXPECT_TRUE(v.empty());
    EXPECT_NO_THROW(v.validate());
}

TEST(VoxelGrid, NaNPointsIgnored) {
    const PointCloud c =
        cloud_of({{0.1f, 0.1f, 0.1f}, Eigen::Vector3f::Constant(kNaN), {0.3f, 0.3f, 0.3f}});
    const PointCloud v = voxel_grid(c, {.leaf_size = Eigen::Vector3f::Ones()});
    ASSERT_EQ(v.size(), 1u);
    EXPECT_TRUE(v.positions[0].isApprox(Eigen::Vector3f::Constant(0.2f)));
}

TEST(VoxelGrid, BadParametersThrow) {
    const PointCloud c = random_cloud(10, 1);
    EXPECT_THROW((void)voxel_grid(c, {.leaf_size = {0.0f, 1.0f, 1.0f}}), InvalidArgument);
    EXPECT_THROW((void)voxel_grid(c, {.leaf_size = Eigen::Vector3f::Constant(-0.1f)}),
                 InvalidArgument);
    EXPECT_THROW((void)voxel_grid(c, {.leaf_size = Eigen::Vector3f::Constant(kNaN)}),
                 InvalidArgument);
    EXPECT_THROW((void)voxel_grid(c, {.min_points_per_voxel = 0}), InvalidArgument);
    try {
        (void)voxel_grid(c, {.leaf_size = Eigen::Vector3f::Constant(1e-6f)});
        FAIL() << "expected an overflow error";
    } catch (const InvalidArgument& e) {
        EXPECT_NE(std::string(e.what()).find("overflow"), std::string::npos) << e.what();
        EXPECT_NE(std::string(e.what()).find("leaf_size"), std::string::npos) << e.what();
    }
}

TEST(VoxelGrid, IdenticalForOneAndTwoThreads) {
    PointCloud c = random_cloud(200000, 7);
    c.intensities.resize(c.size());
    for (std::size_t i = 0; i < c.size(); ++i) c.intensities[i] = static_cast<float>(i % 13);
    const PointCloud a =
        voxel_grid(c, {.leaf_size = Eigen::Vector3f::Constant(0.05f), .threads = 1});
    const PointCloud b =
        voxel_grid(c, {.leaf_size = Eigen::Vector3f::Constant(0.05f), .threads = 2});
    ASSERT_EQ(a.size(), b.size());
    EXPECT_EQ(a.positions, b.positions);
    EXPECT_EQ(a.intensities, b.intensities);
}

TEST(VoxelGrid, MatchesBruteForceOnRandomCloud) {
    const PointCloud c = random_cloud(5000, 3);
    const float leaf = 0.2f;
    const PointCloud v = voxel_grid(c, {.leaf_size = Eigen::Vector3f::Constant(leaf)});
    // Every output point is the mean of the input points of its voxel.
    const float inv = 1.0f / leaf;
    std::map<std::array<int, 3>, std::pair<Eigen::Vector3d, int>> voxels;
    for (const auto& p : c.positions) {
        auto [it, fresh] = voxels.try_emplace(
            {static_cast<int>(std::floor(p.x() * inv)), static_cast<int>(std::floor(p.y() * inv)),
             static_cast<int>(std::floor(p.z() * inv))},
            Eigen::Vector3d::Zero(), 0);
        auto& e = it->second;
        e.first += p.cast<double>();
        ++e.second;
    }
    ASSERT_EQ(v.size(), voxels.size());
    for (const auto& p : v.positions) {
        // The centroid lies in its voxel.
        const auto& e = voxels.at({static_cast<int>(std::floor(p.x() * inv)),
                                   static_cast<int>(std::floor(p.y() * inv)),
                                   static_cast<int>(std::floor(p.z() * inv))});
        EXPECT_LT((p - (e.first / e.second).cast<float>()).cwiseAbs().maxCoeff(), 1e-6f);
    }
}

TEST(ApproximateVoxelGrid, SeparateVoxelsAndCollisionFlush) {
    // Two far-apart points in the same voxel and one in another voxel.
    const PointCloud c = cloud_of({{0.1f, 0.1f, 0.1f}, {5.5f, 0.5f, 0.5f}, {0.3f, 0.3f, 0.3f}});
    const PointCloud v = approximate_voxel_grid(c, {.leaf_size = Eigen::Vector3f::Ones()});
    ASSERT_EQ(v.size(), 2u);
    EXPECT_THROW((void)approximate_voxel_grid(c, {.leaf_size = Eigen::Vector3f::Zero()}),
                 InvalidArgument);
    // Voxels (0,0,0) and (512,0,0) hash to slots 0 and 512*7171 mod 512 = 0: a collision, so
    // the first voxel is flushed and then seen again, giving three output points.
    const PointCloud coll =
        cloud_of({{0.5f, 0.5f, 0.5f}, {512.5f, 0.5f, 0.5f}, {0.25f, 0.5f, 0.5f}});
    const PointCloud w = approximate_voxel_grid(coll, {.leaf_size = Eigen::Vector3f::Ones()});
    ASSERT_EQ(w.size(), 3u);
    EXPECT_EQ(w.positions[0], Eigen::Vector3f(0.5f, 0.5f, 0.5f));
}

TEST(UniformSampling, NearestToVoxelCentre) {
    // Voxel (0,0,0) of leaf 1 has centre (0.5, 0.5, 0.5).
    const PointCloud c = cloud_of({{0.1f, 0.1f, 0.1f},
                                   {0.45f, 0.5f, 0.55f},
                                   {0.9f, 0.9f, 0.9f},
                                   {1.2f, 0.5f, 0.5f},
                                   Eigen::Vector3f::Constant(kNaN)});
    const Indices idx = uniform_sampling(c, {.leaf_size = 1.0f});
    EXPECT_EQ(idx, (Indices{1, 3}));
}

TEST(UniformSampling, TiesKeepTheFirst) {
    const PointCloud c = cloud_of({{0.4f, 0.5f, 0.5f}, {0.6f, 0.5f, 0.5f}});
    EXPECT_EQ(uniform_sampling(c, {.leaf_size = 1.0f}), (Indices{0}));
}

TEST(UniformSampling, EmptyThreadsAndErrors) {
    EXPECT_TRUE(uniform_sampling(PointCloud{}).empty());
    const PointCloud c = random_cloud(100000, 9);
    EXPECT_EQ(uniform_sampling(c, {.leaf_size = 0.05f, .threads = 1}),
              uniform_sampling(c, {.leaf_size = 0.05f, .threads = 2}));
    EXPECT_THROW((void)uniform_sampling(c, {.leaf_size = 0.0f}), InvalidArgument);
}

TEST(RandomSampling, SeededCountAndOrder) {
    PointCloud c = random_cloud(1000, 5);
    c.positions[3] = Eigen::Vector3f::Constant(kNaN);
    const Indices a = random_sampling(c, {.count = 100, .seed = 42});
    const Indices b = random_sampling(c, {.count = 100, .seed = 42});
    const Indices d = random_sampling(c, {.count = 100, .seed = 43});
    EXPECT_EQ(a.size(), 100u);
    EXPECT_EQ(a, b);
    EXPECT_NE(a, d);
    EXPECT_TRUE(std::is_sorted(a.begin(), a.end()));
    EXPECT_EQ(std::find(a.begin(), a.end(), 3), a.end());
    EXPECT_EQ(random_sampling(c, {.count = 5000}).size(), 999u);
    EXPECT_EQ(random_sampling(c, {.count = 999}).size(), 999u);
    EXPECT_TRUE(random_sampling(c, {.count = 0}).empty());
}

}  // namespace
}  // namespace pointkit
