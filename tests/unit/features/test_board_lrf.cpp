// SPDX-License-Identifier: BSD-3-Clause
// BOARD local reference frame: closed-form frames, the margin rule (and its deliberate deviation
// from PCL's zero default margin), NaN rows, rigid motion, threads and errors.
#include <gtest/gtest.h>

#include <cmath>
#include <cstring>
#include <limits>
#include <random>
#include <vector>

#include <Eigen/Geometry>

#include "pointkit/core/error.hpp"
#include "pointkit/features/local_reference_frame.hpp"

namespace pk = pointkit;

namespace {

/// Grid on z = x^2 + y^2 + 5 x^3 (steeper towards +x) with exact upward normals; point 0 is the
/// origin.
pk::PointCloud skewed_bowl() {
    pk::PointCloud c;
    auto add = [&](float x, float y) {
        c.positions.emplace_back(x, y, x * x + y * y + 5.0f * x * x * x);
        c.normals.push_back(
            Eigen::Vector3f(-(2.0f * x + 15.0f * x * x), -2.0f * y, 1.0f).normalized());
    };
    add(0.0f, 0.0f);
    for (int i = -12; i <= 12; ++i)
        for (int j = -12; j <= 12; ++j)
            if (i != 0 || j != 0) add(0.01f * static_cast<float>(i), 0.01f * static_cast<float>(j));
    c.width = static_cast<uint32_t>(c.positions.size());
    return c;
}

}  // namespace

TEST(BoardLrf, ClosedFormOnASkewedBowl) {
    const pk::PointCloud c = skewed_bowl();
    const pk::KdTree tree(c);
    const int q[] = {0};
    const auto r = pk::compute_board_lrf(c, tree, {.radius = 0.1f}, q);
    ASSERT_EQ(r.invalid, 0u);
    const Eigen::Matrix3f& f = r.frames[0];
    // z: the fitted plane's normal, up like the normals. x: towards the projection of the margin
    // point (0.85 R < d < R) whose exact normal is most inclined to z, found here by brute force.
    const Eigen::Vector3f z = f.row(2).transpose();
    EXPECT_GT(z.dot(Eigen::Vector3f::UnitZ()), 0.99f);
    float best = 2.0f;
    Eigen::Vector3f expected = Eigen::Vector3f::Zero();
    for (std::size_t i = 1; i < c.size(); ++i) {
        const float d2 = c.positions[i].squaredNorm();
        if (d2 <= 0.85f * 0.85f * 0.01f || d2 >= 0.01f) continue;
        const float cosine = z.dot(c.normals[i]);
        if (cosine < best) {
            best = cosine;
            expected = (c.positions[i] - z.dot(c.positions[i]) * z).normalized();
        }
    }
    EXPECT_GT(f.row(0).dot(expected.transpose()), 1.0f - 1e-5f);
    EXPECT_GT(expected.x(), 0.8f);  // the steep side
    EXPECT_TRUE((f * f.transpose()).isIdentity(1e-5f));
    EXPECT_NEAR(f.determinant(), 1.0f, 1e-5f);
    EXPECT_NEAR(f.row(0).dot(f.row(2)), 0.0f, 1e-6f);
}

TEST(BoardLrf, XComesFromTheMarginEvenWithTheDefaultTangentRadius) {
    // A flat disc (normals +z) with one strongly tilted normal near the centre at +y and a mildly
    // tilted one on the margin at +x. With the margin at 0.85 R the margin point decides: x = +e_x.
    // (PCL's default, tangent radius 0, squares into a zero margin and would pick +y.)
    pk::PointCloud c;
    c.positions.emplace_back(0.0f, 0.0f, 0.0f);
    c.normals.emplace_back(0.0f, 0.0f, 1.0f);
    std::mt19937 rng(5);
    std::uniform_real_distribution<float> u(-0.1f, 0.1f);
    for (int i = 0; i < 300; ++i) {
        const float x = u(rng);
        const float y = u(rng);
        if (x * x + y * y > 0.8f * 0.8f * 0.1f * 0.1f || x * x + y * y < 1e-6f) continue;
        c.positions.emplace_back(x, y, 0.0f);
        c.normals.emplace_back(0.0f, 0.0f, 1.0f);
    }
    c.positions.emplace_back(0.0f, 0.02f, 0.0f);
    c.normals.push_back(Eigen::Vector3f(0.0f, 1.0f, 1.0f).normalized());
    c.positions.emplace_back(0.095f, 0.0f, 0.0f);
    c.normals.push_back(Eigen::Vector3f(0.2f, 0.0f, 1.0f).normalized());
    const pk::KdTree tree(c);
    const int q[] = {0};
    const auto def = pk::compute_board_lrf(c, tree, {.radius = 0.1f}, q);
    const auto explicit_r =
        pk::compute_board_lrf(c, tree, {.radius = 0.1f, .tangent_radius = 0.1f}, q);
    EXPECT_GT(def.frames[0].row(0).dot(Eigen::RowVector3f::UnitX()), 0.999f);
    EXPECT_TRUE(def.frames[0].isApprox(explicit_r.frames[0]));
    // A margin of 0.1 (the inner point beyond it) lets the inner, steeper normal win: x = +e_y.
    const auto inner = pk::compute_board_lrf(c, tree, {.radius = 0.1f, .margin = 0.1f}, q);
    EXPECT_GT(std::abs(inner.frames[0].row(0).dot(Eigen::RowVector3f::UnitY())), 0.999f);
}

TEST(BoardLrf, InvalidRowsRigidMotionThreadsAndErrors) {
    pk::PointCloud c = skewed_bowl();
    c.positions.emplace_back(3.0f, 3.0f, 3.0f);  // isolated
    c.normals.emplace_back(0.0f, 0.0f, 1.0f);
    c.positions.emplace_back(std::numeric_limits<float>::quiet_NaN(), 0.0f, 0.0f);
    c.normals.emplace_back(0.0f, 0.0f, 1.0f);
    c.width = static_cast<uint32_t>(c.positions.size());
    const pk::KdTree tree(c);
    const auto a = pk::compute_board_lrf(c, tree, {.radius = 0.05f, .threads = 1});
    const auto b = pk::compute_board_lrf(c, tree, {.radius = 0.05f, .threads = 2});
    EXPECT_EQ(a.invalid, 2u);
    const auto fa = a.flattened();
    const auto fb = b.flattened();
    ASSERT_EQ(fa.size(), fb.size());
    EXPECT_EQ(std::memcmp(fa.data(), fb.data(), fa.size() * sizeof(float)), 0);

    Eigen::Isometry3f T = Eigen::Isometry3f::Identity();
    T.rotate(Eigen::AngleAxisf(1.1f, Eigen::Vector3f(0.3f, 1.0f, -0.4f).normalized()));
    T.pretranslate(Eigen::Vector3f(1.0f, 2.0f, -0.5f));
    pk::PointCloud m = c;
    for (std::size_t i = 0; i < c.size(); ++i) {
        m.positions[i] = T * c.positions[i];
        m.normals[i] = T.linear() * c.normals[i];
    }
    const pk::KdTree tm(m);
    const auto rm = pk::compute_board_lrf(m, tm, {.radius = 0.05f});
    std::size_t same = 0, valid = 0;
    for (std::size_t i = 0; i < c.size(); ++i) {
        if (!std::isfinite(a.frames[i](0, 0))) continue;
        ++valid;
        same += (a.frames[i] * T.linear().transpose()).isApprox(rm.frames[i], 1e-3f) ? 1 : 0;
    }
    EXPECT_GE(same, valid * 95 / 100);

    // All normals NaN: no frame.
    pk::PointCloud nan_normals = skewed_bowl();
    for (auto& nrm : nan_normals.normals) nrm.setConstant(std::numeric_limits<float>::quiet_NaN());
    const pk::KdTree tn(nan_normals);
    EXPECT_EQ(pk::compute_board_lrf(nan_normals, tn, {.radius = 0.05f}).invalid,
              nan_normals.size());

    EXPECT_THROW((void)pk::compute_board_lrf(c, tree, {.radius = 0.0f}), pk::InvalidArgument);
    EXPECT_THROW((void)pk::compute_board_lrf(c, tree, {.radius = 0.1f, .tangent_radius = -1.0f}),
                 pk::InvalidArgument);
    EXPECT_THROW((void)pk::compute_board_lrf(c, tree, {.radius = 0.1f, .margin = 0.0f}),
                 pk::InvalidArgument);
    pk::PointCloud no_normals = c;
    no_normals.normals.clear();
    EXPECT_THROW((void)pk::compute_board_lrf(no_normals, tree), pk::InvalidArgument);
}
