// SPDX-License-Identifier: BSD-3-Clause
// pointkit::reconstruct_poisson against Open3D's TriangleMesh::CreateFromPointCloudPoisson
// (Kazhdan's PoissonRecon) on the fused Stanford bunny scans (79k points, 1 mm voxels) at depth
// 8: the pointkit mesh is watertight, edge-manifold and consistently oriented, and its mean
// distance mesh vertices -> input points is within 10% of Open3D's. Meshes written as binary
// PLY and STL read back identically and load in Open3D's readers.
#include <gtest/gtest.h>

#include <chrono>
#include <cstdio>
#include <filesystem>
#include <memory>

#include <open3d/geometry/PointCloud.h>
#include <open3d/geometry/TriangleMesh.h>
#include <open3d/io/TriangleMeshIO.h>

#include "fused_bunny.hpp"
#include "pointkit/io/point_cloud_io.hpp"
#include "pointkit/surface/mesh_check.hpp"
#include "pointkit/surface/mesh_distance.hpp"
#include "pointkit/surface/poisson.hpp"
#include "test_data.hpp"

namespace pk = pointkit;

namespace {

constexpr const char* kScans = "stanford-bunny-scans/bun.conf";
constexpr double kMaxChamferRatio = 1.10;

const pk::PointCloud& bunny() {
    static const pk::PointCloud cloud =
        pk::testing::fused_bunny(pk::testing::data_path("stanford-bunny-scans"));
    return cloud;
}

double seconds_since(std::chrono::steady_clock::time_point t0) {
    return std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
}

pk::Mesh from_open3d(const open3d::geometry::TriangleMesh& m) {
    pk::Mesh out;
    for (const auto& v : m.vertices_) out.vertices.push_back(v.cast<float>());
    for (const auto& t : m.triangles_) out.triangles.emplace_back(t.x(), t.y(), t.z());
    return out;
}

TEST(SurfaceParity, PoissonDepth8MatchesOpen3dOnTheFusedBunny) {
    POINTKIT_REQUIRE_DATA(kScans);
    const pk::PointCloud& cloud = bunny();
    ASSERT_GT(cloud.size(), 70000u);
    ASSERT_LT(cloud.size(), 90000u);

    auto t0 = std::chrono::steady_clock::now();
    const pk::PoissonResult pkr =
        pk::reconstruct_poisson(cloud, {.depth = 8, .trim_quantile = 0.01f, .threads = 2});
    const double t_pk = seconds_since(t0);
    const pk::MeshCheckResult check = pk::check_mesh(pkr.mesh);
    EXPECT_TRUE(check.edge_manifold);
    EXPECT_TRUE(check.closed) << check.boundary_edges << " boundary edges";
    EXPECT_TRUE(check.oriented) << check.inconsistent_edges << " inconsistent edges";
    EXPECT_TRUE(check.watertight);
    EXPECT_GT(check.volume, 0.0);

    open3d::geometry::PointCloud o3;
    for (std::size_t i = 0; i < cloud.size(); ++i) {
        o3.points_.push_back(cloud.positions[i].cast<double>());
        o3.normals_.push_back(cloud.normals[i].cast<double>());
    }
    t0 = std::chrono::steady_clock::now();
    auto [o3_mesh, o3_density] =
        open3d::geometry::TriangleMesh::CreateFromPointCloudPoisson(o3, 8, 0.0f, 1.1f, false, 2);
    const double t_o3 = seconds_since(t0);
    const pk::Mesh o3m = from_open3d(*o3_mesh);

    const auto d_pk = pk::nearest_distances(pkr.mesh.vertices, cloud.positions, 2);
    const auto d_o3 = pk::nearest_distances(o3m.vertices, cloud.positions, 2);
    const auto back_pk = pk::nearest_distances(cloud.positions, pkr.mesh.vertices, 2);
    const auto back_o3 = pk::nearest_distances(cloud.positions, o3m.vertices, 2);
    std::printf(
        "bunny %zu points: pointkit %.2f s %zu triangles (trimmed %zu, holes filled %zu, left "
        "%zu), mean vertex->point %.3f mm, point->vertex %.3f mm | Open3D %.2f s %zu triangles, "
        "%.3f mm, %.3f mm\n",
        cloud.size(), t_pk, pkr.mesh.triangles.size(), pkr.trimmed_triangles, pkr.holes_filled,
        pkr.holes_left_open, d_pk.mean * 1e3, back_pk.mean * 1e3, t_o3, o3m.triangles.size(),
        d_o3.mean * 1e3, back_o3.mean * 1e3);
    EXPECT_LE(d_pk.mean, kMaxChamferRatio * d_o3.mean);
    const double chamfer_pk = 0.5 * (d_pk.mean + back_pk.mean);
    const double chamfer_o3 = 0.5 * (d_o3.mean + back_o3.mean);
    EXPECT_LE(chamfer_pk, kMaxChamferRatio * chamfer_o3);
}

TEST(SurfaceParity, WrittenMeshesReadBackAndLoadInOpen3d) {
    POINTKIT_REQUIRE_DATA(kScans);
    const pk::PoissonResult r = pk::reconstruct_poisson(bunny(), {.depth = 6, .threads = 2});
    const auto dir = pk::testing::temp_dir("surface-parity");
    for (const char* ext : {".ply", ".stl"}) {
        const auto path = dir / (std::string("bunny") + ext);
        pk::write_mesh(path, r.mesh);
        const pk::Mesh back = pk::read_mesh(path);
        ASSERT_EQ(back.triangles.size(), r.mesh.triangles.size()) << ext;
        ASSERT_EQ(back.vertices.size(), r.mesh.vertices.size()) << ext;
        // STL stores corners, not indices: its reader numbers vertices in order of appearance,
        // so compare every triangle's corner positions (PLY keeps the indices as well).
        for (std::size_t t = 0; t < back.triangles.size(); ++t)
            for (int c = 0; c < 3; ++c)
                ASSERT_EQ(back.vertices[static_cast<std::size_t>(back.triangles[t][c])],
                          r.mesh.vertices[static_cast<std::size_t>(r.mesh.triangles[t][c])])
                    << ext << " triangle " << t;
        if (std::string(ext) == ".ply") {
            EXPECT_EQ(back.vertices, r.mesh.vertices);
            EXPECT_EQ(back.triangles, r.mesh.triangles);
        }
        open3d::geometry::TriangleMesh o3;
        ASSERT_TRUE(open3d::io::ReadTriangleMesh(path.string(), o3)) << ext;
        EXPECT_EQ(o3.triangles_.size(), r.mesh.triangles.size()) << ext;
        // Open3D merges STL vertices only on request; compare positions per triangle corner.
        for (std::size_t t = 0; t < o3.triangles_.size(); t += 97)
            for (int c = 0; c < 3; ++c)
                EXPECT_EQ(o3.vertices_[static_cast<std::size_t>(o3.triangles_[t][c])].cast<float>(),
                          r.mesh.vertices[static_cast<std::size_t>(r.mesh.triangles[t][c])])
                    << ext << " triangle " << t;
    }
}

}  // namespace
