// SPDX-License-Identifier: BSD-3-Clause
#include <gtest/gtest.h>

#include <cmath>
#include <limits>
#include <string>

#include "pointkit/core/error.hpp"
#include "pointkit/surface/mesh_check.hpp"
#include "pointkit/surface/poisson.hpp"

namespace pointkit {
namespace {

constexpr double kPi = 3.14159265358979323846;

/// Fibonacci points on a sphere with outward normals.
PointCloud sphere_cloud(int n, float radius,
                        const Eigen::Vector3f& center = Eigen::Vector3f::Zero()) {
    PointCloud c;
    const double golden = kPi * (3.0 - std::sqrt(5.0));
    for (int i = 0; i < n; ++i) {
        const double z = 1.0 - 2.0 * (i + 0.5) / n;
        const double r = std::sqrt(1.0 - z * z);
        const double phi = golden * i;
        const Eigen::Vector3f u(static_cast<float>(r * std::cos(phi)),
                                static_cast<float>(r * std::sin(phi)), static_cast<float>(z));
        c.positions.push_back(center + radius * u);
        c.normals.push_back(u);
    }
    c.width = static_cast<uint32_t>(n);
    return c;
}

TEST(Poisson, SphereIsWatertightWithinOnePercentOfTheRadius) {
    const float radius = 0.1f;
    const Eigen::Vector3f center(0.3f, -0.2f, 1.0f);
    const PointCloud cloud = sphere_cloud(20000, radius, center);
    const PoissonResult r = reconstruct_poisson(cloud, {.depth = 7});
    const MeshCheckResult check = check_mesh(r.mesh);
    EXPECT_TRUE(check.watertight) << "boundary " << check.boundary_edges << " non-manifold edges "
                                  << check.non_manifold_edges << " vertices "
                                  << check.non_manifold_vertices << " inconsistent "
                                  << check.inconsistent_edges << " degenerate "
                                  << check.degenerate_triangles;
    EXPECT_EQ(check.components.size(), 1u);
    EXPECT_EQ(check.genus, 0);
    double max_err = 0.0;
    for (const auto& v : r.mesh.vertices)
        max_err = std::max(max_err, std::abs(static_cast<double>((v - center).norm()) - radius));
    EXPECT_LT(max_err, 0.01 * radius);
    const double volume = 4.0 / 3.0 * kPi * radius * radius * radius;
    EXPECT_NEAR(check.volume, volume, 0.02 * volume);
    EXPECT_EQ(r.densities.size(), r.mesh.vertices.size());
    EXPECT_EQ(r.samples, 20000u);
    std::printf("sphere: %zu triangles, max radial error %.3g mm, volume error %.3g %%, cg %d\n",
                r.mesh.triangles.size(), max_err * 1e3, 100.0 * (check.volume / volume - 1.0),
                r.cg_iterations);
}

TEST(Poisson, ResultDoesNotDependOnTheThreadCount) {
    // Depth 7: the finest band has more unknowns than the serial threshold, so its solve runs
    // in parallel too.
    const PointCloud cloud = sphere_cloud(20000, 0.1f);
    const PoissonResult a = reconstruct_poisson(cloud, {.depth = 7, .threads = 1});
    const PoissonResult b = reconstruct_poisson(cloud, {.depth = 7, .threads = 2});
    EXPECT_GT(a.band_nodes, 262144u);
    ASSERT_EQ(a.mesh.vertices.size(), b.mesh.vertices.size());
    ASSERT_EQ(a.mesh.triangles.size(), b.mesh.triangles.size());
    EXPECT_EQ(a.mesh.vertices, b.mesh.vertices);
    EXPECT_EQ(a.mesh.triangles, b.mesh.triangles);
    EXPECT_EQ(a.densities, b.densities);
    EXPECT_EQ(a.iso_value, b.iso_value);
}

TEST(Poisson, NonFinitePointsAndNormalsAreSkipped) {
    const PointCloud cloud = sphere_cloud(3000, 0.05f);
    PointCloud noisy = cloud;
    const float nan = std::numeric_limits<float>::quiet_NaN();
    noisy.positions.emplace_back(nan, 0.0f, 0.0f);
    noisy.normals.emplace_back(0.0f, 0.0f, 1.0f);
    noisy.positions.emplace_back(0.0f, 0.0f, 0.0f);
    noisy.normals.emplace_back(nan, nan, nan);
    noisy.positions.emplace_back(0.0f, 0.0f, 0.0f);
    noisy.normals.emplace_back(0.0f, 0.0f, 0.0f);
    noisy.width = static_cast<uint32_t>(noisy.positions.size());
    const PoissonResult a = reconstruct_poisson(cloud, {.depth = 5});
    const PoissonResult b = reconstruct_poisson(noisy, {.depth = 5});
    EXPECT_EQ(b.samples, 3000u);
    EXPECT_EQ(a.mesh.vertices, b.mesh.vertices);
    EXPECT_EQ(a.mesh.triangles, b.mesh.triangles);
}

TEST(Poisson, TrimmingRemovesSurfaceFarFromAHemisphereAndStaysClosed) {
    // Samples only on the upper half: the lower half of the surface is invented.
    PointCloud full = sphere_cloud(8000, 0.05f);
    PointCloud half;
    for (std::size_t i = 0; i < full.size(); ++i) {
        if (full.positions[i].z() < -0.01f) continue;
        half.positions.push_back(full.positions[i]);
        half.normals.push_back(full.normals[i]);
    }
    half.width = static_cast<uint32_t>(half.positions.size());
    const PoissonResult open = reconstruct_poisson(half, {.depth = 6});
    const PoissonResult trimmed = reconstruct_poisson(half, {.depth = 6, .trim_quantile = 0.2f});
    EXPECT_TRUE(check_mesh(open.mesh).watertight);
    const MeshCheckResult tc = check_mesh(trimmed.mesh);
    EXPECT_TRUE(tc.edge_manifold);
    EXPECT_TRUE(tc.closed);
    EXPECT_TRUE(tc.oriented);
    EXPECT_GT(trimmed.trimmed_triangles, 0u);
    EXPECT_GE(trimmed.holes_filled, 1u);
    EXPECT_EQ(trimmed.holes_left_open, 0u);
    EXPECT_EQ(trimmed.densities.size(), trimmed.mesh.vertices.size());
    auto lowest = [](const Mesh& m) {
        float z = 1.0f;
        for (const auto& v : m.vertices) z = std::min(z, v.z());
        return z;
    };
    EXPECT_LT(lowest(open.mesh), -0.03f);     // the invented bottom
    EXPECT_GT(lowest(trimmed.mesh), -0.03f);  // cut away
}

TEST(Poisson, InvalidInputThrows) {
    PointCloud cloud = sphere_cloud(100, 0.05f);
    EXPECT_THROW((void)reconstruct_poisson(cloud, {.depth = 0}), InvalidArgument);
    EXPECT_THROW((void)reconstruct_poisson(cloud, {.depth = 11}), InvalidArgument);
    EXPECT_THROW((void)reconstruct_poisson(cloud, {.point_weight = -1.0f}), InvalidArgument);
    EXPECT_THROW((void)reconstruct_poisson(cloud, {.scale = 1.0f}), InvalidArgument);
    EXPECT_THROW((void)reconstruct_poisson(cloud, {.trim_quantile = 1.0f}), InvalidArgument);
    EXPECT_THROW((void)reconstruct_poisson(cloud, {.band_width = 1}), InvalidArgument);
    PointCloud no_normals = cloud;
    no_normals.normals.clear();
    EXPECT_THROW((void)reconstruct_poisson(no_normals, {}), InvalidArgument);
    EXPECT_THROW((void)reconstruct_poisson(PointCloud{}, {}), InvalidArgument);
    try {
        (void)reconstruct_poisson(cloud, {.depth = 42});
        FAIL();
    } catch (const InvalidArgument& e) {
        EXPECT_NE(std::string(e.what()).find("depth"), std::string::npos);
        EXPECT_NE(std::string(e.what()).find("42"), std::string::npos);
    }
}

TEST(Poisson, ProgressIsReportedAndCanCancel) {
    const PointCloud cloud = sphere_cloud(2000, 0.05f);
    int calls = 0;
    const ProgressCallback count = [&](double, std::string_view) {
        ++calls;
        return true;
    };
    (void)reconstruct_poisson(cloud, {.depth = 5, .progress = &count});
    EXPECT_GT(calls, 2);
    const ProgressCallback stop = [](double, std::string_view) { return false; };
    EXPECT_THROW((void)reconstruct_poisson(cloud, {.depth = 5, .progress = &stop}), Cancelled);
}

}  // namespace
}  // namespace pointkit
