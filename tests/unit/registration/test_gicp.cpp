// SPDX-License-Identifier: BSD-3-Clause
#include <cmath>
#include <limits>
#include <random>
#include <vector>

#include <gtest/gtest.h>

#include "pointkit/core/error.hpp"
#include "pointkit/core/transforms.hpp"
#include "pointkit/filters/voxel_grid.hpp"
#include "pointkit/io/point_cloud_io.hpp"
#include "pointkit/registration/gicp.hpp"
#include "registration_synthetic.hpp"
#include "stanford_bunny.hpp"

namespace pointkit {
namespace {

/// The bumpy blob, sampled twice independently: GICP must not rely on shared points.
PointCloud bumpy(int n, uint32_t seed) { return testing::bumpy_blob_points(n, seed); }

Isometry3d offset() {
    Isometry3d T = Isometry3d::Identity();
    T.linear() = Eigen::AngleAxisd(0.1, Eigen::Vector3d(1, 2, -1).normalized()).toRotationMatrix();
    T.translation() = Eigen::Vector3d(0.01, -0.008, 0.005);
    return T;
}

TEST(Gicp, CovariancesAreDiscsAlongTheSurface) {
    PointCloud plane;
    for (int i = 0; i < 30; ++i)
        for (int j = 0; j < 30; ++j) plane.positions.emplace_back(0.002f * i, 0.002f * j, 0.0f);
    plane.positions.emplace_back(std::numeric_limits<float>::quiet_NaN(), 0.0f, 0.0f);
    const KdTree tree(plane);
    const auto C = gicp_covariances(plane, tree, 20, 1e-3);
    ASSERT_EQ(C.size(), plane.size());
    EXPECT_FALSE(C.back().allFinite());
    for (std::size_t i = 0; i + 1 < C.size(); ++i) {
        // n^T C n = epsilon along the normal (z), 1 in the plane.
        EXPECT_NEAR(C[i](2, 2), 1e-3, 1e-9);
        EXPECT_NEAR(C[i](0, 0) + C[i](1, 1), 2.0, 1e-9);
    }
    EXPECT_THROW((void)gicp_covariances(plane, tree, 2), InvalidArgument);
    EXPECT_THROW((void)gicp_covariances(plane, tree, 20, 0.0), InvalidArgument);
}

TEST(Gicp, RecoversAPoseBetweenTwoDifferentSamplings) {
    const PointCloud target = bumpy(4000, 1);
    const Isometry3d truth = offset();
    const PointCloud source = transform_cloud(bumpy(4000, 2), truth.inverse().cast<float>());
    const KdTree tree(target);
    const IcpResult r = gicp(source, target, tree, {.max_correspondence_distance = 0.05f});
    EXPECT_TRUE(r.converged) << to_string(r.stop);
    const PoseDifference d = pose_difference(r.T_target_source, truth);
    // Independent samplings: the answer is exact only up to the sampling (spacing ~5 mm).
    EXPECT_LT(d.angle, 0.002);
    EXPECT_LT(d.translation, 0.0005);
    EXPECT_GT(r.fitness, 0.99);
    EXPECT_LT(r.iterations, 30);
}

TEST(Gicp, IdenticalForOneAndTwoThreadsAndNeverNaN) {
    const PointCloud target = bumpy(3000, 3);
    PointCloud source = transform_cloud(bumpy(3000, 4), offset().inverse().cast<float>());
    source.positions[10] = Eigen::Vector3f::Constant(std::numeric_limits<float>::quiet_NaN());
    const KdTree tree(target);
    const IcpResult a = gicp(source, target, tree, {.threads = 1});
    const IcpResult b = gicp(source, target, tree, {.threads = 2});
    EXPECT_TRUE(a.T_target_source.matrix() == b.T_target_source.matrix());
    EXPECT_EQ(a.iterations, b.iterations);
    // Nothing within reach: a clear stop, a finite pose.
    Isometry3d far = Isometry3d::Identity();
    far.translation() = Eigen::Vector3d(10, 0, 0);
    const IcpResult none = gicp(source, target, tree, {}, far);
    EXPECT_EQ(none.stop, IcpStop::kTooFewCorrespondences);
    EXPECT_FALSE(none.converged);
    EXPECT_TRUE(none.T_target_source.matrix().allFinite());
    EXPECT_THROW((void)gicp(source, target, tree, {.max_correspondence_distance = 0.0f}),
                 InvalidArgument);
    const PointCloud other = bumpy(10, 5);
    EXPECT_THROW((void)gicp(source, other, tree), InvalidArgument);  // tree not over target
    // Empty source or target: a clear stop, never NaN.
    const PointCloud empty;
    const KdTree empty_tree(empty);
    for (const IcpResult& e : {gicp(empty, target, tree), gicp(source, empty, empty_tree)}) {
        EXPECT_EQ(e.stop, IcpStop::kTooFewCorrespondences);
        EXPECT_FALSE(e.converged);
        EXPECT_TRUE(e.T_target_source.matrix().allFinite());
    }
}

TEST(Gicp, AlignsBunnyScansToGroundTruth) {
    POINTKIT_REQUIRE_DATA(std::string(testing::kBunnyScanDir) + "/bun000.ply");
    const auto conf = testing::read_bunny_conf();
    const auto load = [](const char* f) {
        return voxel_grid(
            read_point_cloud(testing::data_path(std::string(testing::kBunnyScanDir) + "/" + f)),
            {.leaf_size = Eigen::Vector3f::Constant(0.002f)});
    };
    const PointCloud target = load("bun000.ply");
    const PointCloud source = load("bun045.ply");
    const Isometry3d truth = testing::bunny_pose_relative_to_bun000(conf, "bun045.ply");
    // Start 5 degrees and 1 cm off the truth.
    Isometry3d start = truth;
    start.linear() =
        Eigen::AngleAxisd(0.087, Eigen::Vector3d::UnitY()).toRotationMatrix() * start.linear();
    start.translation() += Eigen::Vector3d(0.01, 0.0, 0.0);
    const KdTree tree(target);
    const IcpResult r = gicp(source, target, tree, {.max_correspondence_distance = 0.01f}, start);
    const PoseDifference d = pose_difference(r.T_target_source, truth);
    std::printf("GICP bun045 -> bun000: %.3f deg, %.2f mm, %d iterations, stop %s\n",
                d.angle * 180.0 / M_PI, d.translation * 1000.0, r.iterations,
                std::string(to_string(r.stop)).c_str());
    EXPECT_LT(d.angle, 1.0 * M_PI / 180.0);
    EXPECT_LT(d.translation, 0.002);
}

}  // namespace
}  // namespace pointkit
