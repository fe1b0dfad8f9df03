// SPDX-License-Identifier: BSD-3-Clause
// Quadric decimation of the Poisson bunny (Open3D's Poisson mesh of the fused Stanford bunny
// scans at depth 8, about 297k triangles) to 10%: pointkit::decimate_quadric against Open3D's
// SimplifyQuadricDecimation and PCL's MeshQuadricDecimationVTK (VTK's vtkQuadricDecimation,
// target reduction 0.9; its count is approximate), all sequential.

#include <limits>
#include <memory>
#include <vector>

#include <fmt/core.h>
#include <pcl/PolygonMesh.h>
#include <pcl/conversions.h>
#include <pcl/point_types.h>
#include <pcl/surface/vtk_smoothing/vtk_mesh_quadric_decimation.h>

#include "../tests/support/decimation_case.hpp"
#include "../tests/support/fused_bunny.hpp"
#include "bench_common.hpp"
#include "pointkit/surface/mesh_check.hpp"
#include "pointkit/surface/quadric_decimation.hpp"

namespace pointkit::bench {

namespace {

constexpr const char* kScans = "stanford-bunny-scans/bun.conf";

void add_cases(const Context& ctx, std::vector<Case>& cases) {
    if (!ctx.has_data(kScans)) return;
    const PointCloud cloud =
        testing::fused_bunny(ctx.data("stanford-bunny-scans"), 0.001f, 16, ctx.threads);
    auto mesh = std::make_shared<Mesh>(testing::open3d_poisson_mesh(cloud, ctx.threads));
    const std::size_t target = testing::decimation_case_target(*mesh);
    auto o3_mesh = testing::to_open3d(*mesh);
    Case c{"quadric decimation to 10%",
           fmt::format("Poisson bunny {}k triangles", mesh->triangles.size() / 1000),
           {},
           {},
           {}};
    auto pk_out = std::make_shared<QuadricDecimationResult>();
    c.pointkit = Impl{{},
                      [=] { *pk_out = decimate_quadric(*mesh, {.target_triangles = target}); },
                      [=] {
                          const auto chk = check_mesh(pk_out->mesh);
                          return fmt::format("{} triangles, {}", pk_out->mesh.triangles.size(),
                                             chk.edge_manifold ? "manifold" : "NOT manifold");
                      }};
    auto o3_out = std::make_shared<std::shared_ptr<open3d::geometry::TriangleMesh>>();
    c.open3d = Impl{{},
                    [=] {
                        *o3_out = o3_mesh->SimplifyQuadricDecimation(
                            static_cast<int>(target), std::numeric_limits<double>::infinity(), 1.0);
                    },
                    [=] {
                        const auto chk = check_mesh(testing::from_open3d(**o3_out));
                        return fmt::format("{} triangles, {}", (*o3_out)->triangles_.size(),
                                           chk.edge_manifold ? "manifold" : "NOT manifold");
                    }};
    auto pcl_in = std::make_shared<pcl::PolygonMesh>();
    {
        pcl::PointCloud<pcl::PointXYZ> pts;
        for (const auto& v : mesh->vertices) pts.emplace_back(v.x(), v.y(), v.z());
        pcl::toPCLPointCloud2(pts, pcl_in->cloud);
        for (const auto& t : mesh->triangles) {
            pcl::Vertices pv;
            pv.vertices = {static_cast<pcl::index_t>(t[0]), static_cast<pcl::index_t>(t[1]),
                           static_cast<pcl::index_t>(t[2])};
            pcl_in->polygons.push_back(pv);
        }
    }
    auto pcl_out = std::make_shared<pcl::PolygonMesh>();
    c.pcl = Impl{
        {},
        [=] {
            pcl::MeshQuadricDecimationVTK dec;
            dec.setInputMesh(pcl_in);
            dec.setTargetReductionFactor(static_cast<float>(1.0 - testing::kDecimationCaseRatio));
            dec.process(*pcl_out);
        },
        [=] { return fmt::format("{} triangles", pcl_out->polygons.size()); }};
    cases.push_back(std::move(c));
}

const Registrar kRegistrar("decimate", add_cases);

}  // namespace

}  // namespace pointkit::bench
