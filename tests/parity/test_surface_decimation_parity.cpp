// SPDX-License-Identifier: BSD-3-Clause
// pointkit::decimate_quadric against Open3D's TriangleMesh::SimplifyQuadricDecimation on the
// Poisson bunny (Open3D's Poisson mesh of the fused Stanford bunny scans at depth 8, about 297k
// triangles) decimated to 10%: the same triangle count as Open3D's, Chamfer and Hausdorff
// distances to the original (both meshes sampled every 0.5 mm) within 10% / 50% of Open3D's,
// and no new non-manifold edge, boundary edge or inconsistent edge.
#include <gtest/gtest.h>

#include <chrono>
#include <cstdio>
#include <limits>

#include "decimation_case.hpp"
#include "fused_bunny.hpp"
#include "pointkit/surface/mesh_check.hpp"
#include "pointkit/surface/mesh_distance.hpp"
#include "pointkit/surface/quadric_decimation.hpp"
#include "test_data.hpp"

namespace pk = pointkit;

namespace {

constexpr const char* kScans = "stanford-bunny-scans/bun.conf";
constexpr double kMaxChamferRatio = 1.10;    // pointkit / Open3D
constexpr double kMaxHausdorffRatio = 1.50;  // pointkit / Open3D
constexpr double kSampleSpacing = 0.0005;    // [m]

double seconds_since(std::chrono::steady_clock::time_point t0) {
    return std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
}

TEST(SurfaceDecimationParity, MatchesOpen3dOnThePoissonBunny) {
    POINTKIT_REQUIRE_DATA(kScans);
    const pk::PointCloud cloud =
        pk::testing::fused_bunny(pk::testing::data_path("stanford-bunny-scans"));
    const pk::Mesh in = pk::testing::open3d_poisson_mesh(cloud, 2);
    ASSERT_GT(in.triangles.size(), 250000u);
    const std::size_t target = pk::testing::decimation_case_target(in);

    auto t0 = std::chrono::steady_clock::now();
    const pk::QuadricDecimationResult r = pk::decimate_quadric(in, {.target_triangles = target});
    const double t_pk = seconds_since(t0);
    const auto o3_in = pk::testing::to_open3d(in);
    t0 = std::chrono::steady_clock::now();
    const auto o3_out = o3_in->SimplifyQuadricDecimation(
        static_cast<int>(target), std::numeric_limits<double>::infinity(), 1.0);
    const double t_o3 = seconds_since(t0);
    const pk::Mesh o3 = pk::testing::from_open3d(*o3_out);

    const pk::MeshCheckResult c_in = pk::check_mesh(in);
    const pk::MeshCheckResult c_pk = pk::check_mesh(r.mesh);
    const pk::MeshCheckResult c_o3 = pk::check_mesh(o3);
    const pk::MeshDistanceParams dp{.sample_spacing = kSampleSpacing, .threads = 2};
    const pk::ChamferResult d_pk = pk::chamfer_distance(r.mesh, in, dp);
    const pk::ChamferResult d_o3 = pk::chamfer_distance(o3, in, dp);
    std::printf(
        "Poisson bunny %zu triangles (%zu non-manifold, %zu boundary, %zu inconsistent edges) -> "
        "target %zu: pointkit %.3f s %zu triangles (%zu collapses, refused %zu topology %zu "
        "flip), Chamfer %.4f mm Hausdorff %.4f mm, %zu non-manifold %zu boundary %zu "
        "inconsistent edges %zu non-manifold vertices; Open3D %.3f s %zu triangles, Chamfer "
        "%.4f mm Hausdorff %.4f mm, %zu non-manifold %zu boundary %zu inconsistent edges %zu "
        "non-manifold vertices\n",
        in.triangles.size(), c_in.non_manifold_edges, c_in.boundary_edges, c_in.inconsistent_edges,
        target, t_pk, r.mesh.triangles.size(), r.collapses, r.refused_topology, r.refused_flip,
        d_pk.chamfer * 1e3, d_pk.hausdorff * 1e3, c_pk.non_manifold_edges, c_pk.boundary_edges,
        c_pk.inconsistent_edges, c_pk.non_manifold_vertices, t_o3, o3.triangles.size(),
        d_o3.chamfer * 1e3, d_o3.hausdorff * 1e3, c_o3.non_manifold_edges, c_o3.boundary_edges,
        c_o3.inconsistent_edges, c_o3.non_manifold_vertices);
    EXPECT_EQ(r.mesh.triangles.size(), o3.triangles.size());
    EXPECT_LE(r.mesh.triangles.size(), target);
    EXPECT_LE(d_pk.chamfer, kMaxChamferRatio * d_o3.chamfer);
    EXPECT_LE(d_pk.hausdorff, kMaxHausdorffRatio * d_o3.hausdorff);
    EXPECT_LE(c_pk.non_manifold_edges, c_in.non_manifold_edges);
    EXPECT_LE(c_pk.boundary_edges, c_in.boundary_edges);
    EXPECT_LE(c_pk.inconsistent_edges, c_in.inconsistent_edges);
    EXPECT_LE(c_pk.non_manifold_vertices, c_in.non_manifold_vertices);
}

}  // namespace
