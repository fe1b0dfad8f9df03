// SPDX-License-Identifier: BSD-3-Clause
#include <gtest/gtest.h>

#include <cmath>

#include "pointkit/core/transforms.hpp"

namespace pk = pointkit;

TEST(Transforms, CloudMovesPointsRotatesNormalsKeepsNaN) {
    pk::PointCloud c;
    const float nan = std::numeric_limits<float>::quiet_NaN();
    c.positions = {{1, 0, 0}, {nan, nan, nan}};
    c.normals = {{1, 0, 0}, {0, 0, 1}};
    c.width = 2;
    Eigen::Isometry3f T = Eigen::Isometry3f::Identity();
    T.linear() = Eigen::AngleAxisf(static_cast<float>(M_PI / 2), Eigen::Vector3f::UnitZ()).matrix();
    T.translation() = Eigen::Vector3f(0, 0, 2);
    const auto out = pk::transform_cloud(c, T);
    EXPECT_NEAR((out.positions[0] - Eigen::Vector3f(0, 1, 2)).norm(), 0.0f, 1e-6f);
    EXPECT_NEAR((out.normals[0] - Eigen::Vector3f(0, 1, 0)).norm(), 0.0f, 1e-6f);
    EXPECT_FALSE(pk::is_finite(out.positions[1]));
    EXPECT_NEAR((out.sensor_origin - Eigen::Vector3f(0, 0, 2)).norm(), 0.0f, 1e-6f);
}

TEST(Transforms, RotationAngleIsAccurateNearZeroAndPi) {
    for (double a : {1e-7, 1e-3, 0.5, 3.0, M_PI - 1e-6}) {
        const Eigen::Matrix3d R =
            Eigen::AngleAxisd(a, Eigen::Vector3d(1, 2, 3).normalized()).matrix();
        EXPECT_NEAR(pk::rotation_angle(R), a, 1e-9) << a;
    }
}

TEST(Transforms, PoseDifferenceOfInverseComposition) {
    Eigen::Isometry3d A = Eigen::Isometry3d::Identity();
    A.linear() = Eigen::AngleAxisd(0.3, Eigen::Vector3d::UnitY()).matrix();
    A.translation() = Eigen::Vector3d(1, 2, 3);
    Eigen::Isometry3d B = A;
    B.translation() += A.linear() * Eigen::Vector3d(0.01, 0, 0);
    const auto d = pk::pose_difference(A, B);
    EXPECT_NEAR(d.angle, 0.0, 1e-12);
    EXPECT_NEAR(d.translation, 0.01, 1e-12);
}
