// SPDX-License-Identifier: BSD-3-Clause
#include <gtest/gtest.h>

#include <cmath>
#include <limits>

#include "mesh_fixtures.hpp"
#include "pointkit/core/error.hpp"
#include "pointkit/surface/mesh_check.hpp"
#include "pointkit/surface/quadric_decimation.hpp"

namespace pointkit {
namespace {

constexpr double kPi = 3.14159265358979323846;

/// An n x n grid of unit squares in z = 0 split in two triangles each, facing +z.
Mesh grid(int n) {
    Mesh m;
    for (int y = 0; y <= n; ++y)
        for (int x = 0; x <= n; ++x)
            m.vertices.emplace_back(static_cast<float>(x), static_cast<float>(y), 0.0f);
    auto id = [n](int x, int y) { return y * (n + 1) + x; };
    for (int y = 0; y < n; ++y)
        for (int x = 0; x < n; ++x) {
            m.triangles.emplace_back(id(x, y), id(x + 1, y), id(x + 1, y + 1));
            m.triangles.emplace_back(id(x, y), id(x + 1, y + 1), id(x, y + 1));
        }
    return m;
}

// A 20,480-triangle icosphere of radius 1 decimated to 2,000 triangles: exactly 2,000 (closed,
// two per collapse), still watertight and genus 0, vertices within 1% of the radius, volume
// within 2% of the input's.
TEST(QuadricDecimation, SphereKeepsShapeAndTopology) {
    const Mesh in = testing::icosphere(5, 1.0f);
    ASSERT_EQ(in.triangles.size(), 20480u);
    const QuadricDecimationResult r = decimate_quadric(in, {.target_triangles = 2000});
    EXPECT_EQ(r.mesh.triangles.size(), 2000u);
    EXPECT_TRUE(r.reached_target);
    EXPECT_EQ(r.collapses, (20480u - 2000u) / 2);
    const MeshCheckResult chk = check_mesh(r.mesh);
    EXPECT_TRUE(chk.watertight);
    EXPECT_EQ(chk.genus, 0);
    double worst = 0.0;
    for (const auto& v : r.mesh.vertices)
        worst = std::max(worst, std::abs(static_cast<double>(v.norm()) - 1.0));
    EXPECT_LT(worst, 0.01);
    const double v_in = check_mesh(in).volume;
    EXPECT_NEAR(chk.volume, v_in, 0.02 * v_in);
}

// A flat grid: any collapse is free inside, so the boundary planes decide; the square's outline
// stays (every vertex on the outline stays on it, the area is kept).
TEST(QuadricDecimation, BoundaryIsPreserved) {
    const Mesh in = grid(20);
    const QuadricDecimationResult r = decimate_quadric(in, {.target_ratio = 0.1});
    // A boundary collapse removes one triangle, an interior one two: 80 or 79.
    EXPECT_LE(r.mesh.triangles.size(), 80u);
    EXPECT_GE(r.mesh.triangles.size(), 79u);
    const MeshCheckResult chk = check_mesh(r.mesh);
    EXPECT_TRUE(chk.edge_manifold);
    EXPECT_TRUE(chk.oriented);
    EXPECT_EQ(chk.non_manifold_vertices, 0u);
    EXPECT_NEAR(chk.area, 400.0, 1e-3);
    for (const auto& v : r.mesh.vertices) {
        EXPECT_NEAR(v.z(), 0.0f, 1e-5f);
        EXPECT_GE(v.x(), -1e-4f);
        EXPECT_LE(v.x(), 20.0f + 1e-4f);
        EXPECT_GE(v.y(), -1e-4f);
        EXPECT_LE(v.y(), 20.0f + 1e-4f);
    }
    // Every triangle still faces +z.
    for (const auto& t : r.mesh.triangles) {
        const Eigen::Vector3f a = r.mesh.vertices[static_cast<std::size_t>(t[0])];
        const Eigen::Vector3f b = r.mesh.vertices[static_cast<std::size_t>(t[1])];
        const Eigen::Vector3f c = r.mesh.vertices[static_cast<std::size_t>(t[2])];
        EXPECT_GT((b - a).cross(c - a).z(), 0.0f);
    }
}

TEST(QuadricDecimation, TorusKeepsGenus) {
    const Mesh in = testing::torus(1.0f, 0.3f, 64, 32);
    const QuadricDecimationResult r = decimate_quadric(in, {.target_triangles = 600});
    EXPECT_EQ(r.mesh.triangles.size(), 600u);
    const MeshCheckResult chk = check_mesh(r.mesh);
    EXPECT_TRUE(chk.watertight);
    EXPECT_EQ(chk.genus, 1);
    const double v_in = check_mesh(in).volume;
    EXPECT_NEAR(chk.volume, v_in, 0.05 * v_in);
    EXPECT_NEAR(v_in, 2.0 * kPi * kPi * 1.0 * 0.09, 0.01 * v_in);
}

TEST(QuadricDecimation, DeterministicAndNormalsRecomputed) {
    Mesh in = testing::icosphere(4, 2.0f);
    for (const auto& v : in.vertices) in.normals.push_back(v.normalized());
    const QuadricDecimationResult a = decimate_quadric(in, {.target_ratio = 0.25});
    const QuadricDecimationResult b = decimate_quadric(in, {.target_ratio = 0.25});
    ASSERT_EQ(a.mesh.vertices.size(), b.mesh.vertices.size());
    ASSERT_EQ(a.mesh.triangles, b.mesh.triangles);
    for (std::size_t i = 0; i < a.mesh.vertices.size(); ++i)
        EXPECT_EQ(a.mesh.vertices[i], b.mesh.vertices[i]);
    ASSERT_EQ(a.mesh.normals.size(), a.mesh.vertices.size());
    for (std::size_t i = 0; i < a.mesh.vertices.size(); ++i)
        EXPECT_GT(a.mesh.normals[i].dot(a.mesh.vertices[i].normalized()), 0.99f);
}

TEST(QuadricDecimation, MaxErrorStopsEarly) {
    const Mesh in = testing::icosphere(4, 1.0f);
    const QuadricDecimationResult r =
        decimate_quadric(in, {.target_triangles = 100, .max_error = 1e-9});
    EXPECT_FALSE(r.reached_target);
    EXPECT_GT(r.mesh.triangles.size(), 100u);
    EXPECT_LE(r.max_cost, 1e-9);
}

TEST(QuadricDecimation, DegenerateInputs) {
    const QuadricDecimationResult e = decimate_quadric(Mesh{}, {.target_triangles = 10});
    EXPECT_TRUE(e.mesh.empty());
    const Mesh cube = testing::cube();
    // At or above the count: unchanged.
    EXPECT_EQ(decimate_quadric(cube, {.target_triangles = 12}).mesh.triangles, cube.triangles);
    // A cube cannot lose a vertex without becoming flat or non-manifold only at the end: it
    // stays closed whatever is asked.
    const QuadricDecimationResult r = decimate_quadric(cube, {.target_triangles = 1});
    EXPECT_TRUE(check_mesh(r.mesh).watertight);
    EXPECT_FALSE(r.reached_target);
}

TEST(QuadricDecimation, RejectsBadInput) {
    const Mesh cube = testing::cube();
    EXPECT_THROW((void)decimate_quadric(cube, {}), InvalidArgument);
    EXPECT_THROW((void)decimate_quadric(cube, {.target_ratio = 1.5}), InvalidArgument);
    EXPECT_THROW((void)decimate_quadric(cube, {.target_triangles = 4, .boundary_weight = -1.0}),
                 InvalidArgument);
    EXPECT_THROW(
        (void)decimate_quadric(
            cube, {.target_triangles = 4, .max_error = std::numeric_limits<double>::quiet_NaN()}),
        InvalidArgument);
    Mesh bad = cube;
    bad.triangles.emplace_back(0, 1, 99);
    EXPECT_THROW((void)decimate_quadric(bad, {.target_triangles = 4}), InvalidArgument);
}

TEST(QuadricDecimation, ProgressCanCancel) {
    const Mesh in = testing::icosphere(6, 1.0f);
    const ProgressCallback stop = [](double, std::string_view) { return false; };
    EXPECT_THROW((void)decimate_quadric(in, {.target_triangles = 100, .progress = &stop}),
                 Cancelled);
}

}  // namespace
}  // namespace pointkit
