// SPDX-License-Identifier: BSD-3-Clause
// RoPS on a triangulated height field: unit L1 norm, rigid-motion invariance (the descriptor lives
// in its own frame), NaN for unsupported vertices, thread-count independence, parameter checks.
#include <gtest/gtest.h>

#include <cmath>
#include <vector>

#include <Eigen/Geometry>

#include "pointkit/core/error.hpp"
#include "pointkit/features/rops.hpp"

namespace pk = pointkit;

namespace {

/// z = 0.02 sin(7x) cos(5y) + 0.01 x y on [-0.1, 0.1]^2, n x n vertices, two triangles per cell.
pk::Mesh height_field(int n) {
    pk::Mesh m;
    for (int j = 0; j < n; ++j)
        for (int i = 0; i < n; ++i) {
            const float x = -0.1f + 0.2f * static_cast<float>(i) / static_cast<float>(n - 1);
            const float y = -0.1f + 0.2f * static_cast<float>(j) / static_cast<float>(n - 1);
            m.vertices.emplace_back(
                x, y, 0.02f * std::sin(7.0f * x / 0.1f) * std::cos(5.0f * y / 0.1f) + x * y);
        }
    for (int j = 0; j + 1 < n; ++j)
        for (int i = 0; i + 1 < n; ++i) {
            const int a = j * n + i;
            m.triangles.emplace_back(a, a + 1, a + n + 1);
            m.triangles.emplace_back(a, a + n + 1, a + n);
        }
    return m;
}

std::vector<int> interior_queries(int n) {
    std::vector<int> q;
    for (int j = n / 4; j < 3 * n / 4; j += 3)
        for (int i = n / 4; i < 3 * n / 4; i += 3) q.push_back(j * n + i);
    return q;
}

}  // namespace

TEST(Rops, RowsHaveUnitL1NormAndPclSize) {
    const pk::Mesh mesh = height_field(60);
    const pk::KdTree tree(mesh.vertices);
    const auto q = interior_queries(60);
    const auto r = pk::compute_rops(mesh, tree, {.support_radius = 0.03f}, q);
    ASSERT_EQ(r.descriptors.dim, 135);
    ASSERT_EQ(r.descriptors.rows(), q.size());
    EXPECT_EQ(r.invalid, 0u);
    for (std::size_t i = 0; i < q.size(); ++i) {
        double l1 = 0.0;
        for (const float v : r.descriptors.row(i)) l1 += std::abs(v);
        EXPECT_NEAR(l1, 1.0, 1e-5) << "row " << i;
    }
}

TEST(Rops, NamedForPclLayout) {
    const pk::Mesh mesh = height_field(30);
    const pk::KdTree tree(mesh.vertices);
    const std::vector<int> q{15 * 30 + 15};
    // 3 rotations: `rops`, PCL's Histogram<135>; other counts: Histogram<N>, named `histogram`.
    EXPECT_EQ(pk::compute_rops(mesh, tree, {.support_radius = 0.03f}, q).descriptors.name, "rops");
    const auto two = pk::compute_rops(mesh, tree, {.support_radius = 0.03f, .rotations = 2}, q);
    EXPECT_EQ(two.descriptors.name, "histogram");
    EXPECT_EQ(two.descriptors.dim, pk::rops_size(2));
}

TEST(Rops, InvariantToRigidMotion) {
    const pk::Mesh mesh = height_field(60);
    pk::Mesh moved = mesh;
    Eigen::Isometry3f t = Eigen::Isometry3f::Identity();
    t.linear() =
        (Eigen::AngleAxisf(0.7f, Eigen::Vector3f(1, 2, 3).normalized())).toRotationMatrix();
    t.translation() = Eigen::Vector3f(0.3f, -0.2f, 1.1f);
    for (auto& v : moved.vertices) v = t * v;
    const pk::KdTree tree(mesh.vertices);
    const pk::KdTree moved_tree(moved.vertices);
    const auto q = interior_queries(60);
    const auto a = pk::compute_rops(mesh, tree, {.support_radius = 0.03f}, q);
    const auto b = pk::compute_rops(moved, moved_tree, {.support_radius = 0.03f}, q);
    int close = 0;
    for (std::size_t i = 0; i < q.size(); ++i) {
        double l1 = 0.0;
        for (int k = 0; k < 135; ++k)
            l1 += std::abs(a.descriptors.row(i)[static_cast<std::size_t>(k)] -
                           b.descriptors.row(i)[static_cast<std::size_t>(k)]);
        close += l1 < 1e-3 ? 1 : 0;
    }
    // A point landing on a bin edge may switch bins after the motion's rounding; nearly none do.
    EXPECT_GE(close, static_cast<int>(q.size()) * 95 / 100) << close << " of " << q.size();
}

TEST(Rops, UnsupportedVertexIsNaNAndCounted) {
    pk::Mesh mesh = height_field(30);
    mesh.vertices.emplace_back(5.0f, 5.0f, 5.0f);  // no triangle
    mesh.vertices.emplace_back(std::nanf(""), 0.0f, 0.0f);
    const pk::KdTree tree(mesh.vertices);
    const int n = static_cast<int>(mesh.vertices.size());
    const std::vector<int> q{n - 2, n - 1, 15 * 30 + 15};
    const auto r = pk::compute_rops(mesh, tree, {.support_radius = 0.03f}, q);
    EXPECT_EQ(r.invalid, 2u);
    EXPECT_FALSE(r.descriptors.is_valid(0));
    EXPECT_FALSE(r.descriptors.is_valid(1));
    EXPECT_TRUE(r.descriptors.is_valid(2));
}

TEST(Rops, SameForOneAndTwoThreads) {
    const pk::Mesh mesh = height_field(50);
    const pk::KdTree tree(mesh.vertices);
    const auto one = pk::compute_rops(mesh, tree, {.support_radius = 0.02f, .threads = 1});
    const auto two = pk::compute_rops(mesh, tree, {.support_radius = 0.02f, .threads = 2});
    ASSERT_EQ(one.descriptors.data.size(), two.descriptors.data.size());
    for (std::size_t i = 0; i < one.descriptors.data.size(); ++i) {
        const float x = one.descriptors.data[i];
        const float y = two.descriptors.data[i];
        ASSERT_TRUE((std::isnan(x) && std::isnan(y)) || x == y) << i;
    }
}

TEST(Rops, RejectsBadInput) {
    pk::Mesh mesh = height_field(10);
    const pk::KdTree tree(mesh.vertices);
    EXPECT_THROW((void)pk::compute_rops(mesh, tree, {.support_radius = 0.0f}), pk::InvalidArgument);
    EXPECT_THROW((void)pk::compute_rops(mesh, tree, {.bins = 0}), pk::InvalidArgument);
    EXPECT_THROW((void)pk::compute_rops(mesh, tree, {.rotations = 0}), pk::InvalidArgument);
    const std::vector<int> bad{1000};
    EXPECT_THROW((void)pk::compute_rops(mesh, tree, {}, bad), pk::InvalidArgument);
    mesh.triangles.emplace_back(0, 1, 100000);
    EXPECT_THROW((void)pk::compute_rops(mesh, tree, {}), pk::InvalidArgument);
    pk::Mesh other = height_field(11);
    EXPECT_THROW((void)pk::compute_rops(other, tree, {}), pk::InvalidArgument);
    const pk::Mesh empty;
    const pk::KdTree empty_tree(empty.vertices);
    EXPECT_EQ(pk::compute_rops(empty, empty_tree, {}).descriptors.rows(), 0u);
}
