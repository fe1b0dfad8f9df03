// SPDX-License-Identifier: BSD-3-Clause
// pointkit's intensity gradients and RIFT descriptors against pcl::IntensityGradientEstimation and
// pcl::RIFTEstimation (PointXYZI from PCL's RGB -> intensity conversion, Histogram<32>) on two
// real coloured clouds, pointkit normals (10 mm) given to both: the milk model (every 10th point
// a key point) and the cluttered Kinect scene (307,200 organized points with NaNs, every 97th
// finite point a key point), the whole cloud the search surface. Relative L1 <= 1e-3 for >= 99%
// of rows, NaN in the same rows (a PCL row counts as NaN when any value is: see below).
#include <gtest/gtest.h>

#include <cmath>
#include <cstdio>
#include <memory>
#include <string>
#include <vector>

#include <pcl/features/intensity_gradient.h>
#include <pcl/features/rift.h>
#include <pcl/search/kdtree.h>

#include "descriptor_parity.hpp"
#include "pointkit/features/intensity_gradient.hpp"
#include "pointkit/features/rift.hpp"
#include "rift_input.hpp"

POINT_CLOUD_REGISTER_POINT_STRUCT(pcl::Histogram<32>, (float[32], histogram, histogram))

namespace pk = pointkit;
namespace pp = pointkit::parity;

namespace {

using Gradients = pcl::PointCloud<pcl::IntensityGradient>;

Gradients pcl_gradients(const pk::testing::RiftInput& in, float radius) {
    pcl::IntensityGradientEstimation<pcl::PointXYZI, pcl::Normal, pcl::IntensityGradient> est;
    est.setInputCloud(in.xyzi);
    est.setInputNormals(in.normals);
    est.setSearchMethod(std::make_shared<pcl::search::KdTree<pcl::PointXYZI>>());
    est.setRadiusSearch(radius);
    est.setNumberOfThreads(1);
    Gradients out;
    est.compute(out);
    return out;
}

pcl::PointCloud<pcl::Histogram<32>> pcl_rift(const pk::testing::RiftInput& in,
                                             const Gradients& gradients, float radius) {
    pcl::RIFTEstimation<pcl::PointXYZI, pcl::IntensityGradient, pcl::Histogram<32>> est;
    est.setInputCloud(in.xyzi);
    est.setInputGradient(std::make_shared<Gradients>(gradients));
    est.setIndices(std::make_shared<pcl::Indices>(in.keys.begin(), in.keys.end()));
    est.setSearchMethod(std::make_shared<pcl::search::KdTree<pcl::PointXYZI>>());
    est.setRadiusSearch(radius);
    est.setNrDistanceBins(pk::kRiftDistanceBins);
    est.setNrGradientBins(pk::kRiftGradientBins);
    pcl::PointCloud<pcl::Histogram<32>> out;
    est.compute(out);
    return out;
}

void check(const std::string& rel, int stride, float gradient_radius, float rift_radius,
           bool expect_nan_rows) {
    const pk::testing::RiftInput in =
        pk::testing::make_rift_input(pk::testing::data_path(rel), 0.01f, stride);
    const pk::KdTree tree(in.cloud);

    // Gradients at every point (RIFT's input), compared as 3-vectors.
    const Gradients ref_g = pcl_gradients(in, gradient_radius);
    const auto got_g = pk::compute_intensity_gradient(in.cloud, tree, {.radius = gradient_radius});
    pk::DescriptorResult got_gd;
    got_gd.descriptors = pk::Descriptors("intensity_gradient", 3, got_g.gradients.size());
    for (std::size_t i = 0; i < got_g.gradients.size(); ++i)
        for (int k = 0; k < 3; ++k)
            got_gd.descriptors.row(i)[static_cast<std::size_t>(k)] = got_g.gradients[i][k];
    const auto cg = pp::compare_rows(
        ref_g.size(), [&](std::size_t i) { return ref_g[i].gradient; }, got_gd, 3,
        rel + " intensity gradient r " + std::to_string(gradient_radius));
    EXPECT_GT(cg.compared, 0u);

    // RIFT at the key points from PCL's gradients (so that RIFT alone is compared) and from
    // pointkit's (the pipeline a user runs).
    const auto ref = pcl_rift(in, ref_g, rift_radius);
    std::vector<Eigen::Vector3f> ref_grad(ref_g.size());
    for (std::size_t i = 0; i < ref_g.size(); ++i)
        ref_grad[i] =
            Eigen::Vector3f(ref_g[i].gradient[0], ref_g[i].gradient[1], ref_g[i].gradient[2]);
    // PCL's row is partly NaN (and unnormalised) when a neighbour has no gradient; pointkit's is
    // all NaN. Such a PCL row is compared as NaN.
    static const std::vector<float> kNanRow(pk::kRiftSize, std::nanf(""));
    std::size_t partly_nan = 0;
    for (const auto& h : ref) {
        bool any = false, every = true;
        for (const float v : h.histogram) {
            any = any || !std::isfinite(v);
            every = every && !std::isfinite(v);
        }
        partly_nan += any && !every ? 1 : 0;
    }
    const auto values = [&](std::size_t i) {
        for (const float v : ref[i].histogram)
            if (!std::isfinite(v)) return kNanRow.data();
        return static_cast<const float*>(ref[i].histogram);
    };
    const auto got = pk::compute_rift(in.cloud, tree, ref_grad, {.radius = rift_radius}, in.keys);
    EXPECT_EQ(got.descriptors.name, "rift");
    const auto c = pp::compare_rows(ref.size(), values, got, pk::kRiftSize,
                                    rel + " RIFT r " + std::to_string(rift_radius));
    std::printf("  %zu PCL rows partly NaN, %zu pointkit rows NaN\n", partly_nan, got.invalid);
    EXPECT_GT(c.compared, 0u);
    // The scene's borders and NaN holes leave points without a gradient (fewer than 3
    // neighbours, or no normal): the key points next to them are NaN in both.
    if (expect_nan_rows) {
        EXPECT_GT(got.invalid, 0u);
    }

    const auto got_full =
        pk::compute_rift(in.cloud, tree, got_g.gradients, {.radius = rift_radius}, in.keys);
    pp::compare_rows(ref.size(), values, got_full, pk::kRiftSize,
                     rel + " RIFT from pointkit gradients r " + std::to_string(rift_radius));
}

}  // namespace

TEST(RiftParity, MilkModelMatchesPcl) {
    POINTKIT_REQUIRE_DATA("pcl-test/milk_color.pcd");
    check("pcl-test/milk_color.pcd", 10, 0.01f, 0.02f, false);
}

TEST(RiftParity, KinectSceneMatchesPcl) {
    POINTKIT_REQUIRE_DATA(
        "pcl-tutorials/correspondence_grouping/milk_cartoon_all_small_clorox.pcd");
    check("pcl-tutorials/correspondence_grouping/milk_cartoon_all_small_clorox.pcd", 97, 0.01f,
          0.02f, true);
}
