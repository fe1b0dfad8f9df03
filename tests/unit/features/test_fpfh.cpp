// SPDX-License-Identifier: BSD-3-Clause
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <cstring>
#include <limits>
#include <numeric>
#include <random>
#include <vector>

#include <Eigen/Geometry>

#include "pointkit/core/error.hpp"
#include "pointkit/features/fpfh.hpp"
#include "pointkit/features/pair_features.hpp"
#include "pointkit/features/pfh.hpp"
#include "surface_fixtures.hpp"

namespace pk = pointkit;

namespace {

using pk::testing::relative_l1;
using pk::testing::transformed;

/// The test surface of this file (see surface_fixtures.hpp).
pk::PointCloud wavy_surface(int n = 40) { return pk::testing::wavy_surface(n, 0.05f, 7); }

constexpr float kRadius = 0.15f;

/// Fraction of rows of `a` and `b` (both valid) within `tolerance` relative L1.
double fraction_close(const pk::Descriptors& a, const pk::Descriptors& b, double tolerance) {
    std::size_t close = 0;
    for (std::size_t i = 0; i < a.rows(); ++i)
        if (relative_l1(a.row(i), b.row(i)) <= tolerance) ++close;
    return static_cast<double>(close) / static_cast<double>(a.rows());
}

TEST(PairFeatures, SymmetricUnderSwapAndUndefinedForCoincidentPoints) {
    const Eigen::Vector3f p1(0, 0, 0), n1 = Eigen::Vector3f(0.1f, 0.2f, 1).normalized();
    const Eigen::Vector3f p2(0.3f, 0.1f, 0.05f), n2 = Eigen::Vector3f(-0.2f, 0.1f, 1).normalized();
    const auto a = pk::compute_pair_features(p1, n1, p2, n2);
    const auto b = pk::compute_pair_features(p2, n2, p1, n1);
    ASSERT_TRUE(a && b);
    EXPECT_NEAR(a->f1, b->f1, 1e-6f);
    EXPECT_NEAR(a->f2, b->f2, 1e-6f);
    EXPECT_NEAR(a->f3, b->f3, 1e-6f);
    EXPECT_FLOAT_EQ(a->f4, (p2 - p1).norm());
    EXPECT_FALSE(pk::compute_pair_features(p1, n1, p1, n2));
    // The line between the points parallel to the source normal: v is undefined.
    EXPECT_FALSE(pk::compute_pair_features(p1, Eigen::Vector3f::UnitZ(), Eigen::Vector3f(0, 0, 1),
                                           Eigen::Vector3f::UnitZ()));
}

TEST(Fpfh, EachSubHistogramSumsTo100) {
    const pk::PointCloud c = wavy_surface();
    const pk::KdTree tree(c);
    const pk::DescriptorResult r = pk::compute_fpfh(c, tree, {.radius = kRadius});
    ASSERT_EQ(r.descriptors.rows(), c.size());
    EXPECT_EQ(r.descriptors.dim, pk::kFpfhSize);
    EXPECT_EQ(r.descriptors.name, "fpfh");
    EXPECT_EQ(r.invalid, 0u);
    for (std::size_t i = 0; i < r.descriptors.rows(); ++i) {
        const auto row = r.descriptors.row(i);
        for (int s = 0; s < 3; ++s) {
            double sum = 0.0;
            for (int b = 0; b < pk::kFpfhBinsPerAngle; ++b)
                sum += row[static_cast<std::size_t>(s * pk::kFpfhBinsPerAngle + b)];
            ASSERT_NEAR(sum, 100.0, 1e-3) << "row " << i << " sub-histogram " << s;
        }
    }
}

TEST(Pfh, RowsSumTo100WhenEveryPairIsDefined) {
    const pk::PointCloud c = wavy_surface(20);
    const pk::KdTree tree(c);
    const pk::DescriptorResult r = pk::compute_pfh(c, tree, {.radius = kRadius});
    ASSERT_EQ(r.descriptors.rows(), c.size());
    EXPECT_EQ(r.descriptors.dim, pk::kPfhSize);
    EXPECT_EQ(r.invalid, 0u);
    for (std::size_t i = 0; i < r.descriptors.rows(); ++i) {
        const auto row = r.descriptors.row(i);
        EXPECT_NEAR(std::accumulate(row.begin(), row.end(), 0.0), 100.0, 1e-2) << i;
    }
}

TEST(Fpfh, InvariantUnderRigidMotion) {
    const pk::PointCloud c = wavy_surface();
    Eigen::Isometry3f T = Eigen::Isometry3f::Identity();
    T.rotate(Eigen::AngleAxisf(0.7f, Eigen::Vector3f(1, 2, 3).normalized()));
    T.pretranslate(Eigen::Vector3f(0.5f, -1.0f, 2.0f));
    const pk::PointCloud moved = transformed(c, T);
    const pk::KdTree tree(c);
    const pk::KdTree moved_tree(moved);
    const auto a = pk::compute_fpfh(c, tree, {.radius = kRadius});
    const auto b = pk::compute_fpfh(moved, moved_tree, {.radius = kRadius});
    // Rounding moves a few pair features across a bin edge (and a few points across the radius).
    EXPECT_GE(fraction_close(b.descriptors, a.descriptors, 1e-3), 0.95);
    EXPECT_GE(fraction_close(b.descriptors, a.descriptors, 5e-2), 1.0);
    const auto pa = pk::compute_pfh(c, tree, {.radius = kRadius});
    const auto pb = pk::compute_pfh(moved, moved_tree, {.radius = kRadius});
    EXPECT_GE(fraction_close(pb.descriptors, pa.descriptors, 1e-3), 0.95);
    EXPECT_GE(fraction_close(pb.descriptors, pa.descriptors, 5e-2), 1.0);
}

TEST(Fpfh, NaNRowsForIsolatedOrNonFinitePoints) {
    pk::PointCloud c = wavy_surface(20);
    c.positions.emplace_back(10.0f, 10.0f, 10.0f);  // isolated
    c.normals.emplace_back(0.0f, 0.0f, 1.0f);
    const float nan = std::numeric_limits<float>::quiet_NaN();
    c.positions.emplace_back(nan, nan, nan);  // non-finite point
    c.normals.emplace_back(0.0f, 0.0f, 1.0f);
    c.normals[5] = Eigen::Vector3f::Constant(nan);  // non-finite normal
    c.width = static_cast<uint32_t>(c.positions.size());
    const pk::KdTree tree(c);
    const std::vector<int> rows = {0, 5, static_cast<int>(c.size()) - 2,
                                   static_cast<int>(c.size()) - 1};
    const auto f = pk::compute_fpfh(c, tree, {.radius = kRadius}, rows);
    const auto p = pk::compute_pfh(c, tree, {.radius = kRadius}, rows);
    for (const auto* r : {&f, &p}) {
        ASSERT_EQ(r->descriptors.rows(), 4u);
        EXPECT_TRUE(r->descriptors.is_valid(0));
        EXPECT_FALSE(r->descriptors.is_valid(1));
        EXPECT_FALSE(r->descriptors.is_valid(2));
        EXPECT_FALSE(r->descriptors.is_valid(3));
        EXPECT_EQ(r->invalid, 3u);
        for (const float v : r->descriptors.row(2)) EXPECT_TRUE(std::isnan(v));
    }
}

TEST(Fpfh, KeyPointsMatchTheFullComputation) {
    const pk::PointCloud c = wavy_surface();
    const pk::KdTree tree(c);
    const auto full = pk::compute_fpfh(c, tree, {.radius = kRadius});
    const std::vector<int> keys = {3, 100, 777, 1599};
    const auto part = pk::compute_fpfh(c, tree, {.radius = kRadius}, keys);
    for (std::size_t k = 0; k < keys.size(); ++k) {
        const auto a = part.descriptors.row(k);
        const auto b = full.descriptors.row(static_cast<std::size_t>(keys[k]));
        EXPECT_TRUE(std::equal(a.begin(), a.end(), b.begin())) << keys[k];
    }
}

TEST(Fpfh, OneAndTwoThreadsAreBitwiseIdentical) {
    const pk::PointCloud c = wavy_surface();
    const pk::KdTree tree(c);
    const auto f1 = pk::compute_fpfh(c, tree, {.radius = kRadius, .threads = 1});
    const auto f2 = pk::compute_fpfh(c, tree, {.radius = kRadius, .threads = 2});
    EXPECT_EQ(std::memcmp(f1.descriptors.data.data(), f2.descriptors.data.data(),
                          f1.descriptors.data.size() * sizeof(float)),
              0);
    const auto p1 = pk::compute_pfh(c, tree, {.radius = kRadius, .threads = 1});
    const auto p2 = pk::compute_pfh(c, tree, {.radius = kRadius, .threads = 2});
    EXPECT_EQ(std::memcmp(p1.descriptors.data.data(), p2.descriptors.data.data(),
                          p1.descriptors.data.size() * sizeof(float)),
              0);
}

TEST(Fpfh, InvalidArguments) {
    const pk::PointCloud c = wavy_surface(10);
    const pk::KdTree tree(c);
    EXPECT_THROW((void)pk::compute_fpfh(c, tree, {.radius = 0.0f}), pk::InvalidArgument);
    EXPECT_THROW((void)pk::compute_fpfh(c, tree, {.radius = -1.0f}), pk::InvalidArgument);
    EXPECT_THROW((void)pk::compute_pfh(c, tree, {.radius = 0.0f}), pk::InvalidArgument);
    EXPECT_THROW(
        (void)pk::compute_fpfh(c, tree, {.radius = std::numeric_limits<float>::infinity()}),
        pk::InvalidArgument);
    pk::PointCloud bare = c;
    bare.normals.clear();
    EXPECT_THROW((void)pk::compute_fpfh(bare, tree), pk::InvalidArgument);
    EXPECT_THROW((void)pk::compute_pfh(bare, tree), pk::InvalidArgument);
    const std::vector<int> bad = {static_cast<int>(c.size())};
    EXPECT_THROW((void)pk::compute_fpfh(c, tree, {}, bad), pk::InvalidArgument);
    const pk::PointCloud other = wavy_surface(11);
    EXPECT_THROW((void)pk::compute_fpfh(other, tree), pk::InvalidArgument);
}

}  // namespace
