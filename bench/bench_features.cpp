// SPDX-License-Identifier: BSD-3-Clause
// Local descriptor rows: FPFH on the milk scene down-sampled at 5 mm (issue 4's setting: normals
// 25 mm, FPFH 30 mm), every point a key point, search tree built inside the timed region for all
// three (PCL's FPFHEstimationOMP and Open3D's ComputeFPFHFeature build theirs internally).

#include <cmath>
#include <memory>

#include <fmt/core.h>
#include <open3d/pipelines/registration/Feature.h>
#include <pcl/features/fpfh_omp.h>
#include <pcl/features/pfh.h>

#include "bench_common.hpp"
#include "oracle_convert.hpp"
#include "pointkit/features/fpfh.hpp"
#include "pointkit/features/normals.hpp"
#include "pointkit/features/pfh.hpp"
#include "pointkit/filters/voxel_grid.hpp"
#include "pointkit/io/point_cloud_io.hpp"
#include "pointkit/search/kdtree.hpp"

namespace pointkit::bench {

namespace {

constexpr const char* kMilkScene =
    "pcl-tutorials/correspondence_grouping/milk_cartoon_all_small_clorox.pcd";

void add_cases(const Context& ctx, std::vector<Case>& cases) {
    if (!ctx.has_data(kMilkScene)) return;
    const PointCloud scene = read_point_cloud(ctx.data(kMilkScene));
    auto cloud = std::make_shared<PointCloud>(
        voxel_grid(scene, {.leaf_size = Eigen::Vector3f::Constant(0.005f)}));
    // Normals once, shared by all three so they describe the same surface.
    *cloud = with_normals(*cloud, {.radius = 0.025f});
    const int threads = ctx.threads;
    constexpr float kRadius = 0.03f;

    auto pcl_xyz = to_pcl_xyz(*cloud);
    auto pcl_normals = std::make_shared<pcl::PointCloud<pcl::Normal>>();
    pcl_normals->resize(cloud->size());
    for (std::size_t i = 0; i < cloud->size(); ++i) {
        (*pcl_normals)[i].normal_x = cloud->normals[i].x();
        (*pcl_normals)[i].normal_y = cloud->normals[i].y();
        (*pcl_normals)[i].normal_z = cloud->normals[i].z();
        (*pcl_normals)[i].curvature = cloud->curvatures[i];
    }
    // Open3D gets the points with a finite normal (it has no invalid rows).
    auto o3 = std::make_shared<open3d::geometry::PointCloud>();
    for (std::size_t i = 0; i < cloud->size(); ++i) {
        if (!is_finite(cloud->normals[i])) continue;
        o3->points_.push_back(cloud->positions[i].cast<double>());
        o3->normals_.push_back(cloud->normals[i].cast<double>());
    }

    Case c{fmt::format("FPFH r={} m (incl. tree)", kRadius),
           fmt::format("milk scene 5 mm {}k", cloud->size() / 1000),
           {},
           {},
           {}};
    auto pk_out = std::make_shared<DescriptorResult>();
    auto pcl_out = std::make_shared<pcl::PointCloud<pcl::FPFHSignature33>>();
    auto o3_out = std::make_shared<std::shared_ptr<open3d::pipelines::registration::Feature>>();
    c.pointkit = Impl{
        {},
        [=] {
            const KdTree tree(*cloud);
            *pk_out = compute_fpfh(*cloud, tree, {.radius = kRadius, .threads = threads});
        },
        [=] {
            return fmt::format("{} rows, {} invalid", pk_out->descriptors.rows(), pk_out->invalid);
        }};
    c.pcl = Impl{{},
                 [=] {
                     pcl::FPFHEstimationOMP<pcl::PointXYZ, pcl::Normal, pcl::FPFHSignature33> fe(
                         static_cast<unsigned>(threads));
                     fe.setInputCloud(pcl_xyz);
                     fe.setInputNormals(pcl_normals);
                     fe.setSearchMethod(std::make_shared<pcl::search::KdTree<pcl::PointXYZ>>());
                     fe.setRadiusSearch(kRadius);
                     fe.compute(*pcl_out);
                 },
                 [=] { return fmt::format("{} rows", pcl_out->size()); }};
    c.open3d = Impl{{},
                    [=] {
                        *o3_out = open3d::pipelines::registration::ComputeFPFHFeature(
                            *o3, open3d::geometry::KDTreeSearchParamRadius(kRadius));
                    },
                    [=] { return fmt::format("{} rows", (*o3_out)->Num()); }};
    cases.push_back(std::move(c));

    // PFH (all pairs of each neighbourhood, O(k^2)): a smaller radius on the same cloud. PCL's
    // PFHEstimation is single-threaded: compare the --threads 1 run for equal resources.
    constexpr float kPfhRadius = 0.015f;
    Case p{fmt::format("PFH r={} m (incl. tree)", kPfhRadius),
           fmt::format("milk scene 5 mm {}k", cloud->size() / 1000),
           {},
           {},
           {}};
    auto pk_pfh = std::make_shared<DescriptorResult>();
    auto pcl_pfh = std::make_shared<pcl::PointCloud<pcl::PFHSignature125>>();
    p.pointkit = Impl{
        {},
        [=] {
            const KdTree tree(*cloud);
            *pk_pfh = compute_pfh(*cloud, tree, {.radius = kPfhRadius, .threads = threads});
        },
        [=] {
            return fmt::format("{} rows, {} invalid", pk_pfh->descriptors.rows(), pk_pfh->invalid);
        }};
    p.pcl = Impl{{},
                 [=] {
                     pcl::PFHEstimation<pcl::PointXYZ, pcl::Normal, pcl::PFHSignature125> pe;
                     pe.setInputCloud(pcl_xyz);
                     pe.setInputNormals(pcl_normals);
                     pe.setSearchMethod(std::make_shared<pcl::search::KdTree<pcl::PointXYZ>>());
                     pe.setRadiusSearch(kPfhRadius);
                     pe.compute(*pcl_pfh);
                 },
                 [=] { return fmt::format("{} rows", pcl_pfh->size()); }};
    cases.push_back(std::move(p));
}

const Registrar kRegistrar("features", add_cases);

}  // namespace

}  // namespace pointkit::bench
