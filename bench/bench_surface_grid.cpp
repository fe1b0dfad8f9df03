// SPDX-License-Identifier: BSD-3-Clause
// Grid projection on the fused Stanford bunny scans at 3 mm voxels (about 9k points), 3 mm
// cells, padding 3: pointkit::grid_projection against pcl::GridProjection (single-threaded).
// Open3D has no grid projection.

#include <memory>
#include <vector>

#include <fmt/core.h>

#include "../tests/support/fused_bunny.hpp"
#include "../tests/support/grid_projection_case.hpp"
#include "bench_common.hpp"
#include "pointkit/surface/grid_projection.hpp"
#include "pointkit/surface/mesh_check.hpp"

namespace pointkit::bench {

namespace {

constexpr const char* kScans = "stanford-bunny-scans/bun.conf";

void add_cases(const Context& ctx, std::vector<Case>& cases) {
    if (!ctx.has_data(kScans)) return;
    auto cloud = std::make_shared<PointCloud>(testing::fused_bunny(
        ctx.data("stanford-bunny-scans"), testing::kGridCaseVoxel, 16, ctx.threads));
    const GridProjectionParams gp{.resolution = testing::kGridCaseResolution,
                                  .padding_size = testing::kGridCasePadding,
                                  .max_binary_search_level = testing::kGridCaseMaxBinarySearchLevel,
                                  .threads = ctx.threads};
    Case c{"grid projection 3 mm padding 3",
           fmt::format("fused bunny scans 3 mm {}k", cloud->size() / 1000),
           {},
           {},
           {}};
    auto pk_out = std::make_shared<GridProjectionResult>();
    c.pointkit = Impl{{},
                      [=] { *pk_out = grid_projection(*cloud, gp); },
                      [=] {
                          const auto chk = check_mesh(pk_out->mesh);
                          return fmt::format("{} quads, {}", pk_out->quads.size(),
                                             chk.oriented ? "oriented" : "NOT oriented");
                      }};
    auto pcl_out = std::make_shared<testing::PclGridMesh>();
    c.pcl = Impl{{},
                 [=] { *pcl_out = testing::pcl_grid_projection(*cloud); },
                 [=] { return fmt::format("{} quads", pcl_out->quads); }};
    cases.push_back(std::move(c));
}

const Registrar kRegistrar("grid", add_cases);

}  // namespace

}  // namespace pointkit::bench
