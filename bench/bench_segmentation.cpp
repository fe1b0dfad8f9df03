// SPDX-License-Identifier: BSD-3-Clause
// Segmentation rows: Euclidean clustering and RANSAC plane on PCL's mug scene
// (table_scene_mug_stereo_textured.pcd, 307,200 stereo points, about 209k finite), against
// pcl::EuclideanClusterExtraction / pcl::SACSegmentation and Open3D's ClusterDBSCAN /
// SegmentPlane.

#include <memory>
#include <set>

#include <fmt/core.h>
#include <open3d/geometry/PointCloud.h>
#include <pcl/ModelCoefficients.h>
#include <pcl/sample_consensus/method_types.h>
#include <pcl/sample_consensus/model_types.h>
#include <pcl/search/kdtree.h>
#include <pcl/segmentation/extract_clusters.h>
#include <pcl/segmentation/sac_segmentation.h>

#include "bench_common.hpp"
#include "oracle_convert.hpp"
#include "pointkit/io/point_cloud_io.hpp"
#include "pointkit/search/kdtree.hpp"
#include "pointkit/segmentation/euclidean_cluster_extraction.hpp"
#include "pointkit/segmentation/sac_plane.hpp"

namespace pointkit::bench {

namespace {

constexpr const char* kMug = "pcl-test/table_scene_mug_stereo_textured.pcd";
constexpr float kTolerance = 0.02f;
constexpr int kMinCluster = 100;
constexpr int kMaxCluster = 25000;
constexpr float kPlaneThreshold = 0.01f;
constexpr int kPlaneIterations = 1000;

/// The finite points of `cloud` not in `excluded`, unorganized.
PointCloud finite_without(const PointCloud& cloud, const Indices& excluded) {
    std::vector<uint8_t> skip(cloud.size(), 0);
    for (const int i : excluded) skip[static_cast<std::size_t>(i)] = 1;
    PointCloud out;
    for (std::size_t i = 0; i < cloud.size(); ++i)
        if (skip[i] == 0 && is_finite(cloud.positions[i]))
            out.positions.push_back(cloud.positions[i]);
    out.width = static_cast<uint32_t>(out.size());
    return out;
}

void add_cases(const Context& ctx, std::vector<Case>& cases) {
    if (!ctx.has_data(kMug)) return;
    const int threads = ctx.threads;
    const auto scene = std::make_shared<PointCloud>(read_point_cloud(ctx.data(kMug)));
    const auto finite = std::make_shared<PointCloud>(finite_without(*scene, {}));
    const std::string finite_label = fmt::format("mug scene {}k finite", finite->size() / 1000);

    // --- RANSAC plane ---------------------------------------------------------------------
    {
        Case c{fmt::format("RANSAC plane t={} m, <= {} it, refined (Open3D: SegmentPlane, its own "
                           "stop rule)",
                           kPlaneThreshold, kPlaneIterations),
               finite_label,
               {},
               {},
               {}};
        auto pk_out = std::make_shared<SacResult>();
        c.pointkit = Impl{{},
                          [=] {
                              *pk_out = fit_plane(*finite, {.distance_threshold = kPlaneThreshold,
                                                            .max_iterations = kPlaneIterations,
                                                            .threads = threads});
                          },
                          [=] {
                              return fmt::format("{} inliers, {} it", pk_out->inliers.size(),
                                                 pk_out->iterations);
                          }};
        auto pcl_cloud = to_pcl_xyz(*finite);
        auto pcl_inliers = std::make_shared<pcl::PointIndices>();
        c.pcl = Impl{{},
                     [=] {
                         pcl::SACSegmentation<pcl::PointXYZ> seg;
                         seg.setOptimizeCoefficients(true);
                         seg.setModelType(pcl::SACMODEL_PLANE);
                         seg.setMethodType(pcl::SAC_RANSAC);
                         seg.setDistanceThreshold(kPlaneThreshold);
                         seg.setMaxIterations(kPlaneIterations);
                         seg.setNumberOfThreads(threads);
                         seg.setInputCloud(pcl_cloud);
                         pcl::ModelCoefficients coeff;
                         seg.segment(*pcl_inliers, coeff);
                     },
                     [=] { return fmt::format("{} inliers", pcl_inliers->indices.size()); }};
        auto o3_cloud = to_open3d(*finite);
        auto o3_inliers = std::make_shared<std::size_t>(0);
        c.open3d = Impl{{},
                        [=] {
                            const auto [model, inliers] =
                                o3_cloud->SegmentPlane(kPlaneThreshold, 3, kPlaneIterations, 0.99);
                            *o3_inliers = inliers.size();
                        },
                        [=] { return fmt::format("{} inliers", *o3_inliers); }};
        cases.push_back(std::move(c));
    }

    // --- Euclidean clustering of the scene without its plane ---------------------------------
    {
        const SacResult plane = fit_plane(*finite, {.distance_threshold = kPlaneThreshold});
        const auto rest = std::make_shared<PointCloud>(finite_without(*finite, plane.inliers));
        Case c{fmt::format("Euclidean clusters tol={} m [{}, {}] incl. tree build (PCL serial; "
                           "Open3D: ClusterDBSCAN min_points=1, no size limits)",
                           kTolerance, kMinCluster, kMaxCluster),
               fmt::format("mug scene minus plane {}k", rest->size() / 1000),
               {},
               {},
               {}};
        auto pk_out = std::make_shared<ClusterResult>();
        c.pointkit = Impl{{},
                          [=] {
                              const KdTree tree(*rest);
                              *pk_out = extract_euclidean_clusters(*rest, tree,
                                                                   {.tolerance = kTolerance,
                                                                    .min_cluster_size = kMinCluster,
                                                                    .max_cluster_size = kMaxCluster,
                                                                    .threads = threads});
                          },
                          [=] { return fmt::format("{} clusters", pk_out->clusters.size()); }};
        auto pcl_cloud = to_pcl_xyz(*rest);
        auto pcl_out = std::make_shared<std::vector<pcl::PointIndices>>();
        c.pcl = Impl{{},
                     [=] {
                         pcl::search::KdTree<pcl::PointXYZ>::Ptr tree(
                             new pcl::search::KdTree<pcl::PointXYZ>);
                         pcl::EuclideanClusterExtraction<pcl::PointXYZ> ec;
                         ec.setClusterTolerance(kTolerance);
                         ec.setMinClusterSize(kMinCluster);
                         ec.setMaxClusterSize(kMaxCluster);
                         ec.setSearchMethod(tree);
                         ec.setInputCloud(pcl_cloud);
                         pcl_out->clear();
                         ec.extract(*pcl_out);
                     },
                     [=] { return fmt::format("{} clusters", pcl_out->size()); }};
        auto o3_cloud = to_open3d(*rest);
        auto o3_out = std::make_shared<std::size_t>(0);
        c.open3d = Impl{{},
                        [=] {
                            const std::vector<int> labels = o3_cloud->ClusterDBSCAN(kTolerance, 1);
                            const std::set<int> distinct(labels.begin(), labels.end());
                            *o3_out = distinct.size();
                        },
                        [=] { return fmt::format("{} components", *o3_out); }};
        cases.push_back(std::move(c));
    }
}

const Registrar kRegistrar("segmentation", add_cases);

}  // namespace

}  // namespace pointkit::bench
