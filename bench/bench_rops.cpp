// SPDX-License-Identifier: BSD-3-Clause
// RoPS on PCL's RoPS tutorial scan (32k vertices, 57.6k triangles, its 1000 key points, support
// radius 0.0285 m, 5 bins, 3 rotations) against pcl::ROPSEstimation (single-threaded in PCL:
// compare the --threads 1 run for equal resources). Open3D has no RoPS.

#include <fstream>
#include <memory>

#include <fmt/core.h>
#include <pcl/features/rops_estimation.h>
#include <pcl/search/kdtree.h>

#include "bench_common.hpp"
#include "pointkit/features/rops.hpp"
#include "pointkit/io/point_cloud_io.hpp"
#include "pointkit/search/kdtree.hpp"

namespace pointkit::bench {

namespace {

void add_cases(const Context& ctx, std::vector<Case>& cases) {
    constexpr const char* kPoints = "pcl-tutorials/rops/points.pcd";
    if (!ctx.has_data(kPoints)) return;
    auto mesh = std::make_shared<Mesh>();
    mesh->vertices = read_point_cloud(ctx.data(kPoints)).positions;
    auto triangles = std::make_shared<std::vector<pcl::Vertices>>();
    std::ifstream tri(ctx.data("pcl-tutorials/rops/triangles.txt"));
    int a = 0, b = 0, c = 0;
    while (tri >> a >> b >> c) {  // 1-based in the file
        mesh->triangles.emplace_back(a - 1, b - 1, c - 1);
        pcl::Vertices v;
        v.vertices = {static_cast<pcl::index_t>(a - 1), static_cast<pcl::index_t>(b - 1),
                      static_cast<pcl::index_t>(c - 1)};
        triangles->push_back(v);
    }
    auto queries = std::make_shared<std::vector<int>>();
    auto pcl_indices = std::make_shared<pcl::Indices>();
    std::ifstream idx(ctx.data("pcl-tutorials/rops/indices.txt"));
    for (int i = 0; idx >> i;) {
        queries->push_back(i);
        pcl_indices->push_back(i);
    }
    auto pcl_cloud = std::make_shared<pcl::PointCloud<pcl::PointXYZ>>();
    for (const auto& v : mesh->vertices) pcl_cloud->push_back({v.x(), v.y(), v.z()});
    constexpr float kRadius = 0.0285f;
    const int threads = ctx.threads;

    Case cs{fmt::format("RoPS r={} m, {} key points (incl. tree)", kRadius, queries->size()),
            fmt::format("rops tutorial {}k vertices", mesh->vertices.size() / 1000),
            {},
            {},
            {}};
    auto pk_out = std::make_shared<DescriptorResult>();
    auto pcl_out = std::make_shared<pcl::PointCloud<pcl::Histogram<135>>>();
    cs.pointkit = Impl{
        {},
        [=] {
            const KdTree tree(mesh->vertices);
            *pk_out = compute_rops(*mesh, tree, {.support_radius = kRadius, .threads = threads},
                                   *queries);
        },
        [=] {
            return fmt::format("{} rows, {} invalid", pk_out->descriptors.rows(), pk_out->invalid);
        }};
    cs.pcl = Impl{{},
                  [=] {
                      pcl::ROPSEstimation<pcl::PointXYZ, pcl::Histogram<135>> est;
                      est.setInputCloud(pcl_cloud);
                      est.setSearchSurface(pcl_cloud);
                      est.setIndices(pcl_indices);
                      est.setSearchMethod(std::make_shared<pcl::search::KdTree<pcl::PointXYZ>>());
                      est.setRadiusSearch(kRadius);
                      est.setSupportRadius(kRadius);
                      est.setTriangles(*triangles);
                      est.setNumberOfPartitionBins(5);
                      est.setNumberOfRotations(3);
                      est.compute(*pcl_out);
                  },
                  [=] { return fmt::format("{} rows", pcl_out->size()); }};
    cases.push_back(std::move(cs));
}

const Registrar kRegistrar("rops", add_cases);

}  // namespace

}  // namespace pointkit::bench
