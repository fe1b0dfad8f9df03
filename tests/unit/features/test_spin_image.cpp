// SPDX-License-Identifier: BSD-3-Clause
// Spin images: one neighbour's bilinear votes in closed form, unit sum, rigid-motion invariance,
// the support angle, NaN rows, threads and errors.
#include <gtest/gtest.h>

#include <cmath>
#include <cstring>
#include <limits>
#include <random>
#include <vector>

#include <Eigen/Geometry>

#include "pointkit/core/error.hpp"
#include "pointkit/features/spin_image.hpp"
#include "surface_fixtures.hpp"

namespace pk = pointkit;

namespace {

using pk::testing::bit_equal;
using pk::testing::transformed;

/// The test surface of this file (see surface_fixtures.hpp).
pk::PointCloud wavy_surface(int n = 24) { return pk::testing::wavy_surface(n, 0.03f, 11); }

constexpr float kRadius = 0.15f;
constexpr float kNaN = std::numeric_limits<float>::quiet_NaN();

}  // namespace

TEST(SpinImage, OneNeighbourVotesBilinearly) {
    // Query at the origin with normal z; one neighbour at alpha = 2.25 b, beta = -1.5 b (b the
    // bin size R / (8 sqrt 2)): votes (1 - a)(1 - b') etc. with a = 0.25, b' = 0.5 around
    // alpha bin 2, beta bin -2 + 8 = 6; the image sums to 1.
    const double b = kRadius / 8.0 / std::sqrt(2.0);
    pk::PointCloud c;
    c.positions = {Eigen::Vector3f::Zero(), Eigen::Vector3f(static_cast<float>(2.25 * b), 0.0f,
                                                            static_cast<float>(-1.5 * b))};
    c.normals = {Eigen::Vector3f::UnitZ(), Eigen::Vector3f::UnitZ()};
    const std::vector<int> q = {0};
    const auto r = pk::compute_spin_image(c, pk::KdTree(c), {.radius = kRadius}, q);
    ASSERT_EQ(r.invalid, 0u);
    const auto row = r.descriptors.row(0);
    auto at = [&](int a, int bb) { return row[static_cast<std::size_t>(a * 17 + bb)]; };
    EXPECT_NEAR(at(2, 6), 0.75 * 0.5, 1e-5);
    EXPECT_NEAR(at(3, 6), 0.25 * 0.5, 1e-5);
    EXPECT_NEAR(at(2, 7), 0.75 * 0.5, 1e-5);
    EXPECT_NEAR(at(3, 7), 0.25 * 0.5, 1e-5);
    double sum = 0.0;
    for (const float v : row) sum += v;
    EXPECT_NEAR(sum, 1.0, 1e-6);
}

TEST(SpinImage, InvariantUnderRigidMotionAndSumsToOne) {
    const pk::PointCloud c = wavy_surface();
    Eigen::Isometry3f T = Eigen::Isometry3f::Identity();
    T.rotate(Eigen::AngleAxisf(1.1f, Eigen::Vector3f(0.3f, 1, -0.4f).normalized()));
    T.pretranslate(Eigen::Vector3f(-0.5f, 2.0f, 0.7f));
    const pk::PointCloud m = transformed(c, T);
    for (const bool radial : {false, true}) {
        const auto a =
            pk::compute_spin_image(c, pk::KdTree(c), {.radius = kRadius, .radial = radial});
        const auto d =
            pk::compute_spin_image(m, pk::KdTree(m), {.radius = kRadius, .radial = radial});
        ASSERT_EQ(a.invalid, 0u);
        double worst = 0.0;
        for (std::size_t i = 0; i < c.size(); ++i) {
            double sum = 0.0;
            for (std::size_t k = 0; k < pk::kSpinImageSize; ++k) {
                sum += a.descriptors.row(i)[k];
                worst = std::max(worst, std::abs(static_cast<double>(a.descriptors.row(i)[k]) -
                                                 d.descriptors.row(i)[k]));
            }
            EXPECT_NEAR(sum, 1.0, 1e-5);
        }
        // Bilinear votes move continuously with the coordinates: no bin flips.
        EXPECT_LT(worst, 1e-4) << radial;
    }
}

TEST(SpinImage, SupportAngleDropsNeighboursAndAngularHoldsAngles) {
    pk::PointCloud c;
    c.positions = {Eigen::Vector3f::Zero(), Eigen::Vector3f(0.03f, 0.0f, 0.0f),
                   Eigen::Vector3f(0.0f, 0.04f, 0.0f)};
    const float s = std::sin(1.2f), co = std::cos(1.2f);
    c.normals = {Eigen::Vector3f::UnitZ(), Eigen::Vector3f::UnitZ(), Eigen::Vector3f(s, 0, co)};
    const pk::KdTree tree(c);
    const std::vector<int> q = {0};
    const auto all = pk::compute_spin_image(c, tree, {.radius = kRadius}, q);
    const auto cut =
        pk::compute_spin_image(c, tree, {.radius = kRadius, .support_angle_cos = 0.5}, q);
    // cos 1.2 = 0.36 < 0.5: the third point is dropped; the rest is the second point alone.
    pk::PointCloud two = c;
    two.positions.pop_back();
    two.normals.pop_back();
    const auto ref = pk::compute_spin_image(two, pk::KdTree(two), {.radius = kRadius}, q);
    EXPECT_FALSE(bit_equal(all.descriptors, cut.descriptors));
    EXPECT_TRUE(bit_equal(cut.descriptors, ref.descriptors));
    // Angular: a bin reached only by the third point holds its angle 1.2 rad.
    const auto ang = pk::compute_spin_image(c, tree, {.radius = kRadius, .angular = true}, q);
    float largest = 0.0f;
    for (const float v : ang.descriptors.row(0)) largest = std::max(largest, v);
    EXPECT_NEAR(largest, 1.2f, 1e-4f);
}

TEST(SpinImage, InvalidRowsEmptyInputAndOtherWidths) {
    pk::PointCloud c = wavy_surface(8);
    c.positions[2] = Eigen::Vector3f::Constant(kNaN);  // non-finite query
    c.normals[5] = Eigen::Vector3f::Constant(kNaN);    // non-finite axis
    c.positions.emplace_back(10.0f, 10.0f, 10.0f);     // alone: no vote
    c.normals.push_back(Eigen::Vector3f::UnitZ());
    const pk::KdTree tree(c);
    const auto r = pk::compute_spin_image(c, tree, {.radius = kRadius});
    EXPECT_EQ(r.descriptors.name, "spin_image");
    EXPECT_EQ(r.descriptors.dim, 153);
    EXPECT_EQ(r.invalid, 3u);
    EXPECT_FALSE(r.descriptors.is_valid(2));
    EXPECT_FALSE(r.descriptors.is_valid(5));
    EXPECT_FALSE(r.descriptors.is_valid(c.size() - 1));
    // min_neighbors: every row of a 64-point grid has fewer than 1000 neighbours.
    const auto m = pk::compute_spin_image(c, tree, {.radius = kRadius, .min_neighbors = 1000});
    EXPECT_EQ(m.invalid, c.size());
    const auto w = pk::compute_spin_image(c, tree, {.radius = kRadius, .image_width = 5});
    EXPECT_EQ(w.descriptors.name, "histogram");
    EXPECT_EQ(w.descriptors.dim, 6 * 11);
    const pk::PointCloud empty;
    EXPECT_EQ(pk::compute_spin_image(empty, pk::KdTree(empty)).descriptors.rows(), 0u);
}

TEST(SpinImage, SameResultForOneAndTwoThreads) {
    const pk::PointCloud c = wavy_surface(30);
    const pk::KdTree tree(c);
    for (const bool angular : {false, true}) {
        const auto a =
            pk::compute_spin_image(c, tree, {.radius = kRadius, .angular = angular, .threads = 1});
        const auto b =
            pk::compute_spin_image(c, tree, {.radius = kRadius, .angular = angular, .threads = 2});
        EXPECT_TRUE(bit_equal(a.descriptors, b.descriptors));
    }
}

TEST(SpinImage, RejectsBadArguments) {
    const pk::PointCloud c = wavy_surface(5);
    const pk::KdTree tree(c);
    EXPECT_THROW((void)pk::compute_spin_image(c, tree, {.radius = 0.0f}), pk::InvalidArgument);
    EXPECT_THROW((void)pk::compute_spin_image(c, tree, {.image_width = 0}), pk::InvalidArgument);
    EXPECT_THROW((void)pk::compute_spin_image(c, tree, {.support_angle_cos = 1.5}),
                 pk::InvalidArgument);
    EXPECT_THROW((void)pk::compute_spin_image(c, tree, {.min_neighbors = -1}), pk::InvalidArgument);
    pk::PointCloud bare = c;
    bare.normals.clear();
    EXPECT_THROW((void)pk::compute_spin_image(bare, tree), pk::InvalidArgument);
    const std::vector<int> bad = {99};
    EXPECT_THROW((void)pk::compute_spin_image(c, tree, {}, bad), pk::InvalidArgument);
    const std::vector<Eigen::Vector3f> axes(2, Eigen::Vector3f::UnitZ());
    EXPECT_THROW((void)pk::compute_spin_image(c, tree, {}, {}, axes), pk::InvalidArgument);
}
