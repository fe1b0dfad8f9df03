// SPDX-License-Identifier: BSD-3-Clause
// pointkit's 3DSC and USC against pcl::ShapeContext3DEstimation and pcl::UniqueShapeContext on
// bun0.pcd (stored normals, every point) and on the milk model (pointkit normals given to both;
// every 10th point a key point, the whole model the search surface); relative L1 <= 1e-3 for
// >= 99% of rows and NaN in the same rows.
// 3DSC: PCL draws each x axis with its std::mt19937 seeded 12345; pointkit reproduces those
// draws, so the rows are compared as they are. The same axes computed here with the standard
// library's own std::uniform_real_distribution and passed in give bit-identical rows.
// USC: both compute the SHOT frame; a row beyond tolerance must have a frame that differs from
// PCL's rf (a sign flip on a near-tie), never the same frame.
#include <gtest/gtest.h>

#include <cstring>
#include <random>
#include <vector>

#include <pcl/features/3dsc.h>
#include <pcl/features/usc.h>
#include <pcl/search/kdtree.h>

#include "descriptor_parity.hpp"
#include "pointkit/features/shape_context.hpp"

namespace pk = pointkit;
namespace pp = pointkit::parity;

namespace {

pcl::PointCloud<pcl::ShapeContext1980> pcl_3dsc(const pp::Input& in, float radius,
                                                const pcl::IndicesPtr& indices) {
    pcl::ShapeContext3DEstimation<pcl::PointXYZ, pcl::Normal, pcl::ShapeContext1980> est;
    est.setInputCloud(in.xyz);
    est.setInputNormals(in.normals);
    if (indices) est.setIndices(indices);
    est.setSearchMethod(std::make_shared<pcl::search::KdTree<pcl::PointXYZ>>());
    est.setRadiusSearch(radius);
    est.setMinimalRadius(radius / 10.0f);
    est.setPointDensityRadius(radius / 5.0f);
    pcl::PointCloud<pcl::ShapeContext1980> out;
    est.compute(out);
    return out;
}

/// PCL's x axes rebuilt with std::uniform_real_distribution (what PCL calls), for valid rows.
std::vector<Eigen::Vector3f> pcl_x_axes(const pk::PointCloud& cloud, const pk::KdTree& tree,
                                        float radius, const std::vector<int>& queries) {
    std::mt19937 rng(pk::k3dscPclSeed);
    std::uniform_real_distribution<float> dist(0.0f, 1.0f);
    std::vector<Eigen::Vector3f> axes;
    pk::Indices nn;
    std::vector<float> d2;
    for (const int q : queries) {
        Eigen::Vector3f x = Eigen::Vector3f::Zero();
        const auto& p = cloud.positions[static_cast<std::size_t>(q)];
        if (tree.knn(p, 1, nn, d2) == 1 && d2[0] < radius * radius &&
            pk::is_finite(cloud.normals[static_cast<std::size_t>(nn[0])])) {
            const Eigen::Vector3f n = cloud.normals[static_cast<std::size_t>(nn[0])];
            x[0] = dist(rng);
            x[1] = dist(rng);
            x[2] = dist(rng);
            if (n[2] != 0.0f)
                x[2] = -(n[0] * x[0] + n[1] * x[1]) / n[2];
            else if (n[1] != 0.0f)
                x[1] = -(n[0] * x[0] + n[2] * x[2]) / n[1];
            else if (n[0] != 0.0f)
                x[0] = -(n[1] * x[1] + n[2] * x[2]) / n[0];
            x.normalize();
        }
        axes.push_back(x);
    }
    return axes;
}

void check_3dsc(const pp::Input& in, float radius, const std::vector<int>& queries,
                const std::string& label) {
    pcl::IndicesPtr indices;
    if (!queries.empty()) indices = std::make_shared<pcl::Indices>(queries.begin(), queries.end());
    const auto ref = pcl_3dsc(in, radius, indices);
    const pk::KdTree tree(in.cloud);
    const pk::ShapeContextParams params{
        .radius = radius, .min_radius = radius / 10.0f, .point_density_radius = radius / 5.0f};
    const auto got = pk::compute_3dsc(in.cloud, tree, params, queries);
    const auto c = pp::compare_rows(
        ref.size(), [&](std::size_t i) { return ref[i].descriptor; }, got, pk::k3dscSize,
        label + " 3DSC");
    EXPECT_GT(c.compared, 0u);
    // PCL writes zeros into rf: its axes are random, not a repeatable frame.
    EXPECT_TRUE(got.descriptors.frames.empty());

    // The same draws through the standard library give the same rows, bit for bit.
    std::vector<int> all = queries;
    if (all.empty())
        for (std::size_t i = 0; i < in.cloud.size(); ++i) all.push_back(static_cast<int>(i));
    const auto axes = pcl_x_axes(in.cloud, tree, radius, all);
    const auto fed = pk::compute_3dsc(in.cloud, tree, params, queries, axes);
    ASSERT_EQ(fed.descriptors.data.size(), got.descriptors.data.size());
    for (std::size_t i = 0; i < got.descriptors.rows(); ++i) {
        if (!got.descriptors.is_valid(i)) continue;
        ASSERT_EQ(std::memcmp(fed.descriptors.row(i).data(), got.descriptors.row(i).data(),
                              sizeof(float) * pk::k3dscSize),
                  0)
            << label << " row " << i;
    }
}

}  // namespace

TEST(ShapeContextParity, Bunny3dscMatchesPcl) {
    POINTKIT_REQUIRE_DATA("pcl-test/bun0.pcd");
    const pp::Input in = pp::load_bunny();
    check_3dsc(in, 0.04f, {}, "bun0 r 0.04");
    check_3dsc(in, 0.012f, {}, "bun0 r 0.012");
}

TEST(ShapeContextParity, MilkKeyPoints3dscMatchesPcl) {
    POINTKIT_REQUIRE_DATA("pcl-test/milk.pcd");
    const pp::Input in = pp::load_milk();
    std::vector<int> queries;
    for (std::size_t i = 0; i < in.cloud.size(); i += 10) queries.push_back(static_cast<int>(i));
    check_3dsc(in, 0.02f, queries, "milk r 0.02 key points");
}

namespace {

void check_usc(const pp::Input& in, float radius, const std::vector<int>& queries,
               const std::string& label) {
    pcl::UniqueShapeContext<pcl::PointXYZ, pcl::UniqueShapeContext1960, pcl::ReferenceFrame> est;
    est.setInputCloud(in.xyz);
    if (!queries.empty())
        est.setIndices(std::make_shared<pcl::Indices>(queries.begin(), queries.end()));
    est.setSearchMethod(std::make_shared<pcl::search::KdTree<pcl::PointXYZ>>());
    est.setRadiusSearch(radius);
    est.setMinimalRadius(radius / 10.0f);
    est.setPointDensityRadius(radius / 5.0f);
    est.setLocalRadius(radius);
    pcl::PointCloud<pcl::UniqueShapeContext1960> ref;
    est.compute(ref);
    const pk::KdTree tree(in.cloud);
    const auto got = pk::compute_usc(in.cloud, tree,
                                     {.radius = radius,
                                      .min_radius = radius / 10.0f,
                                      .point_density_radius = radius / 5.0f,
                                      .lrf_radius = radius},
                                     queries);
    const auto c = pp::compare_rows(
        ref.size(), [&](std::size_t i) { return ref[i].descriptor; }, got, pk::kUscSize,
        label + " USC");
    EXPECT_GT(c.compared, 0u);
    // Valid rows carry PCL's frame (rf); a disagreeing row must come from a different frame.
    std::size_t frames_equal = 0;
    for (std::size_t i = 0; i < ref.size(); ++i) {
        if (!got.descriptors.is_valid(i)) continue;
        float diff = 0.0f;
        for (std::size_t k = 0; k < 9; ++k)
            diff = std::max(diff, std::abs(got.descriptors.frame(i)[k] - ref[i].rf[k]));
        frames_equal += diff < 1e-4f ? 1 : 0;
    }
    std::printf("%s USC: %zu of %zu valid frames within 1e-4 of PCL's rf\n", label.c_str(),
                frames_equal, c.compared);
    for (const std::size_t i : c.disagreeing) {
        float diff = 0.0f;
        for (std::size_t k = 0; k < 9; ++k)
            diff = std::max(diff, std::abs(got.descriptors.frame(i)[k] - ref[i].rf[k]));
        EXPECT_GE(diff, 1e-4f) << label << " row " << i << " differs with the same frame";
    }
}

}  // namespace

TEST(ShapeContextParity, BunnyUscMatchesPcl) {
    POINTKIT_REQUIRE_DATA("pcl-test/bun0.pcd");
    const pp::Input in = pp::load_bunny();
    check_usc(in, 0.04f, {}, "bun0 r 0.04");
    // Small radius: many frames with fewer than 5 neighbours, NaN rows on both sides.
    check_usc(in, 0.012f, {}, "bun0 r 0.012");
}

TEST(ShapeContextParity, MilkKeyPointsUscMatchesPcl) {
    POINTKIT_REQUIRE_DATA("pcl-test/milk.pcd");
    const pp::Input in = pp::load_milk();
    std::vector<int> queries;
    for (std::size_t i = 0; i < in.cloud.size(); i += 10) queries.push_back(static_cast<int>(i));
    check_usc(in, 0.02f, queries, "milk r 0.02 key points");
}
