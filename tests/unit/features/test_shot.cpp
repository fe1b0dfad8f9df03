// SPDX-License-Identifier: BSD-3-Clause
// SHOT LRF, SHOT and colour SHOT: closed-form frames, unit norm, rigid-motion invariance, the
// colour part's closed form on a single-colour cloud, NaN rows, threads and errors.
#include <gtest/gtest.h>

#include <cmath>
#include <cstring>
#include <limits>
#include <random>
#include <vector>

#include <Eigen/Geometry>

#include "pointkit/core/error.hpp"
#include "pointkit/features/local_reference_frame.hpp"
#include "pointkit/features/shot.hpp"
#include "surface_fixtures.hpp"

namespace pk = pointkit;

namespace {

using pk::testing::relative_l1;
using pk::testing::same_bits;
using pk::testing::some_motion;
using pk::testing::transformed;

/// The test surface of this file (see surface_fixtures.hpp).
pk::PointCloud wavy_surface(int n = 30) { return pk::testing::wavy_surface(n, 0.04f, 7, true); }

constexpr float kRadius = 0.15f;

}  // namespace

TEST(ShotLrf, ClosedFormOnAnAsymmetricBowl) {
    // Points on the bowl z = 2 (x^2 + y^2) over x in [-0.02, 0.04], y in [-0.01, 0.01]: the
    // largest spread is along x with most points at x > 0, the surface curves up: x = +e_x,
    // z = +e_z, y = z x x = +e_y.
    pk::PointCloud c;
    c.positions.emplace_back(0.0f, 0.0f, 0.0f);
    for (int i = -10; i <= 20; ++i)
        for (int j = -5; j <= 5; ++j) {
            if (i == 0 && j == 0) continue;
            const float x = 0.002f * static_cast<float>(i);
            const float y = 0.002f * static_cast<float>(j) + 0.0001f * static_cast<float>(i);
            c.positions.emplace_back(x, y, 2.0f * (x * x + y * y));
        }
    const pk::KdTree tree(c);
    const int q[] = {0};
    const auto r = pk::compute_shot_lrf(c, tree, {.radius = 0.1f}, q);
    ASSERT_EQ(r.frames.size(), 1u);
    EXPECT_EQ(r.invalid, 0u);
    const Eigen::Matrix3f& f = r.frames[0];
    EXPECT_GT(f.row(0).dot(Eigen::RowVector3f::UnitX()), 0.99f);
    EXPECT_GT(f.row(1).dot(Eigen::RowVector3f::UnitY()), 0.99f);
    EXPECT_GT(f.row(2).dot(Eigen::RowVector3f::UnitZ()), 0.99f);
    EXPECT_TRUE((f * f.transpose()).isIdentity(1e-5f));
    EXPECT_NEAR(f.determinant(), 1.0f, 1e-5f);
}

TEST(ShotLrf, FollowsRigidMotionAndNeedsFiveNeighbours) {
    const pk::PointCloud c = wavy_surface();
    const Eigen::Isometry3f T = some_motion();
    const pk::PointCloud m = transformed(c, T);
    const pk::KdTree tc(c);
    const pk::KdTree tm(m);
    const auto a = pk::compute_shot_lrf(c, tc, {.radius = kRadius});
    const auto b = pk::compute_shot_lrf(m, tm, {.radius = kRadius});
    ASSERT_EQ(a.frames.size(), c.size());
    std::size_t same = 0;
    for (std::size_t i = 0; i < c.size(); ++i) {
        const Eigen::Matrix3f moved = a.frames[i] * T.linear().transpose();  // rows rotate
        same += moved.isApprox(b.frames[i], 1e-3f) ? 1 : 0;
    }
    EXPECT_GE(same, c.size() * 99 / 100);

    // Four neighbours besides the query: no frame; a NaN query: no frame.
    pk::PointCloud few;
    for (int i = 0; i < 5; ++i)
        few.positions.emplace_back(0.01f * static_cast<float>(i),
                                   0.001f * static_cast<float>(i * i), 0.0f);
    few.positions.emplace_back(std::numeric_limits<float>::quiet_NaN(), 0.0f, 0.0f);
    const pk::KdTree tf(few);
    const auto r = pk::compute_shot_lrf(few, tf, {.radius = 1.0f});
    EXPECT_EQ(r.invalid, 6u);
    EXPECT_TRUE(std::isnan(r.frames[0](0, 0)));
    few.positions.emplace_back(0.05f, 0.003f, 0.001f);
    const pk::KdTree tf2(few);
    const auto r2 = pk::compute_shot_lrf(few, tf2, {.radius = 1.0f});
    EXPECT_EQ(r2.invalid, 1u);  // only the NaN point
}

TEST(ShotLrf, ThreadsAndErrors) {
    const pk::PointCloud c = wavy_surface();
    const pk::KdTree tree(c);
    const auto a = pk::compute_shot_lrf(c, tree, {.radius = kRadius, .threads = 1});
    const auto b = pk::compute_shot_lrf(c, tree, {.radius = kRadius, .threads = 2});
    const auto fa = a.flattened();
    const auto fb = b.flattened();
    EXPECT_TRUE(same_bits(fa, fb));
    EXPECT_THROW((void)pk::compute_shot_lrf(c, tree, {.radius = 0.0f}), pk::InvalidArgument);
    const int bad[] = {static_cast<int>(c.size())};
    EXPECT_THROW((void)pk::compute_shot_lrf(c, tree, {}, bad), pk::InvalidArgument);
    const pk::PointCloud other = wavy_surface(5);
    EXPECT_THROW((void)pk::compute_shot_lrf(other, tree), pk::InvalidArgument);
    const pk::PointCloud empty;
    const pk::KdTree te(empty);
    EXPECT_TRUE(pk::compute_shot_lrf(empty, te).frames.empty());
}

TEST(Shot, UnitNormFramesAndRigidMotion) {
    const pk::PointCloud c = wavy_surface();
    const pk::KdTree tree(c);
    const auto r = pk::compute_shot(c, tree, {.radius = kRadius});
    EXPECT_EQ(r.descriptors.name, "shot");
    ASSERT_EQ(r.descriptors.dim, pk::kShotSize);
    ASSERT_EQ(r.descriptors.rows(), c.size());
    ASSERT_TRUE(r.descriptors.has_frames());
    EXPECT_EQ(r.invalid, 0u);
    const auto lrf = pk::compute_shot_lrf(c, tree, {.radius = kRadius});
    for (std::size_t i = 0; i < c.size(); ++i) {
        double norm = 0.0;
        for (const float v : r.descriptors.row(i)) {
            norm += static_cast<double>(v) * v;
            ASSERT_GE(v, -1e-6f);
        }
        ASSERT_NEAR(norm, 1.0, 1e-5) << i;
        for (int a = 0; a < 3; ++a)
            for (int b = 0; b < 3; ++b)
                ASSERT_EQ(r.descriptors.frame(i)[static_cast<std::size_t>(3 * a + b)],
                          lrf.frames[i](a, b));
    }
    // The same frames passed in give the same descriptors.
    const auto given = pk::compute_shot(c, tree, {.radius = kRadius}, {}, lrf.frames);
    EXPECT_TRUE(same_bits(given.descriptors.data, r.descriptors.data));

    const pk::PointCloud m = transformed(c, some_motion());
    const pk::KdTree tm(m);
    const auto rm = pk::compute_shot(m, tm, {.radius = kRadius});
    std::size_t close = 0;
    for (std::size_t i = 0; i < c.size(); ++i)
        close += relative_l1(rm.descriptors.row(i), r.descriptors.row(i)) < 1e-3 ? 1 : 0;
    EXPECT_GE(close, c.size() * 99 / 100);
}

TEST(Shot, PlaneVotesOnlyTheEquatorBinsOfCosineOne) {
    // A flat disc with normals +z: the frame's z is +-e_z, so every cosine is +-1 and all the
    // mass lands in cosine slot 10 (cos = 1) or 0 / 9 (cos = -1, wrapped); the rest are zero.
    pk::PointCloud c;
    std::mt19937 rng(3);
    std::uniform_real_distribution<float> u(-0.05f, 0.05f);
    for (int i = 0; i < 400; ++i) {
        c.positions.emplace_back(u(rng), 0.5f * u(rng), 0.0f);
        c.normals.emplace_back(0.0f, 0.0f, 1.0f);
    }
    const pk::KdTree tree(c);
    const int q[] = {0, 1, 2};
    const auto r = pk::compute_shot(c, tree, {.radius = 0.04f}, q);
    for (std::size_t row = 0; row < 3; ++row) {
        const auto d = r.descriptors.row(row);
        const float z = r.descriptors.frame(row)[8];
        ASSERT_NEAR(std::abs(z), 1.0f, 1e-5f);
        for (int v = 0; v < pk::kShotVolumes; ++v)
            for (int b = 0; b <= pk::kShotShapeBins; ++b) {
                const bool expected = z > 0 ? b == 10 : (b == 0 || b == 9);
                if (!expected) {
                    ASSERT_NEAR(d[static_cast<std::size_t>(v * 11 + b)], 0.0f, 1e-5f)
                        << v << " " << b;
                }
            }
    }
}

TEST(Shot, InvalidRowsThreadsAndErrors) {
    pk::PointCloud c = wavy_surface();
    c.positions.emplace_back(5.0f, 5.0f, 5.0f);  // isolated
    c.normals.emplace_back(0.0f, 0.0f, 1.0f);
    c.colors.push_back({1, 2, 3, 255});
    c.positions.emplace_back(std::numeric_limits<float>::quiet_NaN(), 0.0f, 0.0f);
    c.normals.emplace_back(0.0f, 0.0f, 1.0f);
    c.colors.push_back({1, 2, 3, 255});
    c.width = static_cast<uint32_t>(c.positions.size());
    const pk::KdTree tree(c);
    const auto a = pk::compute_shot(c, tree, {.radius = kRadius, .threads = 1});
    const auto b = pk::compute_shot(c, tree, {.radius = kRadius, .threads = 2});
    EXPECT_EQ(a.invalid, 2u);
    EXPECT_FALSE(a.descriptors.is_valid(c.size() - 1));
    EXPECT_FALSE(a.descriptors.is_valid(c.size() - 2));
    EXPECT_TRUE(std::isnan(a.descriptors.frame(c.size() - 2)[0]));
    EXPECT_TRUE(same_bits(a.descriptors.data, b.descriptors.data));
    EXPECT_TRUE(same_bits(a.descriptors.frames, b.descriptors.frames));
    const auto ca = pk::compute_shot_color(c, tree, {.radius = kRadius, .threads = 1});
    const auto cb = pk::compute_shot_color(c, tree, {.radius = kRadius, .threads = 2});
    EXPECT_EQ(ca.invalid, 2u);
    EXPECT_TRUE(same_bits(ca.descriptors.data, cb.descriptors.data));

    // Every neighbour's normal NaN: an all-zero histogram is an invalid row, frame kept.
    pk::PointCloud nan_normals = wavy_surface(8);
    for (auto& nrm : nan_normals.normals) nrm.setConstant(std::numeric_limits<float>::quiet_NaN());
    const pk::KdTree tn(nan_normals);
    const auto rn = pk::compute_shot(nan_normals, tn, {.radius = kRadius});
    EXPECT_EQ(rn.invalid, nan_normals.size());
    EXPECT_TRUE(std::isfinite(rn.descriptors.frame(30)[0]));

    // A smaller LRF radius with too few neighbours: no frame, NaN row.
    const auto tiny = pk::compute_shot(c, tree, {.radius = kRadius, .lrf_radius = 0.001f});
    EXPECT_EQ(tiny.invalid, c.size());

    EXPECT_THROW((void)pk::compute_shot(c, tree, {.radius = -1.0f}), pk::InvalidArgument);
    EXPECT_THROW((void)pk::compute_shot(c, tree, {.radius = 0.1f, .lrf_radius = -1.0f}),
                 pk::InvalidArgument);
    const std::vector<Eigen::Matrix3f> frames(3, Eigen::Matrix3f::Identity());
    EXPECT_THROW((void)pk::compute_shot(c, tree, {}, {}, frames), pk::InvalidArgument);
    pk::PointCloud no_normals = c;
    no_normals.normals.clear();
    EXPECT_THROW((void)pk::compute_shot(no_normals, tree), pk::InvalidArgument);
    pk::PointCloud no_colors = c;
    no_colors.colors.clear();
    EXPECT_THROW((void)pk::compute_shot_color(no_colors, tree), pk::InvalidArgument);
    const pk::PointCloud empty;
    const pk::KdTree te(empty);
    pk::PointCloud empty_n = empty;
    EXPECT_EQ(pk::compute_shot(empty_n, te).descriptors.rows(), 0u);
}

TEST(ShotColor, OneColourPutsEachVolumesWeightInColourSlotZero) {
    // All colours equal: every colour distance is 0, so the colour part of each volume holds, in
    // slot 0, exactly the total spatial weight that volume receives, which is also the sum of its
    // shape slots; and the shape part is SHOT's up to the common normalisation.
    pk::PointCloud c = wavy_surface();
    for (auto& col : c.colors) col = pk::Color{200, 40, 90, 255};
    const pk::KdTree tree(c);
    const auto shape = pk::compute_shot(c, tree, {.radius = kRadius});
    const auto color = pk::compute_shot_color(c, tree, {.radius = kRadius});
    EXPECT_EQ(color.descriptors.name, "shot_color");
    ASSERT_EQ(color.descriptors.dim, pk::kShotColorSize);
    for (std::size_t i = 0; i < c.size(); ++i) {
        const auto d = color.descriptors.row(i);
        double norm = 0.0;
        for (const float v : d) norm += static_cast<double>(v) * v;
        ASSERT_NEAR(norm, 1.0, 1e-5);
        double shape_norm = 0.0;
        for (int k = 0; k < pk::kShotSize; ++k)
            shape_norm += static_cast<double>(d[static_cast<std::size_t>(k)]) *
                          d[static_cast<std::size_t>(k)];
        const double s = std::sqrt(shape_norm);
        for (int k = 0; k < pk::kShotSize; ++k)
            ASSERT_NEAR(d[static_cast<std::size_t>(k)] / s,
                        shape.descriptors.row(i)[static_cast<std::size_t>(k)], 1e-5);
        for (int v = 0; v < pk::kShotVolumes; ++v) {
            double sum = 0.0;
            for (int b = 0; b <= pk::kShotShapeBins; ++b)
                sum += d[static_cast<std::size_t>(v * (pk::kShotShapeBins + 1) + b)];
            const std::size_t base =
                static_cast<std::size_t>(pk::kShotSize + v * (pk::kShotColorBins + 1));
            ASSERT_NEAR(d[base], sum, 1e-5) << i << " " << v;
            for (int b = 1; b <= pk::kShotColorBins; ++b)
                ASSERT_NEAR(d[base + static_cast<std::size_t>(b)], 0.0f, 1e-7f);
        }
    }
}
