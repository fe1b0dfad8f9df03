// SPDX-License-Identifier: BSD-3-Clause
// 3DSC and USC: one neighbour in a closed-form bin, rigid-motion invariance (with moved x axes; and
// the azimuth-summed histogram with PCL's random ones), PCL's draws, NaN rows, threads and errors.
#include <gtest/gtest.h>

#include <cmath>
#include <cstring>
#include <limits>
#include <numbers>
#include <random>
#include <vector>

#include <Eigen/Geometry>

#include "pointkit/core/error.hpp"
#include "pointkit/features/shape_context.hpp"
#include "surface_fixtures.hpp"

namespace pk = pointkit;

namespace {

using pk::testing::bit_equal;
using pk::testing::relative_l1;
using pk::testing::some_motion;
using pk::testing::transformed;

/// The test surface of this file (see surface_fixtures.hpp).
pk::PointCloud wavy_surface(int n = 24) { return pk::testing::wavy_surface(n, 0.03f, 7); }

constexpr float kRadius = 0.15f;
constexpr float kNaN = std::numeric_limits<float>::quiet_NaN();

/// x axis of each point: a fixed direction projected on its tangent plane.
std::vector<Eigen::Vector3f> tangent_axes(const pk::PointCloud& c, const Eigen::Vector3f& dir) {
    std::vector<Eigen::Vector3f> out;
    for (const auto& n : c.normals) out.push_back((dir - dir.dot(n) * n).normalized());
    return out;
}

}  // namespace

TEST(ShapeContext3d, OneNeighbourFallsIntoItsClosedFormBin) {
    // Query at the origin (normal z, x axis x); one neighbour at distance d, azimuth 100 deg,
    // polar angle 70 deg: bin (l = 3, k = 4, j = shell of d), weight 1 / (1 * V^(1/3)).
    const double d = 0.07, az = 100.0, pol = 70.0;
    const double a = az * std::numbers::pi / 180, t = pol * std::numbers::pi / 180;
    pk::PointCloud c;
    c.positions = {Eigen::Vector3f::Zero(),
                   Eigen::Vector3f(static_cast<float>(d * std::sin(t) * std::cos(a)),
                                   static_cast<float>(d * std::sin(t) * std::sin(a)),
                                   static_cast<float>(d * std::cos(t)))};
    c.normals = {Eigen::Vector3f::UnitZ(), Eigen::Vector3f::UnitZ()};
    const pk::KdTree tree(c);
    const std::vector<int> q = {0};
    const std::vector<Eigen::Vector3f> x = {Eigen::Vector3f::UnitX()};
    const auto r = pk::compute_3dsc(c, tree, {.radius = kRadius}, q, x);
    ASSERT_EQ(r.invalid, 0u);
    const double rmin = kRadius / 10.0, rmax = kRadius;
    auto shell = [&](int j) { return std::exp(std::log(rmin) + j / 15.0 * std::log(rmax / rmin)); };
    int j = 0;
    while (shell(j + 1) < d) ++j;
    const int l = static_cast<int>(az / 30.0), k = static_cast<int>(pol / (180.0 / 11));
    const double deg = std::numbers::pi / 180;
    const double v = (30 * deg) *
                     (std::cos(k * 180.0 / 11 * deg) - std::cos((k + 1) * 180.0 / 11 * deg)) *
                     (std::pow(shell(j + 1), 3) - std::pow(shell(j), 3)) / 3;
    const auto row = r.descriptors.row(0);
    const std::size_t bin = static_cast<std::size_t>(l * 165 + k * 15 + j);
    EXPECT_NEAR(row[bin], 1.0 / std::cbrt(v), 1e-4 / std::cbrt(v));
    double rest = 0.0;
    for (std::size_t b = 0; b < row.size(); ++b) rest += b == bin ? 0.0 : row[b];
    EXPECT_EQ(rest, 0.0);
}

TEST(ShapeContext3d, DensityDividesTheWeight) {
    // Two coincident neighbours: each has density 2 and votes 1/2 into the same bin, so the bin
    // holds what one neighbour alone would (the point density weight of Frome et al.).
    pk::PointCloud one;
    one.positions = {Eigen::Vector3f::Zero(), Eigen::Vector3f(0.05f, 0.02f, 0.01f)};
    one.normals = {Eigen::Vector3f::UnitZ(), Eigen::Vector3f::UnitZ()};
    pk::PointCloud two = one;
    two.positions.push_back(one.positions[1]);
    two.normals.push_back(Eigen::Vector3f::UnitZ());
    const std::vector<int> q = {0};
    const std::vector<Eigen::Vector3f> x = {Eigen::Vector3f::UnitX()};
    const auto a = pk::compute_3dsc(one, pk::KdTree(one), {.radius = kRadius}, q, x);
    const auto b = pk::compute_3dsc(two, pk::KdTree(two), {.radius = kRadius}, q, x);
    EXPECT_LT(relative_l1(b.descriptors.row(0), a.descriptors.row(0)), 1e-6);
}

TEST(ShapeContext3d, InvariantUnderRigidMotionWithMovedAxes) {
    const pk::PointCloud c = wavy_surface();
    const Eigen::Isometry3f T = some_motion();
    const pk::PointCloud m = transformed(c, T);
    const auto xa = tangent_axes(c, Eigen::Vector3f::UnitX());
    std::vector<Eigen::Vector3f> xb;
    for (const auto& v : xa) xb.push_back(T.linear() * v);
    const auto a = pk::compute_3dsc(c, pk::KdTree(c), {.radius = kRadius}, {}, xa);
    const auto b = pk::compute_3dsc(m, pk::KdTree(m), {.radius = kRadius}, {}, xb);
    ASSERT_EQ(a.invalid, 0u);
    ASSERT_EQ(b.invalid, 0u);
    // Rounding may move a neighbour that sits on a bin edge; nearly every row is unchanged.
    std::size_t close = 0;
    for (std::size_t i = 0; i < c.size(); ++i)
        close += relative_l1(b.descriptors.row(i), a.descriptors.row(i)) < 1e-4 ? 1 : 0;
    EXPECT_GE(static_cast<double>(close), 0.97 * static_cast<double>(c.size()));
}

TEST(ShapeContext3d, AzimuthSumIsInvariantWithRandomAxes) {
    // PCL's random x axes are not repeatable, but the histogram summed over the 12 azimuth bins
    // does not depend on x, so it is invariant under rigid motion.
    const pk::PointCloud c = wavy_surface();
    const pk::PointCloud m = transformed(c, some_motion());
    const auto a = pk::compute_3dsc(c, pk::KdTree(c), {.radius = kRadius});
    const auto b = pk::compute_3dsc(m, pk::KdTree(m), {.radius = kRadius, .seed = 99});
    std::size_t close = 0;
    for (std::size_t i = 0; i < c.size(); ++i) {
        std::vector<float> sa(165, 0.0f), sb(165, 0.0f);
        for (int l = 0; l < 12; ++l)
            for (std::size_t kj = 0; kj < 165; ++kj) {
                sa[kj] += a.descriptors.row(i)[static_cast<std::size_t>(l) * 165 + kj];
                sb[kj] += b.descriptors.row(i)[static_cast<std::size_t>(l) * 165 + kj];
            }
        close += relative_l1(sb, sa) < 1e-4 ? 1 : 0;
    }
    EXPECT_GE(static_cast<double>(close), 0.97 * static_cast<double>(c.size()));
    // The full rows do depend on the draws.
    EXPECT_FALSE(bit_equal(a.descriptors, b.descriptors));
}

TEST(ShapeContext3d, DrawsAreThoseOfTheStandardDistribution) {
    // PCL calls std::uniform_real_distribution<float>(0, 1) on std::mt19937(12345), three draws
    // per valid query in order; the default axes are those.
    pk::PointCloud c = wavy_surface(12);
    c.positions[5] = Eigen::Vector3f::Constant(kNaN);  // invalid: draws nothing
    const pk::KdTree tree(c);
    std::mt19937 rng(pk::k3dscPclSeed);
    std::uniform_real_distribution<float> u(0.0f, 1.0f);
    std::vector<Eigen::Vector3f> axes;
    for (std::size_t i = 0; i < c.size(); ++i) {
        if (i == 5) {
            axes.push_back(Eigen::Vector3f::UnitX());
            continue;
        }
        Eigen::Vector3f x;
        x[0] = u(rng);
        x[1] = u(rng);
        x[2] = u(rng);
        const Eigen::Vector3f& n = c.normals[i];
        x[2] = -(n[0] * x[0] + n[1] * x[1]) / n[2];
        axes.push_back(x.normalized());
    }
    const auto got = pk::compute_3dsc(c, tree, {.radius = kRadius});
    const auto fed = pk::compute_3dsc(c, tree, {.radius = kRadius}, {}, axes);
    EXPECT_TRUE(bit_equal(got.descriptors, fed.descriptors));
    EXPECT_EQ(got.invalid, 1u);
}

TEST(ShapeContext3d, InvalidRowsAndEmptyInput) {
    pk::PointCloud c = wavy_surface(10);
    c.positions[3] = Eigen::Vector3f::Constant(kNaN);  // non-finite query
    c.normals[7] = Eigen::Vector3f::Constant(kNaN);    // non-finite normal at the nearest point
    c.positions.emplace_back(10.0f, 10.0f, 10.0f);     // isolated: only itself, a zero row
    c.normals.push_back(Eigen::Vector3f::UnitZ());
    const pk::KdTree tree(c);
    const auto r = pk::compute_3dsc(c, tree, {.radius = kRadius});
    EXPECT_EQ(r.descriptors.name, "3dsc");
    EXPECT_EQ(r.descriptors.dim, pk::k3dscSize);
    EXPECT_EQ(r.invalid, 2u);
    EXPECT_FALSE(r.descriptors.is_valid(3));
    EXPECT_FALSE(r.descriptors.is_valid(7));
    const auto last = r.descriptors.row(c.size() - 1);
    ASSERT_TRUE(r.descriptors.is_valid(c.size() - 1));
    for (const float v : last) EXPECT_EQ(v, 0.0f);
    // Key points: only the asked rows, in order.
    const std::vector<int> q = {7, 0};
    const auto k = pk::compute_3dsc(c, tree, {.radius = kRadius}, q);
    EXPECT_EQ(k.descriptors.rows(), 2u);
    EXPECT_EQ(k.invalid, 1u);
    const pk::PointCloud empty;
    const auto e = pk::compute_3dsc(empty, pk::KdTree(empty), {.radius = kRadius});
    EXPECT_EQ(e.descriptors.rows(), 0u);
    EXPECT_EQ(e.invalid, 0u);
}

TEST(ShapeContext3d, SameResultForOneAndTwoThreads) {
    const pk::PointCloud c = wavy_surface(30);
    const pk::KdTree tree(c);
    const auto a = pk::compute_3dsc(c, tree, {.radius = kRadius, .threads = 1});
    const auto b = pk::compute_3dsc(c, tree, {.radius = kRadius, .threads = 2});
    EXPECT_TRUE(bit_equal(a.descriptors, b.descriptors));
}

TEST(ShapeContext3d, RejectsBadArguments) {
    const pk::PointCloud c = wavy_surface(5);
    const pk::KdTree tree(c);
    EXPECT_THROW((void)pk::compute_3dsc(c, tree, {.radius = 0.0f}), pk::InvalidArgument);
    EXPECT_THROW((void)pk::compute_3dsc(c, tree, {.radius = kNaN}), pk::InvalidArgument);
    EXPECT_THROW((void)pk::compute_3dsc(c, tree, {.radius = 0.1f, .min_radius = 0.2f}),
                 pk::InvalidArgument);
    EXPECT_THROW((void)pk::compute_3dsc(c, tree, {.radius = 0.1f, .point_density_radius = -1}),
                 pk::InvalidArgument);
    pk::PointCloud bare = c;
    bare.normals.clear();
    EXPECT_THROW((void)pk::compute_3dsc(bare, tree), pk::InvalidArgument);
    const pk::PointCloud other = wavy_surface(4);
    EXPECT_THROW((void)pk::compute_3dsc(c, pk::KdTree(other)), pk::InvalidArgument);
    const std::vector<int> bad = {1000};
    EXPECT_THROW((void)pk::compute_3dsc(c, tree, {}, bad), pk::InvalidArgument);
    const std::vector<Eigen::Vector3f> axes(3, Eigen::Vector3f::UnitX());
    EXPECT_THROW((void)pk::compute_3dsc(c, tree, {}, {}, axes), pk::InvalidArgument);
}

// ---- USC ----------------------------------------------------------------------------------------

TEST(UniqueShapeContext, OneNeighbourFallsIntoItsClosedFormBin) {
    // Identity frame given; neighbour at azimuth 200 deg, polar angle 120 deg, distance 0.05
    // (beyond the density radius R / 5 from the query, so its density is 1).
    const double d = 0.05, az = 200.0, pol = 120.0;
    const double a = az * std::numbers::pi / 180, t = pol * std::numbers::pi / 180;
    pk::PointCloud c;
    c.positions = {Eigen::Vector3f::Zero(),
                   Eigen::Vector3f(static_cast<float>(d * std::sin(t) * std::cos(a)),
                                   static_cast<float>(d * std::sin(t) * std::sin(a)),
                                   static_cast<float>(d * std::cos(t)))};
    const pk::KdTree tree(c);
    const std::vector<int> q = {0};
    const std::vector<Eigen::Matrix3f> frame = {Eigen::Matrix3f::Identity()};
    const auto r = pk::compute_usc(c, tree, {.radius = kRadius}, q, frame);
    ASSERT_EQ(r.invalid, 0u);
    const double rmin = kRadius / 10.0, rmax = kRadius;
    auto shell = [&](int j) { return std::exp(std::log(rmin) + j / 10.0 * std::log(rmax / rmin)); };
    int j = 0;
    while (shell(j + 1) < d) ++j;
    const double deg = std::numbers::pi / 180, ea = 180.0 / 14, aa = 360.0 / 14;
    const int l = static_cast<int>(az / aa), k = static_cast<int>(pol / ea);
    const double v = (aa * deg) * (std::cos(k * ea * deg) - std::cos((k + 1) * ea * deg)) *
                     (std::pow(shell(j + 1), 3) - std::pow(shell(j), 3)) / 3;
    const auto row = r.descriptors.row(0);
    const auto bin = static_cast<std::size_t>(l * 140 + k * 10 + j);
    EXPECT_NEAR(row[bin], 1.0 / std::cbrt(v), 1e-4 / std::cbrt(v));
    double rest = 0.0;
    for (std::size_t b = 0; b < row.size(); ++b) rest += b == bin ? 0.0 : row[b];
    EXPECT_EQ(rest, 0.0);
}

TEST(UniqueShapeContext, InvariantUnderRigidMotion) {
    const pk::PointCloud c = wavy_surface();
    const pk::PointCloud m = transformed(c, some_motion());
    const auto a = pk::compute_usc(c, pk::KdTree(c), {.radius = kRadius});
    const auto b = pk::compute_usc(m, pk::KdTree(m), {.radius = kRadius});
    ASSERT_EQ(a.invalid, 0u);
    ASSERT_EQ(b.invalid, 0u);
    std::size_t close = 0;
    for (std::size_t i = 0; i < c.size(); ++i)
        close += relative_l1(b.descriptors.row(i), a.descriptors.row(i)) < 1e-4 ? 1 : 0;
    EXPECT_GE(static_cast<double>(close), 0.95 * static_cast<double>(c.size()));
}

TEST(UniqueShapeContext, FramesAreReturnedAndCanBeGiven) {
    const pk::PointCloud c = wavy_surface(16);
    const pk::KdTree tree(c);
    const auto a = pk::compute_usc(c, tree, {.radius = kRadius});
    ASSERT_TRUE(a.descriptors.has_frames());
    std::vector<Eigen::Matrix3f> frames;
    for (std::size_t i = 0; i < c.size(); ++i) {
        Eigen::Matrix3f f;
        for (int k = 0; k < 9; ++k) f(k / 3, k % 3) = a.descriptors.frame(i)[k];
        EXPECT_NEAR((f * f.transpose() - Eigen::Matrix3f::Identity()).norm(), 0.0f, 1e-5f);
        frames.push_back(f);
    }
    const auto b = pk::compute_usc(c, tree, {.radius = kRadius}, {}, frames);
    EXPECT_TRUE(bit_equal(a.descriptors, b.descriptors));
    // A separate LRF radius changes the frames, hence the rows.
    const auto d = pk::compute_usc(c, tree, {.radius = kRadius, .lrf_radius = 0.06f});
    EXPECT_FALSE(bit_equal(a.descriptors, d.descriptors));
}

TEST(UniqueShapeContext, InvalidRowsAndEmptyInput) {
    pk::PointCloud c = wavy_surface(10);
    c.positions[3] = Eigen::Vector3f::Constant(kNaN);  // non-finite query
    c.positions.emplace_back(10.0f, 10.0f, 10.0f);     // isolated: no frame
    c.normals.clear();                                 // USC needs no normals
    const pk::KdTree tree(c);
    const auto r = pk::compute_usc(c, tree, {.radius = kRadius});
    EXPECT_EQ(r.descriptors.name, "usc");
    EXPECT_EQ(r.descriptors.dim, pk::kUscSize);
    EXPECT_EQ(r.invalid, 2u);
    EXPECT_FALSE(r.descriptors.is_valid(3));
    EXPECT_FALSE(r.descriptors.is_valid(c.size() - 1));
    EXPECT_TRUE(std::isnan(r.descriptors.frame(3)[0]));
    const pk::PointCloud empty;
    const auto e = pk::compute_usc(empty, pk::KdTree(empty), {.radius = kRadius});
    EXPECT_EQ(e.descriptors.rows(), 0u);
}

TEST(UniqueShapeContext, SameResultForOneAndTwoThreads) {
    const pk::PointCloud c = wavy_surface(30);
    const pk::KdTree tree(c);
    const auto a = pk::compute_usc(c, tree, {.radius = kRadius, .threads = 1});
    const auto b = pk::compute_usc(c, tree, {.radius = kRadius, .threads = 2});
    EXPECT_TRUE(bit_equal(a.descriptors, b.descriptors));
    EXPECT_EQ(a.descriptors.frames, b.descriptors.frames);
}

TEST(UniqueShapeContext, RejectsBadArguments) {
    const pk::PointCloud c = wavy_surface(5);
    const pk::KdTree tree(c);
    EXPECT_THROW((void)pk::compute_usc(c, tree, {.radius = -1.0f}), pk::InvalidArgument);
    EXPECT_THROW((void)pk::compute_usc(c, tree, {.radius = 0.1f, .min_radius = 0.1f}),
                 pk::InvalidArgument);
    EXPECT_THROW((void)pk::compute_usc(c, tree, {.radius = 0.1f, .lrf_radius = kNaN}),
                 pk::InvalidArgument);
    const std::vector<int> bad = {-1};
    EXPECT_THROW((void)pk::compute_usc(c, tree, {}, bad), pk::InvalidArgument);
    const std::vector<Eigen::Matrix3f> frames(2, Eigen::Matrix3f::Identity());
    EXPECT_THROW((void)pk::compute_usc(c, tree, {}, {}, frames), pk::InvalidArgument);
}
