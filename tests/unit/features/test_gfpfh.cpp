// SPDX-License-Identifier: BSD-3-Clause
#include <gtest/gtest.h>

#include <cmath>
#include <limits>
#include <random>
#include <vector>

#include "pointkit/core/error.hpp"
#include "pointkit/features/gfpfh.hpp"
#include "pointkit/features/normals.hpp"

namespace pk = pointkit;

namespace {

// Seven leaves in a row along x (leaf 1 cm), one label: the line between leaves i < j crosses
// j - i + 1 leaves, so its only transition bin {1, 1} counts d = j - i. The mean of the 21
// lines is 8/3 in that bin, the similarity min(d, 8/3) / 153 is smallest for d = 1 (6 lines),
// in bin floor(16 (2 - 1) / (8/3 - 1)) = 9 for d = 2 (5 lines) and largest for d >= 3 (10).
TEST(Gfpfh, LineOfLeavesHasTheClosedFormHistogram) {
    pk::PointCloud c;
    c.positions.emplace_back(0.0f, 0.0013f, 0.0013f);
    for (int k = 0; k < 7; ++k)
        for (int r = 0; r < 3; ++r)
            c.positions.emplace_back(0.0045f + 0.01f * k + 0.001f * r, 0.0013f, 0.0013f);
    const std::vector<uint32_t> labels(c.size(), 1);
    const auto g = pk::compute_gfpfh(c, labels);
    ASSERT_EQ(g.descriptors.rows(), 1u);
    EXPECT_EQ(g.descriptors.name, "gfpfh");
    EXPECT_EQ(g.invalid, 0u);
    std::vector<float> expected(pk::kGfpfhSize, 0.0f);
    expected[0] = 6.0f;
    expected[9] = 5.0f;
    expected[15] = 10.0f;
    const auto row = g.descriptors.row(0);
    for (int b = 0; b < pk::kGfpfhSize; ++b) EXPECT_EQ(row[b], expected[b]) << "bin " << b;
}

pk::PointCloud ellipsoid(int n, unsigned seed) {
    std::mt19937 rng(seed);
    std::normal_distribution<float> g(0.0f, 1.0f);
    pk::PointCloud c;
    for (int i = 0; i < n; ++i) {
        Eigen::Vector3f d(g(rng), g(rng), g(rng));
        d.normalize();
        c.positions.emplace_back(0.1f * d.x(), 0.06f * d.y(), 0.04f * d.z());
    }
    c.width = static_cast<uint32_t>(c.size());
    return c;
}

TEST(Gfpfh, CountsEveryPairOfOccupiedLeavesAndIgnoresThreadCountAndNaN) {
    pk::PointCloud c = ellipsoid(4000, 3);
    std::mt19937 rng(5);
    std::vector<uint32_t> labels(c.size());
    for (auto& l : labels) l = 1 + rng() % 16;
    const auto one = pk::compute_gfpfh(c, labels, {.threads = 1});
    const auto two = pk::compute_gfpfh(c, labels, {.threads = 2});
    ASSERT_EQ(one.descriptors.data, two.descriptors.data);
    double total = 0.0;
    for (const float v : one.descriptors.row(0)) total += v;
    // n occupied leaves give n (n - 1) / 2 lines: solve for n and check it is an integer > 100.
    const double n = 0.5 + std::sqrt(0.25 + 2.0 * total);
    EXPECT_NEAR(n, std::round(n), 1e-9);
    EXPECT_GT(n, 100.0);
    // A NaN point changes nothing (it is left out, as PCL's octree does).
    c.positions.emplace_back(std::numeric_limits<float>::quiet_NaN(), 0.0f, 0.0f);
    labels.push_back(3);
    const auto with_nan = pk::compute_gfpfh(c, labels, {.threads = 2});
    EXPECT_EQ(with_nan.descriptors.data, one.descriptors.data);
    // Different labels give a different descriptor.
    std::vector<uint32_t> same(c.size(), 2);
    EXPECT_NE(pk::compute_gfpfh(c, same).descriptors.data, with_nan.descriptors.data);
}

TEST(Gfpfh, FewerThanTwoLeavesGiveANanRowAndBadInputThrows) {
    pk::PointCloud c;
    const auto empty = pk::compute_gfpfh(c, {});
    EXPECT_EQ(empty.invalid, 1u);
    EXPECT_TRUE(std::isnan(empty.descriptors.row(0)[0]));
    c.positions.emplace_back(0.0f, 0.0f, 0.0f);
    c.positions.emplace_back(0.001f, 0.0f, 0.0f);  // same leaf
    const std::vector<uint32_t> two(2, 1);
    EXPECT_EQ(pk::compute_gfpfh(c, two).invalid, 1u);
    c.positions.emplace_back(0.05f, 0.0f, 0.0f);
    const std::vector<uint32_t> three(3, 1);
    const auto one_line = pk::compute_gfpfh(c, three);
    EXPECT_EQ(one_line.invalid, 0u);
    EXPECT_EQ(one_line.descriptors.row(0)[pk::kGfpfhSize - 1], 1.0f);    // one line, range 0
    EXPECT_THROW((void)pk::compute_gfpfh(c, two), pk::InvalidArgument);  // size mismatch
    const std::vector<uint32_t> big = {1, 1, 17};
    EXPECT_THROW((void)pk::compute_gfpfh(c, big), pk::InvalidArgument);
    EXPECT_THROW((void)pk::compute_gfpfh(c, three, {.leaf_size = 0.0}), pk::InvalidArgument);
    EXPECT_THROW((void)pk::compute_gfpfh(c, three, {.classes = 0}), pk::InvalidArgument);
}

TEST(Gfpfh, RsdLabelsClassifyAPlaneAsPlane) {
    pk::PointCloud c;
    for (int i = 0; i < 40; ++i)
        for (int j = 0; j < 40; ++j) c.positions.emplace_back(0.002f * i, 0.002f * j, 0.0f);
    c.normals.assign(c.size(), Eigen::Vector3f::UnitZ());
    const pk::KdTree tree(c);
    const auto labels = pk::rsd_surface_labels(c, tree, 0.01f);
    ASSERT_EQ(labels.size(), c.size());
    for (const auto l : labels) ASSERT_EQ(l, static_cast<uint32_t>(pk::RsdSurfaceType::kPlane) + 1);
}

}  // namespace
