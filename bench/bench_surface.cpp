// SPDX-License-Identifier: BSD-3-Clause
// Surface reconstruction rows: screened Poisson at depth 8 on the fused Stanford bunny scans
// (10 scans in the common frame from bun.conf, per-scan normals, 1 mm voxels: about 79k points),
// pointkit::reconstruct_poisson against pcl::Poisson and Open3D's CreateFromPointCloudPoisson
// (both Kazhdan's PoissonRecon), same depth, point weight 4, scale 1.1, thread count.

#include <memory>

#include <fmt/core.h>
#include <open3d/geometry/TriangleMesh.h>
#include <pcl/PolygonMesh.h>
#include <pcl/surface/poisson.h>

#include "../tests/support/fused_bunny.hpp"
#include "bench_common.hpp"
#include "oracle_convert.hpp"
#include "pointkit/surface/mesh_check.hpp"
#include "pointkit/surface/mesh_distance.hpp"
#include "pointkit/surface/poisson.hpp"

namespace pointkit::bench {

namespace {

constexpr const char* kScans = "stanford-bunny-scans/bun.conf";
constexpr int kDepth = 8;

void add_cases(const Context& ctx, std::vector<Case>& cases) {
    if (!ctx.has_data(kScans)) return;
    auto cloud = std::make_shared<PointCloud>(
        testing::fused_bunny(ctx.data("stanford-bunny-scans"), 0.001f, 16, ctx.threads));
    const int threads = ctx.threads;
    auto pcl_cloud = to_pcl_point_normal(*cloud);
    auto o3 = to_open3d(*cloud);

    for (const float trim : {0.0f, 0.01f}) {
        Case c{trim > 0.0f ? fmt::format("Poisson depth {} + trim 1% + fill", kDepth)
                           : fmt::format("Poisson depth {}", kDepth),
               fmt::format("fused bunny scans 1 mm {}k", cloud->size() / 1000),
               {},
               {},
               {}};
        auto pk_out = std::make_shared<PoissonResult>();
        c.pointkit = Impl{
            {},
            [=] {
                *pk_out = reconstruct_poisson(
                    *cloud, {.depth = kDepth, .trim_quantile = trim, .threads = threads});
            },
            [=] {
                const auto chk = check_mesh(pk_out->mesh);
                const auto d = nearest_distances(pk_out->mesh.vertices, cloud->positions, threads);
                return fmt::format("{} triangles, {}, mean v->p {:.3f} mm",
                                   pk_out->mesh.triangles.size(),
                                   chk.watertight ? "watertight" : "NOT watertight", d.mean * 1e3);
            }};
        if (trim == 0.0f) {
            auto pcl_out = std::make_shared<pcl::PolygonMesh>();
            c.pcl = Impl{{},
                         [=] {
                             pcl::Poisson<pcl::PointNormal> p;
                             p.setDepth(kDepth);
                             p.setPointWeight(4.0f);
                             p.setScale(1.1f);
                             p.setThreads(threads);
                             p.setInputCloud(pcl_cloud);
                             p.reconstruct(*pcl_out);
                         },
                         [=] { return fmt::format("{} triangles", pcl_out->polygons.size()); }};
            auto o3_out = std::make_shared<std::shared_ptr<open3d::geometry::TriangleMesh>>();
            c.open3d = Impl{{},
                            [=] {
                                auto r =
                                    open3d::geometry::TriangleMesh::CreateFromPointCloudPoisson(
                                        *o3, kDepth, 0.0f, 1.1f, false, threads);
                                *o3_out = std::get<0>(r);
                            },
                            [=] {
                                std::vector<Eigen::Vector3f> v;
                                for (const auto& p : (*o3_out)->vertices_)
                                    v.push_back(p.cast<float>());
                                const auto d = nearest_distances(v, cloud->positions, threads);
                                return fmt::format("{} triangles, mean v->p {:.3f} mm",
                                                   (*o3_out)->triangles_.size(), d.mean * 1e3);
                            }};
        }
        cases.push_back(std::move(c));
    }
}

const Registrar kRegistrar("surface", add_cases);

}  // namespace

}  // namespace pointkit::bench
