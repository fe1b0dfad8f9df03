// SPDX-License-Identifier: BSD-3-Clause
#include <cmath>
#include <random>
#include <vector>

#include <gtest/gtest.h>

#include "pointkit/core/error.hpp"
#include "pointkit/registration/transformation_estimation.hpp"

namespace pointkit {
namespace {

Isometry3d test_pose(double angle = 0.7) {
    Isometry3d T = Isometry3d::Identity();
    T.linear() =
        Eigen::AngleAxisd(angle, Eigen::Vector3d(0.3, -1, 0.5).normalized()).toRotationMatrix();
    T.translation() = Eigen::Vector3d(0.5, -0.25, 1.0);
    return T;
}

struct Pairs {
    std::vector<Eigen::Vector3f> source, target;
};

Pairs exact_pairs(int n, const Isometry3d& T, uint32_t seed) {
    std::mt19937 rng(seed);
    std::uniform_real_distribution<double> u(-1.0, 1.0);
    Pairs p;
    for (int i = 0; i < n; ++i) {
        const Eigen::Vector3d s(u(rng), u(rng), u(rng));
        p.source.push_back(s.cast<float>());
        p.target.push_back((T * s.cast<float>().cast<double>()).cast<float>());
    }
    return p;
}

TEST(TransformationEstimation, SvdAndHornRecoverExactPose) {
    const Isometry3d T = test_pose();
    const Pairs p = exact_pairs(50, T, 1);
    for (const auto& est :
         {estimate_rigid_svd(p.source, p.target), estimate_rigid_horn(p.source, p.target)}) {
        ASSERT_TRUE(est.valid());
        EXPECT_EQ(est.used, 50);
        EXPECT_LT((est.T_target_source.matrix() - T.matrix()).cwiseAbs().maxCoeff(), 1e-6);
    }
}

TEST(TransformationEstimation, RecoversLargeRotationsAndFarPoints) {
    for (double angle : {0.0, 1.5, 3.0, 3.14159}) {
        Isometry3d T = test_pose(angle);
        T.translation() += Eigen::Vector3d(100, 200, -50);
        const Pairs p = exact_pairs(20, T, 2);
        const auto a = estimate_rigid_svd(p.source, p.target);
        const auto b = estimate_rigid_horn(p.source, p.target);
        ASSERT_TRUE(a.valid() && b.valid());
        EXPECT_LT((a.T_target_source.matrix() - T.matrix()).cwiseAbs().maxCoeff(), 1e-4) << angle;
        EXPECT_LT((b.T_target_source.matrix() - T.matrix()).cwiseAbs().maxCoeff(), 1e-4) << angle;
    }
}

TEST(TransformationEstimation, UsesCorrespondencesAndWeights) {
    const Isometry3d T = test_pose();
    Pairs p = exact_pairs(30, T, 3);
    // Outliers at indices >= 20 with zero weight must not matter.
    for (int i = 20; i < 30; ++i) p.target[static_cast<std::size_t>(i)] += Eigen::Vector3f(1, 2, 3);
    Correspondences c;
    std::vector<float> w;
    for (int i = 29; i >= 0; --i) {
        c.push_back({i, i, 0.0f});
        w.push_back(i >= 20 ? 0.0f : 0.5f + static_cast<float>(i % 3));
    }
    for (const auto& est : {estimate_rigid_svd(p.source, p.target, c, {.weights = w}),
                            estimate_rigid_horn(p.source, p.target, c, {.weights = w})}) {
        ASSERT_TRUE(est.valid());
        EXPECT_EQ(est.used, 20);
        EXPECT_LT((est.T_target_source.matrix() - T.matrix()).cwiseAbs().maxCoeff(), 1e-5);
    }
    w[0] = -1.0f;
    EXPECT_THROW((void)estimate_rigid_svd(p.source, p.target, c, {.weights = w}), InvalidArgument);
    EXPECT_THROW(
        (void)estimate_rigid_svd(p.source, p.target, c, {.weights = std::vector<float>(3)}),
        InvalidArgument);
    Correspondences bad{{0, 99, 0.0f}};
    EXPECT_THROW((void)estimate_rigid_svd(p.source, p.target, bad), InvalidArgument);
}

TEST(TransformationEstimation, DegenerateInputIsFlaggedNotNaN) {
    // Fewer than three pairs.
    const Pairs two = exact_pairs(2, test_pose(), 4);
    for (const auto& est : {estimate_rigid_svd(two.source, two.target),
                            estimate_rigid_horn(two.source, two.target)}) {
        EXPECT_FALSE(est.valid());
        EXPECT_EQ(est.status, EstimationStatus::kTooFewCorrespondences);
        EXPECT_TRUE(est.T_target_source.matrix().isIdentity());
    }
    // Collinear points: rotation about the line is free.
    Pairs line;
    for (int i = 0; i < 10; ++i) {
        const Eigen::Vector3f s = Eigen::Vector3f(1, 2, 3) * (0.1f * static_cast<float>(i));
        line.source.push_back(s);
        line.target.push_back((test_pose() * s.cast<double>()).cast<float>());
    }
    for (const auto& est : {estimate_rigid_svd(line.source, line.target),
                            estimate_rigid_horn(line.source, line.target)}) {
        EXPECT_EQ(est.status, EstimationStatus::kDegenerate);
        EXPECT_TRUE(est.T_target_source.matrix().allFinite());
    }
    // Identical points.
    const std::vector<Eigen::Vector3f> same(5, Eigen::Vector3f(1, 1, 1));
    EXPECT_EQ(estimate_rigid_svd(same, same).status, EstimationStatus::kDegenerate);
    // NaN points are skipped: two finite pairs left.
    Pairs nan = exact_pairs(3, test_pose(), 5);
    nan.source[1] = Eigen::Vector3f::Constant(NAN);
    EXPECT_EQ(estimate_rigid_svd(nan.source, nan.target).status,
              EstimationStatus::kTooFewCorrespondences);
    EXPECT_EQ(to_string(EstimationStatus::kDegenerate), "degenerate");
}

TEST(TransformationEstimation, PointToPlaneRecoversSmallMotion) {
    // Points on the six faces of a box: the planes fix all six degrees of freedom.
    std::mt19937 rng(6);
    std::uniform_real_distribution<float> u(-1.0f, 1.0f);
    std::vector<Eigen::Vector3f> target, normals;
    for (int i = 0; i < 600; ++i) {
        const int axis = i % 3;
        const float side = (i / 3) % 2 == 0 ? 1.0f : -1.0f;
        Eigen::Vector3f p(u(rng), u(rng), u(rng));
        p[axis] = side;
        Eigen::Vector3f n = Eigen::Vector3f::Zero();
        n[axis] = side;
        target.push_back(p);
        normals.push_back(n);
    }
    const Isometry3d T =
        pose_from_euler_xyz(0.01, -0.02, 0.015, Eigen::Vector3d(0.01, 0.02, -0.01));
    std::vector<Eigen::Vector3f> source;
    for (const auto& p : target) source.push_back((T.inverse() * p.cast<double>()).cast<float>());
    Correspondences c;
    for (int i = 0; i < 600; ++i) c.push_back({i, i, 0.0f});
    const auto est = estimate_point_to_plane(source, target, normals, c);
    ASSERT_TRUE(est.valid());
    // One linearised step gets within second order of the motion.
    EXPECT_LT((est.T_target_source.matrix() - T.matrix()).cwiseAbs().maxCoeff(), 2e-3);
    // Iterating converges to the pose.
    Isometry3d acc = est.T_target_source;
    for (int it = 0; it < 5; ++it) {
        std::vector<Eigen::Vector3f> moved;
        for (const auto& p : source) moved.push_back((acc * p.cast<double>()).cast<float>());
        acc = estimate_point_to_plane(moved, target, normals, c).T_target_source * acc;
    }
    EXPECT_LT((acc.matrix() - T.matrix()).cwiseAbs().maxCoeff(), 1e-5);
    // Weighted: halving every weight changes nothing.
    const std::vector<float> w(600, 0.5f);
    const auto est_w = estimate_point_to_plane(source, target, normals, c, {.weights = w});
    EXPECT_LT((est_w.T_target_source.matrix() - est.T_target_source.matrix()).cwiseAbs().maxCoeff(),
              1e-9);
}

TEST(TransformationEstimation, PointToPlaneOnOnePlaneIsDegenerate) {
    std::vector<Eigen::Vector3f> pts, normals;
    for (int i = 0; i < 100; ++i) {
        pts.push_back(
            {0.01f * static_cast<float>(i % 10), 0.01f * static_cast<float>(i / 10), 0.0f});
        normals.push_back({0, 0, 1});
    }
    Correspondences c;
    for (int i = 0; i < 100; ++i) c.push_back({i, i, 0.0f});
    const auto est = estimate_point_to_plane(pts, pts, normals, c);
    EXPECT_EQ(est.status, EstimationStatus::kDegenerate);
    EXPECT_TRUE(est.T_target_source.matrix().isIdentity());
    EXPECT_THROW((void)estimate_point_to_plane(pts, pts, std::vector<Eigen::Vector3f>(3), c),
                 InvalidArgument);
}

TEST(TransformationEstimation, EulerMatchesPclConvention) {
    const Isometry3d T = pose_from_euler_xyz(0.1, 0.2, 0.3, Eigen::Vector3d(1, 2, 3));
    const double ca = std::cos(0.1), sa = std::sin(0.1), cb = std::cos(0.2), sb = std::sin(0.2),
                 cg = std::cos(0.3), sg = std::sin(0.3);
    // PCL's constructTransformationMatrix, first row and last column.
    EXPECT_NEAR(T(0, 0), cg * cb, 1e-12);
    EXPECT_NEAR(T(0, 1), -sg * ca + cg * sb * sa, 1e-12);
    EXPECT_NEAR(T(0, 2), sg * sa + cg * sb * ca, 1e-12);
    EXPECT_NEAR(T(2, 0), -sb, 1e-12);
    EXPECT_NEAR(T(1, 3), 2.0, 1e-12);
}

}  // namespace
}  // namespace pointkit
