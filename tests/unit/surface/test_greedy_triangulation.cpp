// SPDX-License-Identifier: BSD-3-Clause
#include <gtest/gtest.h>

#include <cmath>
#include <limits>
#include <string>

#include "pointkit/core/error.hpp"
#include "pointkit/surface/greedy_triangulation.hpp"
#include "pointkit/surface/mesh_check.hpp"

namespace pointkit {
namespace {

constexpr double kPi = 3.14159265358979323846;

/// Fibonacci points on a sphere with outward normals.
PointCloud fibonacci_sphere(int n, float radius) {
    PointCloud c;
    const double golden = kPi * (3.0 - std::sqrt(5.0));
    for (int i = 0; i < n; ++i) {
        const double z = 1.0 - 2.0 * (i + 0.5) / n;
        const double r = std::sqrt(1.0 - z * z);
        const double phi = golden * i;
        const Eigen::Vector3f u(static_cast<float>(r * std::cos(phi)),
                                static_cast<float>(r * std::sin(phi)), static_cast<float>(z));
        c.positions.push_back(radius * u);
        c.normals.push_back(u);
    }
    c.width = static_cast<uint32_t>(n);
    return c;
}

/// A jittered square lattice in the z = 0 plane, normals +z.
PointCloud plane_lattice(int side, float spacing) {
    PointCloud c;
    for (int y = 0; y < side; ++y)
        for (int x = 0; x < side; ++x) {
            // Deterministic jitter breaks the lattice's exact angle ties.
            const float jx = 0.1f * spacing * std::sin(static_cast<float>(7 * x + 3 * y));
            const float jy = 0.1f * spacing * std::cos(static_cast<float>(5 * x + 11 * y));
            c.positions.emplace_back(static_cast<float>(x) * spacing + jx,
                                     static_cast<float>(y) * spacing + jy, 0.0f);
            c.normals.emplace_back(0.0f, 0.0f, 1.0f);
        }
    c.width = static_cast<uint32_t>(c.positions.size());
    return c;
}

double mesh_area(const Mesh& m) {
    double a = 0.0;
    for (const auto& t : m.triangles) {
        const Eigen::Vector3d p = m.vertices[static_cast<std::size_t>(t[0])].cast<double>();
        const Eigen::Vector3d q = m.vertices[static_cast<std::size_t>(t[1])].cast<double>();
        const Eigen::Vector3d r = m.vertices[static_cast<std::size_t>(t[2])].cast<double>();
        a += 0.5 * (q - p).cross(r - p).norm();
    }
    return a;
}

TEST(GreedyTriangulation, PlaneLatticeIsCoveredAndFacesTheNormals) {
    const float spacing = 0.001f;
    const PointCloud cloud = plane_lattice(40, spacing);
    const GreedyTriangulationResult r =
        greedy_triangulation(cloud, {.search_radius = 3 * spacing, .mu = 2.5f});
    ASSERT_FALSE(r.mesh.triangles.empty());
    // Every triangle is counter-clockwise seen from +z.
    for (const auto& t : r.mesh.triangles) {
        const Eigen::Vector3f& a = r.mesh.vertices[static_cast<std::size_t>(t[0])];
        const Eigen::Vector3f& b = r.mesh.vertices[static_cast<std::size_t>(t[1])];
        const Eigen::Vector3f& c = r.mesh.vertices[static_cast<std::size_t>(t[2])];
        EXPECT_GT((b - a).cross(c - a).z(), 0.0f);
    }
    const MeshCheckResult chk = check_mesh(r.mesh);
    EXPECT_TRUE(chk.edge_manifold);
    EXPECT_TRUE(chk.oriented);
    EXPECT_EQ(chk.degenerate_triangles, 0u);
    // A triangulated square of side 39 spacings: the area is within 3% of it (the lattice's
    // jittered border loses a sliver), with about 2 triangles per point.
    const double square = std::pow(39.0 * spacing, 2.0);
    EXPECT_NEAR(mesh_area(r.mesh), square, 0.03 * square);
    EXPECT_GT(r.mesh.triangles.size(), 2u * 39u * 39u * 95u / 100u);
    EXPECT_EQ(r.seeds, 1u);
}

TEST(GreedyTriangulation, SphereAreaAndOrientation) {
    const float radius = 0.05f;
    const PointCloud cloud = fibonacci_sphere(4000, radius);
    // Spacing is about sqrt(4 pi r^2 / n) = 2.8 mm.
    const GreedyTriangulationResult r = greedy_triangulation(
        cloud, {.search_radius = 0.01f, .mu = 2.5f, .normal_consistency = true});
    const MeshCheckResult chk = check_mesh(r.mesh);
    EXPECT_TRUE(chk.edge_manifold);
    EXPECT_TRUE(chk.oriented);
    // Outward: the signed volume is positive and (all but a few folded slivers where fronts
    // met) every triangle faces away from the centre; the area is the sphere's within 3% (an
    // inscribed polyhedron is a little smaller, folds add a little).
    const double sphere_area = 4.0 * kPi * radius * radius;
    EXPECT_GT(chk.volume, 0.0);
    EXPECT_NEAR(mesh_area(r.mesh), sphere_area, 0.03 * sphere_area);
    std::size_t inward = 0;
    for (const auto& t : r.mesh.triangles) {
        const Eigen::Vector3f& a = r.mesh.vertices[static_cast<std::size_t>(t[0])];
        const Eigen::Vector3f& b = r.mesh.vertices[static_cast<std::size_t>(t[1])];
        const Eigen::Vector3f& c = r.mesh.vertices[static_cast<std::size_t>(t[2])];
        inward += (b - a).cross(c - a).dot(a + b + c) > 0.0f ? 0 : 1;
    }
    EXPECT_LT(inward, r.mesh.triangles.size() / 100) << inward << " of " << r.mesh.triangles.size();
}

TEST(GreedyTriangulation, SameResultForAnyThreadCount) {
    const PointCloud cloud = fibonacci_sphere(3000, 0.05f);
    const GreedyTriangulationParams p{.search_radius = 0.012f, .mu = 2.5f, .threads = 1};
    GreedyTriangulationParams p2 = p;
    p2.threads = 2;
    const GreedyTriangulationResult a = greedy_triangulation(cloud, p);
    const GreedyTriangulationResult b = greedy_triangulation(cloud, p2);
    EXPECT_EQ(a.mesh.triangles, b.mesh.triangles);
    EXPECT_EQ(a.parts, b.parts);
}

TEST(GreedyTriangulation, NonFinitePointsAndNormalsAreSkipped) {
    const PointCloud clean = plane_lattice(20, 0.001f);
    PointCloud dirty;
    const float nan = std::numeric_limits<float>::quiet_NaN();
    for (std::size_t i = 0; i < clean.size(); ++i) {
        if (i % 50 == 7) {
            dirty.positions.emplace_back(nan, 0.0f, 0.0f);
            dirty.normals.emplace_back(0.0f, 0.0f, 1.0f);
        }
        if (i % 50 == 21) {
            dirty.positions.emplace_back(0.0f, 0.0f, 0.0f);
            dirty.normals.emplace_back(nan, nan, nan);
        }
        dirty.positions.push_back(clean.positions[i]);
        dirty.normals.push_back(clean.normals[i]);
    }
    dirty.width = static_cast<uint32_t>(dirty.positions.size());
    const GreedyTriangulationParams p{.search_radius = 0.003f, .mu = 2.5f};
    const GreedyTriangulationResult a = greedy_triangulation(clean, p);
    const GreedyTriangulationResult b = greedy_triangulation(dirty, p);
    EXPECT_EQ(b.mesh.vertices.size(), clean.size());
    EXPECT_EQ(a.mesh.triangles, b.mesh.triangles);
    for (std::size_t v = 0; v < b.point_indices.size(); ++v)
        EXPECT_EQ(dirty.positions[static_cast<std::size_t>(b.point_indices[v])],
                  b.mesh.vertices[v]);
}

TEST(GreedyTriangulation, DegenerateInputs) {
    const GreedyTriangulationParams p{.search_radius = 0.01f, .mu = 2.5f};
    EXPECT_TRUE(greedy_triangulation(PointCloud{}, p).mesh.triangles.empty());
    PointCloud two;
    two.positions = {Eigen::Vector3f::Zero(), Eigen::Vector3f::UnitX() * 0.001f};
    two.normals = {Eigen::Vector3f::UnitZ(), Eigen::Vector3f::UnitZ()};
    EXPECT_TRUE(greedy_triangulation(two, p).mesh.triangles.empty());
    // Three points: one triangle.
    PointCloud three = two;
    three.positions.push_back(Eigen::Vector3f::UnitY() * 0.001f);
    three.normals.push_back(Eigen::Vector3f::UnitZ());
    const GreedyTriangulationResult r = greedy_triangulation(three, p);
    ASSERT_EQ(r.mesh.triangles.size(), 1u);
    const auto& t = r.mesh.triangles[0];
    const Eigen::Vector3f n = (r.mesh.vertices[static_cast<std::size_t>(t[1])] -
                               r.mesh.vertices[static_cast<std::size_t>(t[0])])
                                  .cross(r.mesh.vertices[static_cast<std::size_t>(t[2])] -
                                         r.mesh.vertices[static_cast<std::size_t>(t[0])]);
    EXPECT_GT(n.z(), 0.0f);
}

TEST(GreedyTriangulation, RejectsBadInput) {
    PointCloud no_normals;
    no_normals.positions = {Eigen::Vector3f::Zero(), Eigen::Vector3f::UnitX(),
                            Eigen::Vector3f::UnitY()};
    EXPECT_THROW((void)greedy_triangulation(no_normals), InvalidArgument);
    const PointCloud cloud = plane_lattice(5, 0.001f);
    try {
        (void)greedy_triangulation(cloud, {.search_radius = 0.0f});
        FAIL() << "expected InvalidArgument";
    } catch (const InvalidArgument& e) {
        EXPECT_NE(std::string(e.what()).find("search_radius"), std::string::npos) << e.what();
    }
    EXPECT_THROW((void)greedy_triangulation(cloud, {.mu = -1.0f}), InvalidArgument);
    EXPECT_THROW((void)greedy_triangulation(cloud, {.max_nearest_neighbors = 2}), InvalidArgument);
    EXPECT_THROW((void)greedy_triangulation(cloud, {.min_angle = 1.2f}), InvalidArgument);
    EXPECT_THROW((void)greedy_triangulation(cloud, {.min_angle = 0.5f, .max_angle = 0.4f}),
                 InvalidArgument);
}

TEST(GreedyTriangulation, ProgressCanCancel) {
    const PointCloud cloud = fibonacci_sphere(20000, 0.05f);
    const ProgressCallback stop = [](double, std::string_view) { return false; };
    EXPECT_THROW((void)greedy_triangulation(cloud, {.search_radius = 0.01f, .progress = &stop}),
                 Cancelled);
}

}  // namespace
}  // namespace pointkit
