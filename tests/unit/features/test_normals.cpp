// SPDX-License-Identifier: BSD-3-Clause
#include <gtest/gtest.h>

#include <cmath>
#include <cstring>
#include <limits>
#include <numbers>
#include <random>
#include <string>
#include <vector>

#include "pointkit/core/error.hpp"
#include "pointkit/features/normals.hpp"

namespace pk = pointkit;

namespace {

constexpr float kNaN = std::numeric_limits<float>::quiet_NaN();

pk::PointCloud make_cloud(std::vector<Eigen::Vector3f> pts) {
    pk::PointCloud c;
    c.positions = std::move(pts);
    c.width = static_cast<uint32_t>(c.positions.size());
    return c;
}

/// A jittered grid on the plane through `origin` spanned by `u`, `v` (unit, orthogonal).
pk::PointCloud plane(const Eigen::Vector3f& origin, const Eigen::Vector3f& u,
                     const Eigen::Vector3f& v, int n, float step, unsigned seed) {
    std::mt19937 rng(seed);
    std::uniform_real_distribution<float> jitter(-0.3f * step, 0.3f * step);
    std::vector<Eigen::Vector3f> pts;
    for (int i = 0; i < n; ++i)
        for (int j = 0; j < n; ++j) {
            const float a = (static_cast<float>(i) - n / 2.0f) * step + jitter(rng);
            const float b = (static_cast<float>(j) - n / 2.0f) * step + jitter(rng);
            pts.push_back(origin + a * u + b * v);
        }
    return make_cloud(std::move(pts));
}

/// Fibonacci points on a sphere of `radius` around `center`: near-uniform by area.
pk::PointCloud sphere(const Eigen::Vector3f& center, float radius, int n) {
    std::vector<Eigen::Vector3f> pts;
    const double golden = std::numbers::pi * (3.0 - std::sqrt(5.0));
    for (int i = 0; i < n; ++i) {
        const double z = 1.0 - 2.0 * (i + 0.5) / n;
        const double r = std::sqrt(1.0 - z * z);
        const double phi = golden * i;
        pts.push_back(center +
                      radius *
                          Eigen::Vector3d(r * std::cos(phi), r * std::sin(phi), z).cast<float>());
    }
    return make_cloud(std::move(pts));
}

/// Angle between two vectors [deg], accurate for tiny angles (atan2 of |a x b| and a . b).
double angle_deg(const Eigen::Vector3f& a, const Eigen::Vector3f& b) {
    const Eigen::Vector3d x = a.cast<double>(), y = b.cast<double>();
    return std::atan2(x.cross(y).norm(), x.dot(y)) * 180.0 / std::numbers::pi;
}

/// Surface variation of the part of a sphere (radius R) within chord distance a of a point,
/// for points uniform by area: the height cos(theta) is uniform on [c, 1] (Archimedes).
double sphere_cap_curvature(double R, double a) {
    const double c = 1.0 - a * a / (2.0 * R * R);
    const double normal_var = (1.0 - c) * (1.0 - c) / 12.0;
    const double tangent_var = (1.0 - (1.0 + c + c * c) / 3.0) / 2.0;
    return normal_var / (normal_var + 2.0 * tangent_var);
}

bool bitwise_equal(const std::vector<Eigen::Vector3f>& a, const std::vector<Eigen::Vector3f>& b) {
    return a.size() == b.size() &&
           std::memcmp(a.data(), b.data(), a.size() * sizeof(Eigen::Vector3f)) == 0;
}

}  // namespace

TEST(Normals, PlaneNormalIsExactAndCurvatureZero) {
    const Eigen::Vector3f u = Eigen::Vector3f(1, 2, 0.5f).normalized();
    const Eigen::Vector3f v = u.cross(Eigen::Vector3f(0, 0, 1)).normalized();
    const Eigen::Vector3f n = u.cross(v).normalized();
    auto cloud = plane(Eigen::Vector3f(0.3f, -0.2f, 2.0f), u, v, 40, 0.01f, 1);
    const pk::KdTree tree(cloud);
    for (const pk::NormalParams& params :
         {pk::NormalParams{.radius = 0.035f}, pk::NormalParams{.k = 12}}) {
        const auto r = pk::compute_normals(cloud, tree, params);
        ASSERT_EQ(r.normals.size(), cloud.size());
        EXPECT_EQ(r.invalid, 0u);
        for (std::size_t i = 0; i < cloud.size(); ++i) {
            EXPECT_LT(std::min(angle_deg(r.normals[i], n), angle_deg(r.normals[i], -n)), 1e-3);
            EXPECT_NEAR(r.normals[i].norm(), 1.0f, 1e-6f);
            EXPECT_LT(r.curvatures[i], 1e-9f);
            // Default viewpoint: the sensor origin (0, 0, 0).
            EXPECT_GE((-cloud.positions[i]).dot(r.normals[i]), 0.0f);
        }
    }
}

TEST(Normals, SphereNormalsAreRadialWithKnownCurvature) {
    const Eigen::Vector3f center(0.1f, 0.2f, -0.3f);
    const float R = 1.0f, a = 0.1f;
    const auto cloud = sphere(center, R, 100000);
    const pk::KdTree tree(cloud);
    // Viewpoint at the centre: every normal points inward.
    const auto r = pk::compute_normals(cloud, tree, {.radius = a, .viewpoint = center});
    EXPECT_EQ(r.invalid, 0u);
    EXPECT_EQ(r.viewpoint, center);
    const double expected = sphere_cap_curvature(R, a);
    double mean_curv = 0.0;
    for (std::size_t i = 0; i < cloud.size(); ++i) {
        const Eigen::Vector3f inward = center - cloud.positions[i];
        // Not exactly radial: the Fibonacci lattice is only near-symmetric around each point.
        ASSERT_LT(angle_deg(r.normals[i], inward), 0.2) << i;
        mean_curv += r.curvatures[i];
        ASSERT_NEAR(r.curvatures[i], expected, 0.05 * expected) << i;
    }
    mean_curv /= static_cast<double>(cloud.size());
    EXPECT_NEAR(mean_curv, expected, 0.01 * expected);
}

TEST(Normals, CylinderNormalsAreRadial) {
    std::vector<Eigen::Vector3f> pts;
    const float rc = 0.2f;
    for (int i = 0; i < 200; ++i)
        for (int j = 0; j < 60; ++j) {
            const double t = 2.0 * std::numbers::pi * i / 200.0;
            pts.emplace_back(rc * static_cast<float>(std::cos(t)),
                             rc * static_cast<float>(std::sin(t)), 0.01f * static_cast<float>(j));
        }
    const auto cloud = make_cloud(pts);
    const pk::KdTree tree(cloud);
    // Viewpoint on the axis, at mid-height of the cylinder.
    // 0.035 m keeps every lattice distance clear of the radius (at exactly 0.03 m, float
    // rounding would include a row on one side of a point and not on the other).
    const auto r = pk::compute_normals(
        cloud, tree, {.radius = 0.035f, .viewpoint = Eigen::Vector3f(0, 0, 0.3f)});
    EXPECT_EQ(r.invalid, 0u);
    for (std::size_t i = 0; i < pts.size(); ++i) {
        // Within a radius of the ends the neighbourhood is a half disc, where height and
        // angular extent correlate and tilt the plane fit: check the rows away from them.
        const float z = pts[i].z();
        if (z < 0.035f || z > 0.59f - 0.035f) continue;
        const Eigen::Vector3f inward(-pts[i].x(), -pts[i].y(), 0.0f);
        ASSERT_LT(angle_deg(r.normals[i], inward), 1e-3) << i;
    }
}

TEST(Normals, OrientationFollowsSensorOriginOrExplicitViewpoint) {
    auto cloud = plane(Eigen::Vector3f::Zero(), Eigen::Vector3f::UnitX(), Eigen::Vector3f::UnitY(),
                       20, 0.01f, 2);
    cloud.sensor_origin = Eigen::Vector3f(0, 0, 5);
    const pk::KdTree tree(cloud);
    auto up = pk::compute_normals(cloud, tree, {.radius = 0.03f});
    auto down =
        pk::compute_normals(cloud, tree, {.radius = 0.03f, .viewpoint = Eigen::Vector3f(0, 0, -5)});
    EXPECT_EQ(up.viewpoint, cloud.sensor_origin);
    for (std::size_t i = 0; i < cloud.size(); ++i) {
        EXPECT_GT(up.normals[i].z(), 0.999f);
        EXPECT_LT(down.normals[i].z(), -0.999f);
    }
    // Flipping existing normals toward a viewpoint.
    pk::flip_normals_towards_viewpoint(cloud.positions, up.normals, Eigen::Vector3f(0, 0, -5));
    EXPECT_TRUE(bitwise_equal(up.normals, down.normals));
    auto with = pk::with_normals(cloud, {.radius = 0.03f});
    ASSERT_TRUE(with.has_normals());
    ASSERT_TRUE(with.has_curvatures());
    EXPECT_GT(with.normals[7].z(), 0.999f);
    pk::flip_normals_towards_viewpoint(with, Eigen::Vector3f(0, 0, -1));
    EXPECT_LT(with.normals[7].z(), -0.999f);
    pk::flip_normals_towards_viewpoint(with);  // back toward the sensor origin
    EXPECT_GT(with.normals[7].z(), 0.999f);
    pk::PointCloud bare = cloud;
    EXPECT_THROW(pk::flip_normals_towards_viewpoint(bare), pk::InvalidArgument);
}

TEST(Normals, NanAndSparseAndDegeneratePointsAreInvalid) {
    auto cloud = plane(Eigen::Vector3f(0, 0, 1), Eigen::Vector3f::UnitX(), Eigen::Vector3f::UnitY(),
                       10, 0.01f, 3);
    cloud.positions[5] = Eigen::Vector3f(kNaN, kNaN, kNaN);
    cloud.positions.emplace_back(5, 5, 5);       // isolated: 1 neighbour
    cloud.positions.emplace_back(5, 5, 5.001f);  // and its pair: 2 neighbours
    for (int i = 0; i < 4; ++i)                  // 4 collinear points: no plane
        cloud.positions.emplace_back(-5.0f + 0.001f * static_cast<float>(i), -5.0f, -5.0f);
    cloud.width = static_cast<uint32_t>(cloud.size());
    const pk::KdTree tree(cloud);
    const auto r = pk::compute_normals(cloud, tree, {.radius = 0.025f});
    EXPECT_EQ(r.invalid, 1u + 2u + 4u);
    EXPECT_FALSE(pk::is_finite(r.normals[5]));
    EXPECT_TRUE(std::isnan(r.curvatures[5]));
    EXPECT_FALSE(pk::is_finite(r.normals[100]));
    EXPECT_TRUE(std::isnan(r.curvatures[100]));
    EXPECT_TRUE(std::isnan(r.curvatures[101]));
    for (std::size_t i = 102; i < 106; ++i) {
        EXPECT_FALSE(pk::is_finite(r.normals[i]));
        EXPECT_NEAR(r.curvatures[i], 0.0f, 1e-6f);  // PCL: lambda0 = 0 on a line
    }
    EXPECT_TRUE(pk::is_finite(r.normals[4]));
}

TEST(Normals, QueriesWithSeparateSearchSurface) {
    const auto surface = plane(Eigen::Vector3f::Zero(), Eigen::Vector3f::UnitX(),
                               Eigen::Vector3f::UnitZ(), 30, 0.01f, 4);
    const pk::KdTree tree(surface);
    // Query points on the plane y = 0, none of them in the surface.
    auto queries_cloud = make_cloud(
        {{0.0005f, 0.0f, 0.0015f}, {kNaN, 0, 0}, {0.05f, 0.0f, -0.05f}, {0.1f, 0.0f, 0.1f}});
    queries_cloud.sensor_origin = Eigen::Vector3f(0, -1, 0);
    const std::vector<int> queries{3, 1, 0};
    const auto r = pk::compute_normals(queries_cloud, tree, {.k = 9}, queries);
    ASSERT_EQ(r.normals.size(), 3u);
    EXPECT_EQ(r.invalid, 1u);
    EXPECT_LT(angle_deg(r.normals[0], -Eigen::Vector3f::UnitY()), 1e-3);
    EXPECT_FALSE(pk::is_finite(r.normals[1]));
    EXPECT_LT(angle_deg(r.normals[2], -Eigen::Vector3f::UnitY()), 1e-3);
    const auto all = pk::compute_normals(queries_cloud, tree, {.k = 9});
    EXPECT_EQ(all.normals.size(), 4u);
    EXPECT_EQ(all.normals[3], r.normals[0]);
}

TEST(Normals, OneAndTwoThreadsAreBitwiseIdentical) {
    auto cloud = sphere(Eigen::Vector3f::Zero(), 0.5f, 20000);
    std::mt19937 rng(5);
    std::normal_distribution<float> noise(0.0f, 0.002f);
    for (auto& p : cloud.positions) p += Eigen::Vector3f(noise(rng), noise(rng), noise(rng));
    cloud.positions[17] = Eigen::Vector3f::Constant(kNaN);
    const pk::KdTree tree(cloud);
    for (const pk::NormalParams& base :
         {pk::NormalParams{.radius = 0.04f}, pk::NormalParams{.k = 15}}) {
        pk::NormalParams p1 = base, p2 = base;
        p1.threads = 1;
        p2.threads = 2;
        const auto a = pk::compute_normals(cloud, tree, p1);
        const auto b = pk::compute_normals(cloud, tree, p2);
        EXPECT_TRUE(bitwise_equal(a.normals, b.normals));
        EXPECT_EQ(std::memcmp(a.curvatures.data(), b.curvatures.data(),
                              a.curvatures.size() * sizeof(float)),
                  0);
        EXPECT_EQ(a.invalid, 1u);
    }
}

TEST(Normals, InvalidParametersThrowNamingTheParameter) {
    const auto cloud = plane(Eigen::Vector3f::Zero(), Eigen::Vector3f::UnitX(),
                             Eigen::Vector3f::UnitY(), 5, 0.01f, 6);
    const pk::KdTree tree(cloud);
    auto message = [&](const pk::NormalParams& p, std::span<const int> q = {}) -> std::string {
        try {
            (void)pk::compute_normals(cloud, tree, p, q);
        } catch (const pk::InvalidArgument& e) {
            return e.what();
        }
        return "";
    };
    EXPECT_NE(message({}).find("radius"), std::string::npos);
    EXPECT_NE(message({.radius = 0.1f, .k = 5}).find("exactly one"), std::string::npos);
    EXPECT_NE(message({.radius = -0.1f}).find("radius"), std::string::npos);
    EXPECT_NE(message({.radius = kNaN}).find("radius"), std::string::npos);
    EXPECT_NE(message({.k = 2}).find("k must be"), std::string::npos);
    EXPECT_NE(message({.k = -4}).find("k must be"), std::string::npos);
    EXPECT_NE(message({.radius = 0.1f, .viewpoint = Eigen::Vector3f(kNaN, 0, 0)}).find("viewpoint"),
              std::string::npos);
    const std::vector<int> bad{0, 25};
    EXPECT_NE(message({.radius = 0.1f}, bad).find("query index 25"), std::string::npos);
    EXPECT_THROW((void)pk::with_normals(cloud, {}), pk::InvalidArgument);
}

TEST(Normals, EmptyInputs) {
    const pk::PointCloud empty;
    const pk::KdTree tree(empty);
    const auto r = pk::compute_normals(empty, tree, {.radius = 0.1f});
    EXPECT_TRUE(r.normals.empty());
    EXPECT_EQ(r.invalid, 0u);
    const auto cloud = make_cloud({{0, 0, 0}, {1, 0, 0}});
    const auto r2 = pk::compute_normals(cloud, tree, {.radius = 0.1f});
    EXPECT_EQ(r2.invalid, 2u);
}
