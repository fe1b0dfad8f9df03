// SPDX-License-Identifier: BSD-3-Clause
// Key-point rows on the milk scene down-sampled at 5 mm (issue 4's descriptor setting, ~66k
// points, normals 25 mm): uniform sampling 15 mm (the recognition tutorial's key points), ISS 3D
// (salient 30 mm, non-max 20 mm: 6 and 4 times the resolution) and Harris 3D (r 20 mm, refined
// corners, the given normals). Search trees are built inside the timed region for all (PCL and
// Open3D build theirs internally). PCL's UniformSampling is single-threaded; Open3D has ISS only.

#include <memory>

#include <fmt/core.h>
#include <open3d/geometry/Keypoint.h>
#include <pcl/filters/uniform_sampling.h>
#include <pcl/keypoints/harris_3d.h>
#include <pcl/keypoints/iss_3d.h>
#include <pcl/search/kdtree.h>

#include "bench_common.hpp"
#include "oracle_convert.hpp"
#include "pointkit/features/normals.hpp"
#include "pointkit/filters/voxel_grid.hpp"
#include "pointkit/io/point_cloud_io.hpp"
#include "pointkit/keypoints/harris_3d.hpp"
#include "pointkit/keypoints/iss.hpp"
#include "pointkit/keypoints/uniform_keypoints.hpp"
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
    *cloud = with_normals(*cloud, {.radius = 0.025f});
    const int threads = ctx.threads;
    const std::string dataset = fmt::format("milk scene 5 mm {}k", cloud->size() / 1000);
    auto pcl_xyz = to_pcl_xyz(*cloud);
    auto pcl_normals = std::make_shared<pcl::PointCloud<pcl::Normal>>();
    pcl_normals->resize(cloud->size());
    for (std::size_t i = 0; i < cloud->size(); ++i) {
        (*pcl_normals)[i].normal_x = cloud->normals[i].x();
        (*pcl_normals)[i].normal_y = cloud->normals[i].y();
        (*pcl_normals)[i].normal_z = cloud->normals[i].z();
        (*pcl_normals)[i].curvature = cloud->curvatures[i];
    }
    auto o3 = to_open3d(*cloud);

    {  // --- uniform sampling 15 mm -------------------------------------------------------
        constexpr float kLeaf = 0.015f;
        Case c{fmt::format("uniform key points {} m", kLeaf), dataset, {}, {}, {}};
        auto pk_out = std::make_shared<Indices>();
        auto pcl_out = std::make_shared<pcl::PointCloud<pcl::PointXYZ>>();
        c.pointkit = Impl{
            {},
            [=] { *pk_out = uniform_keypoints(*cloud, {.radius = kLeaf, .threads = threads}); },
            [=] { return fmt::format("{} key points", pk_out->size()); }};
        c.pcl = Impl{{},
                     [=] {
                         pcl::UniformSampling<pcl::PointXYZ> us;
                         us.setInputCloud(pcl_xyz);
                         us.setRadiusSearch(kLeaf);
                         us.filter(*pcl_out);
                     },
                     [=] { return fmt::format("{} key points", pcl_out->size()); }};
        cases.push_back(std::move(c));
    }
    {  // --- ISS 3D --------------------------------------------------------------------------
        constexpr float kSalient = 0.03f;
        constexpr float kNonMax = 0.02f;
        Case c{
            fmt::format("ISS 3D s={} nm={} (incl. tree)", kSalient, kNonMax), dataset, {}, {}, {}};
        auto pk_out = std::make_shared<KeypointResult>();
        auto pcl_out = std::make_shared<pcl::PointCloud<pcl::PointXYZ>>();
        auto o3_out = std::make_shared<std::shared_ptr<open3d::geometry::PointCloud>>();
        c.pointkit = Impl{
            {},
            [=] {
                const KdTree tree(*cloud);
                *pk_out = detect_iss_keypoints(
                    *cloud, tree,
                    {.salient_radius = kSalient, .non_max_radius = kNonMax, .threads = threads});
            },
            [=] { return fmt::format("{} key points", pk_out->indices.size()); }};
        c.pcl =
            Impl{{},
                 [=] {
                     pcl::ISSKeypoint3D<pcl::PointXYZ, pcl::PointXYZ> iss;
                     iss.setInputCloud(pcl_xyz);
                     iss.setSearchMethod(std::make_shared<pcl::search::KdTree<pcl::PointXYZ>>());
                     iss.setSalientRadius(kSalient);
                     iss.setNonMaxRadius(kNonMax);
                     iss.setNumberOfThreads(static_cast<unsigned>(threads));
                     iss.compute(*pcl_out);
                 },
                 [=] { return fmt::format("{} key points", pcl_out->size()); }};
        c.open3d = Impl{{},
                        [=] {
                            *o3_out = open3d::geometry::keypoint::ComputeISSKeypoints(*o3, kSalient,
                                                                                      kNonMax);
                        },
                        [=] { return fmt::format("{} key points", (*o3_out)->points_.size()); }};
        cases.push_back(std::move(c));
    }
    {  // --- Harris 3D -----------------------------------------------------------------------
        constexpr float kRadius = 0.02f;
        Case c{fmt::format("Harris 3D r={} refined (incl. tree)", kRadius), dataset, {}, {}, {}};
        auto pk_out = std::make_shared<KeypointResult>();
        auto pcl_out = std::make_shared<pcl::PointCloud<pcl::PointXYZI>>();
        c.pointkit = Impl{{},
                          [=] {
                              const KdTree tree(*cloud);
                              *pk_out = detect_harris_keypoints(
                                  *cloud, tree, {.radius = kRadius, .threads = threads});
                          },
                          [=] { return fmt::format("{} key points", pk_out->indices.size()); }};
        c.pcl =
            Impl{{},
                 [=] {
                     pcl::HarrisKeypoint3D<pcl::PointXYZ, pcl::PointXYZI, pcl::Normal> h(
                         pcl::HarrisKeypoint3D<pcl::PointXYZ, pcl::PointXYZI, pcl::Normal>::HARRIS,
                         kRadius);
                     h.setInputCloud(pcl_xyz);
                     h.setNormals(pcl_normals);
                     h.setSearchMethod(std::make_shared<pcl::search::KdTree<pcl::PointXYZ>>());
                     h.setNumberOfThreads(static_cast<unsigned>(threads));
                     h.compute(*pcl_out);
                 },
                 [=] { return fmt::format("{} key points", pcl_out->size()); }};
        cases.push_back(std::move(c));
    }
}

const Registrar kRegistrar("keypoints", add_cases);

}  // namespace

}  // namespace pointkit::bench
