// SPDX-License-Identifier: BSD-3-Clause
// Greedy projection triangulation on the fused Stanford bunny scans (10 scans in the common
// frame from bun.conf, per-scan normals, 1 mm voxels: about 79k points) with search radius 5 mm,
// mu 2.5, 100 neighbours, 45/10/120 degrees: pointkit::greedy_triangulation against
// pcl::GreedyProjectionTriangulation (single-threaded; its k-d tree build is timed, as
// pointkit's neighbour search is). Open3D has no greedy triangulation.

#include <memory>
#include <numbers>
#include <vector>

#include <fmt/core.h>
#include <pcl/Vertices.h>
#include <pcl/search/kdtree.h>
#include <pcl/surface/gp3.h>

#include "../tests/support/fused_bunny.hpp"
#include "bench_common.hpp"
#include "oracle_convert.hpp"
#include "pointkit/surface/greedy_triangulation.hpp"
#include "pointkit/surface/mesh_check.hpp"

namespace pointkit::bench {

namespace {

constexpr const char* kScans = "stanford-bunny-scans/bun.conf";

void add_cases(const Context& ctx, std::vector<Case>& cases) {
    if (!ctx.has_data(kScans)) return;
    auto cloud = std::make_shared<PointCloud>(
        testing::fused_bunny(ctx.data("stanford-bunny-scans"), 0.001f, 16, ctx.threads));
    auto pcl_cloud = to_pcl_point_normal(*cloud);
    const GreedyTriangulationParams gp{.search_radius = 0.005f,
                                       .mu = 2.5f,
                                       .max_nearest_neighbors = 100,
                                       .max_surface_angle = std::numbers::pi_v<float> / 4,
                                       .min_angle = std::numbers::pi_v<float> / 18,
                                       .max_angle = 2 * std::numbers::pi_v<float> / 3,
                                       .threads = ctx.threads};
    Case c{"greedy projection r 5 mm mu 2.5 k 100",
           fmt::format("fused bunny scans 1 mm {}k", cloud->size() / 1000),
           {},
           {},
           {}};
    auto pk_out = std::make_shared<GreedyTriangulationResult>();
    c.pointkit = Impl{{},
                      [=] { *pk_out = greedy_triangulation(*cloud, gp); },
                      [=] {
                          const auto chk = check_mesh(pk_out->mesh);
                          return fmt::format("{} triangles, {}", pk_out->mesh.triangles.size(),
                                             chk.oriented ? "oriented" : "NOT oriented");
                      }};
    auto pcl_out = std::make_shared<std::vector<pcl::Vertices>>();
    c.pcl = Impl{{},
                 [=] {
                     pcl::search::KdTree<pcl::PointNormal>::Ptr tree(
                         new pcl::search::KdTree<pcl::PointNormal>);
                     tree->setInputCloud(pcl_cloud);
                     pcl::GreedyProjectionTriangulation<pcl::PointNormal> g;
                     g.setSearchRadius(gp.search_radius);
                     g.setMu(gp.mu);
                     g.setMaximumNearestNeighbors(gp.max_nearest_neighbors);
                     g.setMaximumSurfaceAngle(gp.max_surface_angle);
                     g.setMinimumAngle(gp.min_angle);
                     g.setMaximumAngle(gp.max_angle);
                     g.setNormalConsistency(false);
                     g.setConsistentVertexOrdering(true);
                     g.setInputCloud(pcl_cloud);
                     g.setSearchMethod(tree);
                     g.reconstruct(*pcl_out);
                 },
                 [=] { return fmt::format("{} triangles", pcl_out->size()); }};
    cases.push_back(std::move(c));
}

const Registrar kRegistrar("greedy", add_cases);

}  // namespace

}  // namespace pointkit::bench
