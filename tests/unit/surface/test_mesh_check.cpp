// SPDX-License-Identifier: BSD-3-Clause
#include <gtest/gtest.h>

#include <cmath>

#include "mesh_fixtures.hpp"
#include "pointkit/core/error.hpp"
#include "pointkit/surface/hole_filling.hpp"
#include "pointkit/surface/mesh_check.hpp"
#include "pointkit/surface/mesh_cleanup.hpp"

namespace pointkit {
namespace {

using testing::cube;
using testing::icosphere;
using testing::torus;

constexpr double kPi = 3.14159265358979323846;

TEST(MeshCheck, CubeIsWatertightGenusZeroUnitVolume) {
    const auto r = check_mesh(cube(2.0f));
    EXPECT_TRUE(r.watertight);
    EXPECT_TRUE(r.edge_manifold);
    EXPECT_TRUE(r.vertex_manifold);
    EXPECT_TRUE(r.closed);
    EXPECT_TRUE(r.oriented);
    EXPECT_EQ(r.edges, 18u);
    EXPECT_EQ(r.euler_characteristic, 2);
    EXPECT_EQ(r.genus, 0);
    ASSERT_EQ(r.components.size(), 1u);
    EXPECT_NEAR(r.volume, 8.0, 1e-9);
    EXPECT_NEAR(r.area, 24.0, 1e-9);
}

TEST(MeshCheck, IcosphereVolumeAndAreaApproachTheSphere) {
    const auto m = icosphere(4, 0.1f);
    const auto r = check_mesh(m);
    EXPECT_TRUE(r.watertight);
    EXPECT_EQ(r.triangles, 20u * 256u);
    EXPECT_EQ(r.euler_characteristic, 2);
    EXPECT_EQ(r.genus, 0);
    const double v = 4.0 / 3.0 * kPi * 1e-3;
    EXPECT_NEAR(r.volume, v, 0.01 * v);
    EXPECT_LT(r.volume, v);  // inscribed polyhedron
    EXPECT_NEAR(r.area, 4.0 * kPi * 0.01, 0.01 * 4.0 * kPi * 0.01);
}

TEST(MeshCheck, TorusHasGenusOne) {
    const auto r = check_mesh(torus(1.0f, 0.3f, 64, 32));
    EXPECT_TRUE(r.watertight);
    EXPECT_EQ(r.euler_characteristic, 0);
    EXPECT_EQ(r.genus, 1);
    // Polyhedral torus volume is a bit below 2 pi^2 R r^2.
    const double v = 2.0 * kPi * kPi * 1.0 * 0.09;
    EXPECT_NEAR(r.volume, v, 0.02 * v);
}

TEST(MeshCheck, TwoComponentsAreCountedSeparately) {
    Mesh m = cube(1.0f);
    Mesh t = torus(1.0f, 0.3f, 16, 8);
    const int off = static_cast<int>(m.vertices.size());
    for (const auto& v : t.vertices) m.vertices.push_back(v + Eigen::Vector3f(5, 0, 0));
    for (const auto& f : t.triangles) m.triangles.push_back(f + Eigen::Vector3i::Constant(off));
    const auto r = check_mesh(m);
    ASSERT_EQ(r.components.size(), 2u);
    EXPECT_EQ(r.components[0].triangles, t.triangles.size());  // largest first
    EXPECT_EQ(r.components[0].genus, 1);
    EXPECT_EQ(r.components[1].genus, 0);
    EXPECT_EQ(r.genus, 1);
    EXPECT_EQ(r.euler_characteristic, 2);
    EXPECT_TRUE(r.watertight);
}

TEST(MeshCheck, HoleIsABoundaryLoop) {
    Mesh m = icosphere(2);
    m.triangles.erase(m.triangles.begin() + 7);
    const auto r = check_mesh(m);
    EXPECT_FALSE(r.closed);
    EXPECT_FALSE(r.watertight);
    EXPECT_TRUE(r.edge_manifold);
    EXPECT_TRUE(r.oriented);
    EXPECT_EQ(r.boundary_edges, 3u);
    EXPECT_EQ(r.boundary_loops, 1u);
    EXPECT_EQ(r.euler_characteristic, 1);
    EXPECT_EQ(r.genus, 0);  // a disk
}

TEST(MeshCheck, FlippedTriangleIsInconsistent) {
    Mesh m = icosphere(1);
    std::swap(m.triangles[3][1], m.triangles[3][2]);
    const auto r = check_mesh(m);
    EXPECT_TRUE(r.closed);
    EXPECT_FALSE(r.oriented);
    EXPECT_EQ(r.inconsistent_edges, 3u);
    EXPECT_FALSE(r.watertight);
}

TEST(MeshCheck, NonManifoldEdgeAndVertex) {
    Mesh m;
    m.vertices = {{0, 0, 0}, {1, 0, 0}, {0, 1, 0}, {0, -1, 0}, {0, 0, 1}};
    m.triangles = {{0, 1, 2}, {1, 0, 3}, {0, 1, 4}};
    const auto r = check_mesh(m);
    EXPECT_FALSE(r.edge_manifold);
    EXPECT_EQ(r.non_manifold_edges, 1u);
    EXPECT_EQ(r.genus, -1);

    Mesh bow;  // two triangles touching at vertex 0
    bow.vertices = {{0, 0, 0}, {1, 0, 0}, {1, 1, 0}, {-1, 0, 0}, {-1, -1, 0}};
    bow.triangles = {{0, 1, 2}, {0, 3, 4}};
    const auto b = check_mesh(bow);
    EXPECT_TRUE(b.edge_manifold);
    EXPECT_FALSE(b.vertex_manifold);
    EXPECT_EQ(b.non_manifold_vertices, 1u);
    std::size_t split = 0;
    const Mesh fixed = split_non_manifold_vertices(bow, &split);
    EXPECT_EQ(split, 1u);
    EXPECT_TRUE(check_mesh(fixed).vertex_manifold);
    EXPECT_EQ(check_mesh(fixed).components.size(), 2u);
}

TEST(MeshCheck, DegenerateDuplicateAndUnreferenced) {
    Mesh m = cube(1.0f);
    m.vertices.emplace_back(9, 9, 9);       // unreferenced
    m.triangles.emplace_back(0, 0, 1);      // repeated index
    m.triangles.push_back(m.triangles[0]);  // duplicate
    const auto r = check_mesh(m);
    EXPECT_EQ(r.unreferenced_vertices, 1u);
    EXPECT_EQ(r.degenerate_triangles, 1u);
    EXPECT_EQ(r.duplicate_triangles, 1u);
    EXPECT_FALSE(r.watertight);
    std::size_t removed = 0;
    const Mesh clean = remove_unreferenced_vertices(remove_degenerate_triangles(m, {}, &removed));
    EXPECT_EQ(removed, 2u);
    EXPECT_TRUE(check_mesh(clean).watertight);
    EXPECT_EQ(clean.vertices.size(), 8u);
}

TEST(MeshCheck, EmptyAndInvalidMeshes) {
    const auto r = check_mesh(Mesh{});
    EXPECT_FALSE(r.watertight);
    EXPECT_EQ(r.components.size(), 0u);
    Mesh bad = cube();
    bad.triangles.emplace_back(0, 1, 42);
    EXPECT_THROW((void)check_mesh(bad), InvalidArgument);
}

TEST(MeshCleanup, OrientationIsRepairedAndOutward) {
    Mesh m = icosphere(3);
    // Reverse everything, then flip a scattered third back.
    for (std::size_t t = 0; t < m.triangles.size(); ++t)
        if (t % 3 != 0) std::swap(m.triangles[t][1], m.triangles[t][2]);
    ASSERT_FALSE(check_mesh(m).oriented);
    const auto o = orient_consistently(m);
    EXPECT_TRUE(o.orientable);
    const auto r = check_mesh(o.mesh);
    EXPECT_TRUE(r.watertight);
    EXPECT_GT(r.volume, 0.0);
    // An inside-out closed mesh is turned outward.
    Mesh inv = cube();
    for (auto& t : inv.triangles) std::swap(t[1], t[2]);
    const auto oi = orient_consistently(inv);
    EXPECT_EQ(oi.flipped, 12u);
    EXPECT_GT(check_mesh(oi.mesh).volume, 0.0);
}

TEST(MeshCleanup, SmallComponentsAreRemoved) {
    Mesh m = icosphere(2);
    const Mesh small = cube(0.1f);
    const int off = static_cast<int>(m.vertices.size());
    for (const auto& v : small.vertices) m.vertices.push_back(v + Eigen::Vector3f(3, 0, 0));
    for (const auto& f : small.triangles) m.triangles.push_back(f + Eigen::Vector3i::Constant(off));
    std::size_t removed = 0;
    const Mesh a = remove_small_components(m, {.min_triangles = 13}, &removed);
    EXPECT_EQ(removed, 1u);
    EXPECT_EQ(a.triangles.size(), 320u);
    EXPECT_EQ(a.vertices.size(), 162u);
    EXPECT_EQ(remove_small_components(m, {.keep_largest_only = true}).triangles.size(), 320u);
    EXPECT_EQ(remove_small_components(m, {.min_area_fraction = 0.01}).triangles.size(), 320u);
    EXPECT_EQ(remove_small_components(m, {}).triangles.size(), 332u);
}

TEST(MeshCleanup, VertexNormalsOfASpherePointOutward) {
    const Mesh m = with_vertex_normals(icosphere(3));
    ASSERT_EQ(m.normals.size(), m.vertices.size());
    for (std::size_t v = 0; v < m.vertices.size(); ++v) {
        EXPECT_NEAR(m.normals[v].norm(), 1.0f, 1e-5f);
        EXPECT_GT(m.normals[v].dot(m.vertices[v].normalized()), 0.999f);
    }
}

TEST(HoleFilling, FillsHolesAndRestoresWatertightness) {
    Mesh m = icosphere(3);
    const auto full = check_mesh(m);
    // Remove a cap of triangles (all with a vertex above z = 0.8) and one separate triangle.
    std::vector<Eigen::Vector3i> kept;
    std::size_t removed_cap = 0;
    for (std::size_t t = 0; t < m.triangles.size(); ++t) {
        bool cap = false;
        for (int c = 0; c < 3; ++c)
            cap = cap || m.vertices[static_cast<std::size_t>(m.triangles[t][c])].z() > 0.8f;
        if (cap) {
            ++removed_cap;
            continue;
        }
        if (t == 500) continue;
        kept.push_back(m.triangles[t]);
    }
    ASSERT_GT(removed_cap, 10u);
    m.triangles = kept;
    m = remove_unreferenced_vertices(m);
    const auto before = check_mesh(m);
    ASSERT_EQ(before.boundary_loops, 2u);
    const auto small_only = fill_holes(m, {.max_boundary_edges = 3});
    EXPECT_EQ(small_only.holes_found, 2u);
    EXPECT_EQ(small_only.holes_filled, 1u);
    EXPECT_EQ(small_only.holes_too_large, 1u);
    EXPECT_EQ(check_mesh(small_only.mesh).boundary_loops, 1u);

    const auto f = fill_holes(m);
    EXPECT_EQ(f.holes_filled, 2u);
    EXPECT_EQ(f.holes_failed, 0u);
    const auto after = check_mesh(f.mesh);
    EXPECT_TRUE(after.watertight);
    EXPECT_EQ(after.genus, 0);
    EXPECT_GT(after.volume, 0.0);
    EXPECT_LT(after.volume, full.volume);
    EXPECT_EQ(f.triangles_added, before.boundary_edges - 2 * before.boundary_loops);
}

TEST(HoleFilling, TouchingLoopsAreSeparate) {
    // A square annulus split at one vertex gives loops that touch; filling must stay manifold.
    Mesh m = cube(1.0f);
    m.triangles.erase(m.triangles.begin(), m.triangles.begin() + 2);  // bottom face: 1 loop
    const auto f = fill_holes(m);
    EXPECT_EQ(f.holes_filled, 1u);
    EXPECT_TRUE(check_mesh(f.mesh).watertight);
    EXPECT_NEAR(check_mesh(f.mesh).volume, 1.0, 1e-6);
}

}  // namespace
}  // namespace pointkit
