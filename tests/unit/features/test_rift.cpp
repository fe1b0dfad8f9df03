// SPDX-License-Identifier: BSD-3-Clause
// Intensity gradients and RIFT: a linear intensity ramp on a plane gives the ramp's gradient in
// closed form (projected onto the tangent plane), one neighbour's RIFT votes, unit norm, rigid-
// motion invariance, NaN rows, thread-count independence and errors.
#include <gtest/gtest.h>

#include <cmath>
#include <cstring>
#include <limits>
#include <random>
#include <vector>

#include <Eigen/Geometry>

#include "pointkit/core/error.hpp"
#include "pointkit/features/intensity_gradient.hpp"
#include "pointkit/features/rift.hpp"

namespace pk = pointkit;

namespace {

constexpr float kNaN = std::numeric_limits<float>::quiet_NaN();

/// A jittered grid on the plane z = 0 (normals +z) with intensity I = i0 + gx x + gy y, plus a
/// textured term when `texture`.
pk::PointCloud ramp(float gx, float gy, bool texture = false, int n = 30, float step = 0.01f) {
    std::mt19937 rng(5);
    std::uniform_real_distribution<float> jitter(-0.3f * step, 0.3f * step);
    pk::PointCloud c;
    for (int i = 0; i < n; ++i)
        for (int j = 0; j < n; ++j) {
            const float x = (static_cast<float>(i) - n / 2.0f) * step + jitter(rng);
            const float y = (static_cast<float>(j) - n / 2.0f) * step + jitter(rng);
            c.positions.emplace_back(x, y, 0.0f);
            c.normals.emplace_back(0.0f, 0.0f, 1.0f);
            float v = 100.0f + gx * x + gy * y;
            if (texture) v += 20.0f * std::sin(40.0f * x) * std::cos(30.0f * y);
            c.intensities.push_back(v);
        }
    return c;
}

bool bit_equal(const pk::Descriptors& a, const pk::Descriptors& b) {
    return a.data.size() == b.data.size() &&
           std::memcmp(a.data.data(), b.data.data(), a.data.size() * sizeof(float)) == 0;
}

}  // namespace

TEST(IntensityGradient, RgbToIntensityIsPclsConversion) {
    EXPECT_FLOAT_EQ(pk::intensity_from_rgb({255, 255, 255}), 255.0f);
    EXPECT_EQ(pk::intensity_from_rgb({10, 20, 30}),
              0.299f * 10.0f + 0.587f * 20.0f + 0.114f * 30.0f);
    pk::PointCloud c;
    c.positions = {{0, 0, 0}, {1, 0, 0}};
    c.colors = {{100, 0, 0}, {0, 0, 100}};
    EXPECT_EQ(pk::point_intensities(c), (std::vector<float>{29.9f, 11.4f}));
    c.intensities = {1.0f, 2.0f};  // intensities win over colours
    EXPECT_EQ(pk::point_intensities(c), (std::vector<float>{1.0f, 2.0f}));
    c.colors.clear();
    c.intensities.clear();
    EXPECT_THROW((void)pk::point_intensities(c), pk::InvalidArgument);
}

TEST(IntensityGradient, LinearRampGivesItsGradient) {
    const pk::PointCloud c = ramp(300.0f, -150.0f);
    const pk::KdTree tree(c);
    const auto r = pk::compute_intensity_gradient(c, tree, {.radius = 0.035f});
    ASSERT_EQ(r.gradients.size(), c.size());
    EXPECT_EQ(r.invalid, 0u);
    for (const auto& g : r.gradients) {
        EXPECT_NEAR(g.x(), 300.0f, 0.05f);
        EXPECT_NEAR(g.y(), -150.0f, 0.05f);
        EXPECT_NEAR(g.z(), 0.0f, 1e-3f);
    }
}

TEST(IntensityGradient, GradientIsProjectedOntoTheTangentPlane) {
    // Intensity varies along x on a plane whose normals are tilted: the result is orthogonal to
    // the given normal.
    pk::PointCloud c = ramp(200.0f, 0.0f);
    const Eigen::Vector3f n = Eigen::Vector3f(1.0f, 0.0f, 1.0f).normalized();
    for (auto& v : c.normals) v = n;
    const auto r = pk::compute_intensity_gradient(c, pk::KdTree(c), {.radius = 0.035f});
    for (const auto& g : r.gradients) {
        EXPECT_NEAR(g.dot(n), 0.0f, 1e-2f);
        EXPECT_NEAR(g.x(), 100.0f, 0.1f);  // (I - n n^T) (200, 0, 0)
        EXPECT_NEAR(g.z(), -100.0f, 0.1f);
    }
}

TEST(IntensityGradient, NanRowsAndEmptyCloud) {
    pk::PointCloud c = ramp(10.0f, 10.0f, false, 10, 0.01f);
    c.positions[3] = Eigen::Vector3f::Constant(kNaN);
    c.normals[5] = Eigen::Vector3f::Constant(kNaN);
    c.positions.emplace_back(5.0f, 5.0f, 0.0f);  // isolated: 1 neighbour
    c.normals.emplace_back(0.0f, 0.0f, 1.0f);
    c.intensities.push_back(1.0f);
    const pk::KdTree tree(c);
    const auto r = pk::compute_intensity_gradient(c, tree, {.radius = 0.025f});
    EXPECT_EQ(r.invalid, 3u);
    EXPECT_FALSE(pk::is_finite(r.gradients[3]));
    EXPECT_FALSE(pk::is_finite(r.gradients[5]));
    EXPECT_FALSE(pk::is_finite(r.gradients.back()));
    EXPECT_TRUE(pk::is_finite(r.gradients[4]));
    const std::vector<int> q{4, 5};
    const auto some = pk::compute_intensity_gradient(c, tree, {.radius = 0.025f}, q);
    ASSERT_EQ(some.gradients.size(), 2u);
    EXPECT_EQ(some.gradients[0], r.gradients[4]);
    EXPECT_EQ(some.invalid, 1u);
    const pk::PointCloud empty;
    EXPECT_TRUE(pk::compute_intensity_gradient(empty, pk::KdTree(empty)).gradients.empty());
}

TEST(IntensityGradient, Errors) {
    const pk::PointCloud c = ramp(1.0f, 1.0f, false, 5);
    const pk::KdTree tree(c);
    EXPECT_THROW((void)pk::compute_intensity_gradient(c, tree, {.radius = 0.0f}),
                 pk::InvalidArgument);
    EXPECT_THROW((void)pk::compute_intensity_gradient(c, tree, {.radius = kNaN}),
                 pk::InvalidArgument);
    const std::vector<int> bad{25};
    EXPECT_THROW((void)pk::compute_intensity_gradient(c, tree, {}, bad), pk::InvalidArgument);
    pk::PointCloud no_normals = c;
    no_normals.normals.clear();
    EXPECT_THROW((void)pk::compute_intensity_gradient(no_normals, tree), pk::InvalidArgument);
    pk::PointCloud no_intensity = c;
    no_intensity.intensities.clear();
    EXPECT_THROW((void)pk::compute_intensity_gradient(no_intensity, tree), pk::InvalidArgument);
    const pk::PointCloud other = ramp(1.0f, 1.0f, false, 4);
    EXPECT_THROW((void)pk::compute_intensity_gradient(c, pk::KdTree(other)), pk::InvalidArgument);
}

TEST(Rift, OneNeighbourVotesIntoItsBin) {
    // Query at the origin with no gradient (it votes nothing); one neighbour at R / 2 along x
    // with its gradient along x: d = 2, angle 0, so all weight in distance bin 2, gradient bin 0.
    const float radius = 0.1f;
    pk::PointCloud c;
    c.positions = {{0, 0, 0}, {0.05f, 0, 0}};
    const std::vector<Eigen::Vector3f> g{{0, 0, 0}, {3, 0, 0}};
    const auto r = pk::compute_rift(c, pk::KdTree(c), g, {.radius = radius}, std::vector<int>{0});
    ASSERT_EQ(r.descriptors.rows(), 1u);
    EXPECT_EQ(r.descriptors.name, "rift");
    const auto row = r.descriptors.row(0);
    for (int k = 0; k < pk::kRiftSize; ++k)
        EXPECT_NEAR(row[static_cast<std::size_t>(k)], k == 0 * pk::kRiftDistanceBins + 2 ? 1 : 0,
                    1e-5f)
            << k;
    // Gradient pointing back at the centre: angle pi wraps to the same bin as 0 (cyclic).
    const std::vector<Eigen::Vector3f> back{{0, 0, 0}, {-3, 0, 0}};
    const auto rb =
        pk::compute_rift(c, pk::KdTree(c), back, {.radius = radius}, std::vector<int>{0});
    EXPECT_NEAR(rb.descriptors.row(0)[2], 1.0f, 1e-4f);
    // Orthogonal gradient: angle pi / 2, gradient bin 4.
    const std::vector<Eigen::Vector3f> side{{0, 0, 0}, {0, 2, 0}};
    const auto rs =
        pk::compute_rift(c, pk::KdTree(c), side, {.radius = radius}, std::vector<int>{0});
    EXPECT_NEAR(rs.descriptors.row(0)[4 * pk::kRiftDistanceBins + 2], 1.0f, 1e-4f);
}

TEST(Rift, UnitNormRigidInvarianceAndThreads) {
    const pk::PointCloud c = ramp(100.0f, 50.0f, true);
    const pk::KdTree tree(c);
    const auto g = pk::compute_intensity_gradient(c, tree, {.radius = 0.025f});
    const pk::RiftParams params{.radius = 0.05f};
    const auto one = pk::compute_rift(c, tree, g.gradients, {.radius = 0.05f, .threads = 1});
    const auto two = pk::compute_rift(c, tree, g.gradients, {.radius = 0.05f, .threads = 2});
    EXPECT_TRUE(bit_equal(one.descriptors, two.descriptors));
    const auto g1 = pk::compute_intensity_gradient(c, tree, {.radius = 0.025f, .threads = 1});
    const auto g2 = pk::compute_intensity_gradient(c, tree, {.radius = 0.025f, .threads = 2});
    EXPECT_EQ(g1.gradients, g2.gradients);
    EXPECT_EQ(one.invalid, 0u);
    for (std::size_t i = 0; i < one.descriptors.rows(); ++i) {
        double s = 0;
        for (const float v : one.descriptors.row(i)) s += static_cast<double>(v) * v;
        EXPECT_NEAR(s, 1.0, 1e-5);
    }
    // Rotate and translate cloud, normals (and so gradients): same descriptors.
    const Eigen::Isometry3f T = Eigen::Translation3f(0.3f, -0.2f, 1.0f) *
                                Eigen::AngleAxisf(0.7f, Eigen::Vector3f(1, 2, 3).normalized());
    pk::PointCloud m = c;
    for (std::size_t i = 0; i < c.size(); ++i) {
        m.positions[i] = T * c.positions[i];
        m.normals[i] = T.linear() * c.normals[i];
    }
    const pk::KdTree mtree(m);
    const auto mg = pk::compute_intensity_gradient(m, mtree, {.radius = 0.025f});
    const std::vector<int> q{100, 465, 700};
    const auto a = pk::compute_rift(c, tree, g.gradients, params, q);
    const auto b = pk::compute_rift(m, mtree, mg.gradients, params, q);
    for (std::size_t i = 0; i < q.size(); ++i)
        for (int k = 0; k < pk::kRiftSize; ++k)
            EXPECT_NEAR(a.descriptors.row(i)[static_cast<std::size_t>(k)],
                        b.descriptors.row(i)[static_cast<std::size_t>(k)], 2e-3f);
}

TEST(Rift, NanRowsZeroRowsAndOtherSizes) {
    pk::PointCloud c;
    c.positions = {{0, 0, 0}, {0.01f, 0, 0}, {kNaN, 0, 0}, {1, 1, 1}, {1.01f, 1, 1}};
    std::vector<Eigen::Vector3f> g{
        {1, 0, 0}, {Eigen::Vector3f::Constant(kNaN)}, {0, 0, 0}, {0, 0, 0}, {0, 0, 0}};
    const pk::KdTree tree(c);
    const auto r = pk::compute_rift(c, tree, g, {.radius = 0.05f});
    EXPECT_FALSE(r.descriptors.is_valid(0));  // a neighbour without a gradient
    EXPECT_FALSE(r.descriptors.is_valid(1));
    EXPECT_FALSE(r.descriptors.is_valid(2));  // NaN query
    EXPECT_TRUE(r.descriptors.is_valid(3));   // no texture: zeros, as PCL
    for (const float v : r.descriptors.row(3)) EXPECT_EQ(v, 0.0f);
    EXPECT_EQ(r.invalid, 3u);
    const auto h =
        pk::compute_rift(c, tree, g, {.radius = 0.05f, .distance_bins = 3, .gradient_bins = 5});
    EXPECT_EQ(h.descriptors.name, "histogram");
    EXPECT_EQ(h.descriptors.dim, 15);
    const pk::PointCloud empty;
    EXPECT_EQ(pk::compute_rift(empty, pk::KdTree(empty), {}).descriptors.rows(), 0u);
}

TEST(Rift, Errors) {
    pk::PointCloud c;
    c.positions = {{0, 0, 0}, {0.01f, 0, 0}};
    const std::vector<Eigen::Vector3f> g(2, Eigen::Vector3f::UnitX());
    const pk::KdTree tree(c);
    EXPECT_THROW((void)pk::compute_rift(c, tree, g, {.radius = -1.0f}), pk::InvalidArgument);
    EXPECT_THROW((void)pk::compute_rift(c, tree, g, {.distance_bins = 0}), pk::InvalidArgument);
    EXPECT_THROW((void)pk::compute_rift(c, tree, g, {.gradient_bins = 0}), pk::InvalidArgument);
    EXPECT_THROW((void)pk::compute_rift(c, tree, std::span(g).first(1)), pk::InvalidArgument);
    EXPECT_THROW((void)pk::compute_rift(c, tree, g, {}, std::vector<int>{2}), pk::InvalidArgument);
}
