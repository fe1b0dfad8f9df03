// SPDX-License-Identifier: BSD-3-Clause
#include <cmath>
#include <numbers>
#include <string>
#include <vector>

#include <gtest/gtest.h>

#include "pointkit/core/error.hpp"
#include "pointkit/core/transforms.hpp"
#include "pointkit/io/point_cloud_io.hpp"
#include "pointkit/registration/sequence_registration.hpp"
#include "registration_synthetic.hpp"
#include "stanford_bunny.hpp"
#include "test_data.hpp"

namespace pointkit {
namespace {

TEST(SequenceRegistration, TurntableStepRotatesAboutTheAxisThroughThePoint) {
    const Eigen::Vector3d axis(0.0, 1.0, 0.0);
    const Eigen::Vector3d point(0.1, 0.0, 0.5);
    const Isometry3d T = turntable_step(axis, point, std::numbers::pi / 2.0);
    EXPECT_TRUE((T * point).isApprox(point));  // the axis is fixed
    EXPECT_TRUE((T * (point + axis)).isApprox(point + axis));
    EXPECT_NEAR(rotation_angle(T.linear()), std::numbers::pi / 2.0, 1e-12);
    // Eight 45-degree steps are a full turn.
    Isometry3d full = Isometry3d::Identity();
    const Isometry3d step = turntable_step(axis, point, std::numbers::pi / 4.0);
    for (int i = 0; i < 8; ++i) full = full * step;
    EXPECT_LT(pose_difference(full, Isometry3d::Identity()).angle, 1e-12);
    EXPECT_LT(pose_difference(full, Isometry3d::Identity()).translation, 1e-12);
    EXPECT_THROW((void)turntable_step(Eigen::Vector3d::Zero(), point, 1.0), InvalidArgument);
}

TEST(SequenceRegistration, TwoMovedCopiesWithNanPointsAreRegistered) {
    // The bumpy surface and a moved copy of it (NaN points added): global alignment + ICP.
    PointCloud a = testing::bumpy_surface();
    a.positions.push_back(Eigen::Vector3f::Constant(NAN));
    a.width = static_cast<uint32_t>(a.size());
    const Isometry3f T_b_a = testing::random_motion(21);
    PointCloud b = transform_cloud(a, T_b_a);
    a.sensor_origin = Eigen::Vector3f(0.0f, 0.0f, 1.0f);
    b.sensor_origin = T_b_a * a.sensor_origin;
    const std::vector<PointCloud> frames{a, b};
    SequenceRegistrationParams p;
    p.voxel_size = 0.005f;
    p.fine_voxel_size = 0.0f;
    p.feature_radius = 0.03f;
    p.normal_radius = 0.015f;
    p.fine_icp_distance = 0.005f;
    p.global.max_iterations = 1000;
    for (int threads : {1, 2}) {
        p.threads = threads;
        const SequenceRegistrationResult r = register_sequence(frames, p);
        ASSERT_TRUE(r.all_registered);
        EXPECT_EQ(r.frames[1].method, "global");
        const PoseDifference d =
            pose_difference(r.poses[1], T_b_a.inverse().cast<double>());  // T_a_b
        EXPECT_LT(d.angle, 1e-4);
        EXPECT_LT(d.translation, 1e-5);
        ASSERT_EQ(r.graph.edges.size(), 1U);
        EXPECT_GT(r.edge_fitness[0], 0.99);
    }
    const PointCloud fused = fuse_frames(
        frames, std::vector<Isometry3d>{Isometry3d::Identity(), T_b_a.inverse().cast<double>()});
    EXPECT_EQ(fused.size(), 2 * (a.size() - 1));
    EXPECT_TRUE(fused.is_dense());
}

TEST(SequenceRegistration, OneFrameAndBadParameters) {
    const std::vector<PointCloud> one{testing::bumpy_surface()};
    const SequenceRegistrationResult r = register_sequence(one, {.voxel_size = 0.01f});
    ASSERT_EQ(r.poses.size(), 1U);
    EXPECT_TRUE(r.poses[0].isApprox(Isometry3d::Identity()));
    EXPECT_TRUE(r.all_registered);
    EXPECT_THROW((void)register_sequence(std::span<const PointCloud>{}), InvalidArgument);
    EXPECT_THROW((void)register_sequence(one, {.voxel_size = 0.0f}), InvalidArgument);
    EXPECT_THROW((void)register_sequence(one, {.fine_voxel_size = -1.0f}), InvalidArgument);
    EXPECT_THROW((void)register_sequence(one, {.icp_iterations = 0}), InvalidArgument);
    EXPECT_THROW((void)register_sequence(one, {.min_overlap = 2.0f}), InvalidArgument);
    EXPECT_THROW((void)fuse_frames(one, std::vector<Isometry3d>{}), InvalidArgument);
}

/// Issue 5 acceptance: the ten Stanford bunny scans, no initial poses (global alignment + ICP +
/// loop closure), every scan within 1 degree and 2 mm of bun.conf (relative to bun000).
TEST(SequenceRegistrationData, StanfordBunnyTenScansWithoutInitialPoses) {
    POINTKIT_REQUIRE_DATA("stanford-bunny-scans/bun.conf");
    const auto conf = testing::read_bunny_conf();
    std::vector<PointCloud> frames;
    for (const auto& f : testing::bunny_scan_order())
        frames.push_back(
            read_point_cloud(testing::data_path(std::string(testing::kBunnyScanDir) + "/" + f)));
    SequenceRegistrationParams p;
    p.viewpoint = Eigen::Vector3f(0.0f, 0.0f, 1.0f);  // the scanner looks from +z
    p.global.max_iterations = 5000;
    const SequenceRegistrationResult r = register_sequence(frames, p);
    EXPECT_TRUE(r.all_registered);
    for (std::size_t k = 0; k < frames.size(); ++k) {
        const std::string& name = testing::bunny_scan_order()[k];
        const Isometry3d truth = testing::bunny_pose_relative_to_bun000(conf, name);
        const PoseDifference d = pose_difference(r.poses[k], truth);
        const double deg = d.angle * 180.0 / std::numbers::pi;
        const double mm = d.translation * 1000.0;
        std::printf("%-12s %-7s fitness %.3f  error %.3f deg %.3f mm\n", name.c_str(),
                    r.frames[k].method.c_str(), r.frames[k].fitness, deg, mm);
        EXPECT_LT(deg, 1.0) << name;
        EXPECT_LT(mm, 2.0) << name;
    }
}

}  // namespace
}  // namespace pointkit
