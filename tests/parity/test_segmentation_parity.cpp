// SPDX-License-Identifier: BSD-3-Clause
// Segmentation against PCL 1.13 on real scans: Euclidean clusters (same partition), RANSAC plane
// normal (within 0.5 degrees of pcl::SACSegmentation), the tabletop acceptance test, and region
// growing agreement with pcl::RegionGrowing given PCL's own normals.
#include <algorithm>
#include <cmath>
#include <cstdio>
#include <map>
#include <numbers>
#include <set>

#include <gtest/gtest.h>

#include <pcl/ModelCoefficients.h>
#include <pcl/features/normal_3d.h>
#include <pcl/filters/extract_indices.h>
#include <pcl/io/pcd_io.h>
#include <pcl/point_types.h>
#include <pcl/sample_consensus/method_types.h>
#include <pcl/sample_consensus/model_types.h>
#include <pcl/search/kdtree.h>
#include <pcl/segmentation/extract_clusters.h>
#include <pcl/segmentation/region_growing.h>
#include <pcl/segmentation/sac_segmentation.h>

#include "pointkit/io/point_cloud_io.hpp"
#include "pointkit/search/kdtree.hpp"
#include "pointkit/segmentation/euclidean_cluster_extraction.hpp"
#include "pointkit/segmentation/region_growing.hpp"
#include "pointkit/segmentation/sac_plane.hpp"
#include "pointkit/segmentation/tabletop.hpp"
#include "test_data.hpp"

namespace {

using PclCloud = pcl::PointCloud<pcl::PointXYZ>;
constexpr const char* kMug = "pcl-test/table_scene_mug_stereo_textured.pcd";
constexpr const char* kSacPlane = "pcl-test/sac_plane_test.pcd";
constexpr const char* kMilkScene =
    "pcl-tutorials/correspondence_grouping/milk_cartoon_all_small_clorox.pcd";
constexpr const char* kRegionGrowing = "pcl-tutorials/region_growing_tutorial.pcd";

/// The same file read by both libraries; checks they see the same points.
struct Loaded {
    pointkit::PointCloud pk;
    PclCloud::Ptr pcl{new PclCloud};
};

Loaded load(const char* relative) {
    Loaded out;
    const auto path = pointkit::testing::data_path(relative);
    out.pk = pointkit::read_point_cloud(path);
    if (pcl::io::loadPCDFile(path.string(), *out.pcl) != 0)
        ADD_FAILURE() << "PCL cannot read " << path;
    EXPECT_EQ(out.pk.size(), out.pcl->size());
    return out;
}

/// The finite points of `pk` minus `excluded`, as an unorganized cloud in both libraries.
Loaded finite_subset(const pointkit::PointCloud& pk, const std::vector<int>& excluded = {}) {
    std::vector<uint8_t> skip(pk.size(), 0);
    for (const int i : excluded) skip[static_cast<std::size_t>(i)] = 1;
    Loaded out;
    for (std::size_t i = 0; i < pk.size(); ++i) {
        if (skip[i] != 0 || !pointkit::is_finite(pk.positions[i])) continue;
        const auto& p = pk.positions[i];
        out.pk.positions.push_back(p);
        out.pcl->push_back(pcl::PointXYZ(p.x(), p.y(), p.z()));
    }
    out.pk.width = static_cast<uint32_t>(out.pk.size());
    return out;
}

std::vector<int> pcl_plane(const PclCloud::ConstPtr& cloud, float threshold,
                           Eigen::Vector4f& coefficients) {
    pcl::SACSegmentation<pcl::PointXYZ> seg;
    seg.setOptimizeCoefficients(true);
    seg.setModelType(pcl::SACMODEL_PLANE);
    seg.setMethodType(pcl::SAC_RANSAC);
    seg.setDistanceThreshold(threshold);
    seg.setMaxIterations(1000);
    seg.setInputCloud(cloud);
    pcl::PointIndices inliers;
    pcl::ModelCoefficients coeff;
    seg.segment(inliers, coeff);
    coefficients =
        Eigen::Vector4f(coeff.values[0], coeff.values[1], coeff.values[2], coeff.values[3]);
    return inliers.indices;
}

std::set<std::vector<int>> pcl_clusters(const PclCloud::Ptr& cloud, float tol, int mn, int mx) {
    pcl::search::KdTree<pcl::PointXYZ>::Ptr tree(new pcl::search::KdTree<pcl::PointXYZ>);
    tree->setInputCloud(cloud);
    pcl::EuclideanClusterExtraction<pcl::PointXYZ> ec;
    ec.setClusterTolerance(tol);
    ec.setMinClusterSize(mn);
    ec.setMaxClusterSize(mx);
    ec.setSearchMethod(tree);
    ec.setInputCloud(cloud);
    std::vector<pcl::PointIndices> out;
    ec.extract(out);
    std::set<std::vector<int>> s;
    for (const auto& c : out) s.insert(c.indices);
    return s;
}

void expect_same_partition(const Loaded& in, float tol, int mn, int mx, const char* what) {
    const pointkit::KdTree tree(in.pk);
    const auto ours = pointkit::extract_euclidean_clusters(
        in.pk, tree, {.tolerance = tol, .min_cluster_size = mn, .max_cluster_size = mx});
    const auto theirs = pcl_clusters(in.pcl, tol, mn, mx);
    const std::set<std::vector<int>> mine(ours.clusters.begin(), ours.clusters.end());
    std::printf(
        "[ figures  ] %s tol %.3f [%d, %d]: %zu points, pointkit %zu clusters, PCL %zu, "
        "identical %s\n",
        what, tol, mn, mx, in.pk.size(), mine.size(), theirs.size(), mine == theirs ? "yes" : "NO");
    EXPECT_EQ(mine.size(), theirs.size()) << what;
    EXPECT_TRUE(mine == theirs) << what << ": partitions differ";
}

float angle_deg(const Eigen::Vector3f& a, const Eigen::Vector3f& b) {
    const float c = std::clamp(std::abs(a.normalized().dot(b.normalized())), 0.0f, 1.0f);
    return std::acos(c) * 180.0f / std::numbers::pi_v<float>;
}

void expect_plane_parity(const char* relative, float threshold) {
    const Loaded in = load(relative);
    Eigen::Vector4f pc;
    const auto pcl_inliers = pcl_plane(in.pcl, threshold, pc);
    const auto ours = pointkit::fit_plane(in.pk, {.distance_threshold = threshold});
    ASSERT_TRUE(ours.success);
    const float angle = angle_deg(ours.coefficients.head<3>(), pc.head<3>());
    const float sign = ours.coefficients.head<3>().dot(pc.head<3>()) > 0 ? 1.0f : -1.0f;
    std::printf(
        "[ figures  ] plane %s: angle to PCL %.4f deg, d %.5f vs %.5f, inliers %zu vs %zu, "
        "%d iterations (%s)\n",
        relative, angle, sign * ours.coefficients[3], pc[3], ours.inliers.size(),
        pcl_inliers.size(), ours.iterations, std::string(pointkit::to_string(ours.stop)).c_str());
    EXPECT_LT(angle, 0.5f);
    EXPECT_NEAR(sign * ours.coefficients[3], pc[3], 0.01f);
    const double ratio = static_cast<double>(ours.inliers.size()) / pcl_inliers.size();
    EXPECT_GT(ratio, 0.97);
    EXPECT_LT(ratio, 1.03);
}

TEST(SegmentationParity, RansacPlaneMugScene) {
    POINTKIT_REQUIRE_DATA(kMug);
    expect_plane_parity(kMug, 0.01f);
}

TEST(SegmentationParity, RansacPlaneSacPlaneTest) {
    POINTKIT_REQUIRE_DATA(kSacPlane);
    expect_plane_parity(kSacPlane, 0.03f);
    // A thick plane: a single RANSAC run may pick any of several tilted slabs; the refinement
    // rounds bring every seed to the same plane as PCL's.
    const Loaded in = load(kSacPlane);
    Eigen::Vector4f pc;
    (void)pcl_plane(in.pcl, 0.03f, pc);
    float worst = 0.0f;
    float worst_single = 0.0f;
    for (uint64_t seed = 0; seed < 20; ++seed) {
        const auto r = pointkit::fit_plane(in.pk, {.distance_threshold = 0.03f, .seed = seed});
        const auto one = pointkit::fit_plane(
            in.pk, {.distance_threshold = 0.03f, .seed = seed, .max_refinements = 1});
        ASSERT_TRUE(r.success && one.success);
        worst = std::max(worst, angle_deg(r.coefficients.head<3>(), pc.head<3>()));
        worst_single = std::max(worst_single, angle_deg(one.coefficients.head<3>(), pc.head<3>()));
    }
    std::printf(
        "[ figures  ] sac_plane_test, seeds 0-19: worst angle to PCL %.4f deg (%.4f deg "
        "with PCL's single refinement)\n",
        worst, worst_single);
    EXPECT_LT(worst, 0.5f);
}

TEST(SegmentationParity, EuclideanClustersMugSceneWithoutPlane) {
    POINTKIT_REQUIRE_DATA(kMug);
    const Loaded in = load(kMug);
    const auto plane = pointkit::fit_plane(in.pk, {.distance_threshold = 0.01f});
    ASSERT_TRUE(plane.success);
    const Loaded rest = finite_subset(in.pk, plane.inliers);
    expect_same_partition(rest, 0.02f, 100, 25000, "mug scene minus plane");
    expect_same_partition(rest, 0.01f, 1, std::numeric_limits<int>::max(), "mug scene minus plane");
}

TEST(SegmentationParity, EuclideanClustersMilkScene) {
    POINTKIT_REQUIRE_DATA(kMilkScene);
    const Loaded in = load(kMilkScene);
    const Loaded finite = finite_subset(in.pk);
    expect_same_partition(finite, 0.01f, 100, 25000, "milk scene");
}

TEST(SegmentationParity, TabletopMugIsOneCluster) {
    POINTKIT_REQUIRE_DATA(kMug);
    const Loaded in = load(kMug);
    const auto r = pointkit::segment_tabletop(in.pk);
    ASSERT_TRUE(r.success);
    std::printf(
        "[ figures  ] tabletop: plane (%.4f %.4f %.4f %.4f), %zu inliers, hull %zu, "
        "%zu object points, %zu clusters:",
        r.plane.coefficients[0], r.plane.coefficients[1], r.plane.coefficients[2],
        r.plane.coefficients[3], r.plane.inliers.size(), r.hull.size(), r.object_points.size(),
        r.clusters.size());
    for (const auto& c : r.clusters) std::printf(" %zu", c.size());
    std::printf("\n");
    ASSERT_GE(r.clusters.size(), 1u);
    std::size_t big = 0;
    for (const auto& c : r.clusters) big += c.size() > 500 ? 1 : 0;
    EXPECT_EQ(big, 1u) << "exactly one cluster (the mug) above 500 points";
    // The mug: about 8-12 cm across and 8-12 cm tall above the table.
    pointkit::Bounds b;
    float top = 0.0f;
    const Eigen::Vector3f n = r.plane.coefficients.head<3>();
    for (const int i : r.clusters[0]) {
        const auto& p = in.pk.positions[static_cast<std::size_t>(i)];
        b.min = b.min.cwiseMin(p);
        b.max = b.max.cwiseMax(p);
        top = std::max(top, n.dot(p) + r.plane.coefficients[3]);
    }
    const Eigen::Vector3f ext = b.max - b.min;
    std::printf(
        "[ figures  ] mug cluster: %zu points, extent %.3f x %.3f x %.3f m, height %.3f m\n",
        r.clusters[0].size(), ext.x(), ext.y(), ext.z(), top);
    EXPECT_GT(top, 0.05f);
    EXPECT_LT(top, 0.2f);
    EXPECT_LT(ext.maxCoeff(), 0.25f);
}

TEST(SegmentationParity, RegionGrowingWithPclNormals) {
    POINTKIT_REQUIRE_DATA(kRegionGrowing);
    const Loaded in = load(kRegionGrowing);
    // Normals by PCL (k = 50, as the tutorial), copied over so both grow from the same data.
    pcl::search::KdTree<pcl::PointXYZ>::Ptr tree(new pcl::search::KdTree<pcl::PointXYZ>);
    pcl::PointCloud<pcl::Normal>::Ptr normals(new pcl::PointCloud<pcl::Normal>);
    pcl::NormalEstimation<pcl::PointXYZ, pcl::Normal> ne;
    ne.setSearchMethod(tree);
    ne.setInputCloud(in.pcl);
    ne.setKSearch(50);
    ne.compute(*normals);
    pointkit::PointCloud pk = in.pk;
    pk.normals.resize(pk.size());
    pk.curvatures.resize(pk.size());
    for (std::size_t i = 0; i < pk.size(); ++i) {
        const auto& q = (*normals)[i];
        pk.normals[i] = Eigen::Vector3f(q.normal_x, q.normal_y, q.normal_z);
        pk.curvatures[i] = q.curvature;
    }
    const float smooth = 3.0f / 180.0f * std::numbers::pi_v<float>;
    pcl::RegionGrowing<pcl::PointXYZ, pcl::Normal> rg;
    rg.setMinClusterSize(50);
    rg.setMaxClusterSize(1000000);
    rg.setSearchMethod(tree);
    rg.setNumberOfNeighbours(30);
    rg.setInputCloud(in.pcl);
    rg.setInputNormals(normals);
    rg.setSmoothnessThreshold(smooth);
    rg.setCurvatureThreshold(1.0);
    std::vector<pcl::PointIndices> theirs;
    rg.extract(theirs);

    const pointkit::KdTree pk_tree(pk);
    const auto ours = pointkit::segment_region_growing(pk, pk_tree,
                                                       {.k = 30,
                                                        .smoothness_threshold = smooth,
                                                        .curvature_threshold = 1.0f,
                                                        .min_cluster_size = 50,
                                                        .max_cluster_size = 1000000});
    std::set<std::vector<int>> a(ours.clusters.begin(), ours.clusters.end());
    std::set<std::vector<int>> b;
    std::size_t pcl_points = 0;
    for (const auto& c : theirs) {
        b.insert(c.indices);
        pcl_points += c.indices.size();
    }
    std::size_t identical = 0;
    std::size_t identical_points = 0;
    for (const auto& c : a) {
        if (b.count(c) != 0) {
            ++identical;
            identical_points += c.size();
        }
    }
    // Point-level agreement: points whose label pair is the majority pair of their PCL cluster.
    std::vector<int> la(pk.size(), -1);
    std::vector<int> lb(pk.size(), -1);
    for (std::size_t c = 0; c < ours.clusters.size(); ++c)
        for (const int i : ours.clusters[c]) la[static_cast<std::size_t>(i)] = static_cast<int>(c);
    for (std::size_t c = 0; c < theirs.size(); ++c)
        for (const int i : theirs[c].indices) lb[static_cast<std::size_t>(i)] = static_cast<int>(c);
    std::map<std::pair<int, int>, std::size_t> pairs;
    for (std::size_t i = 0; i < pk.size(); ++i) ++pairs[{lb[i], la[i]}];
    std::map<int, std::size_t> best;
    for (const auto& [k, v] : pairs) best[k.first] = std::max(best[k.first], v);
    std::size_t agree = 0;
    for (const auto& [k, v] : best) agree += v;
    const double agreement = static_cast<double>(agree) / static_cast<double>(pk.size());
    std::printf(
        "[ figures  ] region growing: pointkit %zu regions, PCL %zu; %zu identical "
        "(%zu of %zu PCL-clustered points); point agreement %.4f\n",
        a.size(), b.size(), identical, identical_points, pcl_points, agreement);
    EXPECT_GT(agreement, 0.95);
}

}  // namespace
