// SPDX-License-Identifier: BSD-3-Clause
// pointkit::grid_projection against pcl::GridProjection on the fused Stanford bunny scans
// (per-scan PCA normals, 3 mm voxels) at 3 mm cells, padding 3: the quad count is within 0.5% of
// PCL's, almost every PCL vertex has a pointkit vertex within 1 µm (the rest within a cell) and
// almost every PCL quad is a pointkit quad; oriented, pointkit's mesh is edge-manifold and
// consistently oriented after removing under 3% of the quads.
#include <gtest/gtest.h>

#include <algorithm>
#include <array>
#include <cmath>
#include <cstdio>
#include <ctime>
#include <vector>

#include "fused_bunny.hpp"
#include "grid_projection_case.hpp"
#include "pointkit/search/kdtree.hpp"
#include "pointkit/surface/grid_projection.hpp"
#include "pointkit/surface/mesh_check.hpp"
#include "test_data.hpp"

namespace pk = pointkit;

namespace {

constexpr const char* kScans = "stanford-bunny-scans/bun.conf";
constexpr float kVoxel = pk::testing::kGridCaseVoxel;
constexpr double kResolution = pk::testing::kGridCaseResolution;
constexpr int kPadding = pk::testing::kGridCasePadding;
constexpr double kMaxCountDeviation = 0.005;  // quads, relative to PCL's
constexpr float kSameVertex = 1e-6f;          // [m]
constexpr double kMinSameVertices = 0.99;     // PCL vertices with a pointkit vertex within 1 µm
constexpr double kMinSameQuads = 0.99;        // PCL quads whose four vertices are a pointkit quad
constexpr double kMaxRemoved = 0.03;          // quads removed to make the mesh manifold, oriented

double seconds_since(std::clock_t t0) {
    return static_cast<double>(std::clock() - t0) / CLOCKS_PER_SEC;  // CPU time (noisy machine)
}

TEST(SurfaceGridParity, MatchesPclOnTheFusedBunny) {
    POINTKIT_REQUIRE_DATA(kScans);
    const pk::PointCloud cloud =
        pk::testing::fused_bunny(pk::testing::data_path("stanford-bunny-scans"), kVoxel);
    ASSERT_GT(cloud.size(), 5000u);

    auto t0 = std::clock();
    const pk::GridProjectionResult r = pk::grid_projection(
        cloud,
        {.resolution = kResolution, .padding_size = kPadding, .orient = false, .threads = 1});
    const double t_pk = seconds_since(t0);
    const pk::GridProjectionResult oriented =
        pk::grid_projection(cloud, {.resolution = kResolution, .padding_size = kPadding});
    t0 = std::clock();
    const pk::testing::PclGridMesh pcl_mesh = pk::testing::pcl_grid_projection(cloud);
    const double t_pcl = seconds_since(t0);
    ASSERT_GT(pcl_mesh.quads, 1000u);
    ASSERT_EQ(pcl_mesh.points.size(), 4 * pcl_mesh.quads);

    // PCL vertex -> nearest pointkit vertex.
    const pk::KdTree tree(std::span<const Eigen::Vector3f>(r.mesh.vertices));
    pk::Indices idx;
    std::vector<float> d2;
    std::vector<int> match(pcl_mesh.points.size(), -1);
    std::size_t same = 0;
    float worst = 0.0f;
    for (std::size_t i = 0; i < pcl_mesh.points.size(); ++i) {
        ASSERT_EQ(tree.knn(pcl_mesh.points[i], 1, idx, d2), 1);
        const float d = std::sqrt(d2[0]);
        worst = std::max(worst, d);
        if (d <= kSameVertex) {
            ++same;
            match[i] = idx[0];
        }
    }
    std::vector<std::array<int, 4>> mine;
    for (const auto& q : r.quads) {
        std::array<int, 4> k{q[0], q[1], q[2], q[3]};
        std::sort(k.begin(), k.end());
        mine.push_back(k);
    }
    std::sort(mine.begin(), mine.end());
    std::size_t same_quads = 0;
    for (std::size_t q = 0; q < pcl_mesh.quads; ++q) {
        std::array<int, 4> k{match[4 * q], match[4 * q + 1], match[4 * q + 2], match[4 * q + 3]};
        if (std::find(k.begin(), k.end(), -1) != k.end()) continue;
        std::sort(k.begin(), k.end());
        same_quads += std::binary_search(mine.begin(), mine.end(), k) ? 1 : 0;
    }
    const double n_pcl = static_cast<double>(pcl_mesh.quads);
    const double deviation = std::abs(static_cast<double>(r.quads.size()) - n_pcl) / n_pcl;
    const double same_fraction =
        static_cast<double>(same) / static_cast<double>(pcl_mesh.points.size());
    const double quad_fraction = static_cast<double>(same_quads) / n_pcl;
    const pk::MeshCheckResult raw = pk::check_mesh(r.mesh);
    const pk::MeshCheckResult chk = pk::check_mesh(oriented.mesh);
    std::printf(
        "bunny %zu points, %zu cells: pointkit %.3f s %zu quads %zu vertices (%zu flipped), PCL "
        "%.3f s %zu quads; count deviation %.3f%%, PCL vertices within 1 um %.3f%% (farthest "
        "%.3g m), PCL quads found %.3f%%; PCL's order: %zu inconsistent, %zu non-manifold "
        "edges; oriented: %zu quads (%zu removed, %zu flipped), %zu inconsistent, %zu "
        "non-manifold, %zu boundary edges\n",
        cloud.size(), r.cells, t_pk, r.quads.size(), r.mesh.vertices.size(), r.flipped, t_pcl,
        pcl_mesh.quads, 100 * deviation, 100 * same_fraction, static_cast<double>(worst),
        100 * quad_fraction, raw.inconsistent_edges, raw.non_manifold_edges, oriented.quads.size(),
        oriented.removed, oriented.flipped, chk.inconsistent_edges, chk.non_manifold_edges,
        chk.boundary_edges);
    EXPECT_LE(deviation, kMaxCountDeviation);
    EXPECT_GE(same_fraction, kMinSameVertices);
    EXPECT_LE(worst, static_cast<float>(kResolution));
    EXPECT_GE(quad_fraction, kMinSameQuads);
    EXPECT_TRUE(chk.oriented) << chk.inconsistent_edges << " inconsistent edges";
    EXPECT_TRUE(chk.edge_manifold) << chk.non_manifold_edges << " non-manifold edges";
    EXPECT_LE(static_cast<double>(oriented.removed), kMaxRemoved * n_pcl);
}

}  // namespace
