// SPDX-License-Identifier: BSD-3-Clause
// pointkit's spin images against pcl::SpinImageEstimation (Histogram<153>, image width 8) on
// bun0.pcd with its stored normals (every point) and on the milk model (pointkit normals given to
// both; every 10th point a key point, the whole model the search surface), in PCL's four modes:
// rectangular, rectangular with a support angle, radial, angular. Relative L1 <= 1e-3 for >= 99%
// of rows, NaN in the same rows.
#include <gtest/gtest.h>

#include <memory>
#include <string>
#include <vector>

#include <pcl/features/spin_image.h>
#include <pcl/search/kdtree.h>

#include "descriptor_parity.hpp"
#include "pointkit/features/spin_image.hpp"

namespace pk = pointkit;
namespace pp = pointkit::parity;

namespace {

struct Mode {
    const char* name;
    double support_angle_cos;
    bool radial;
    bool angular;
};

constexpr Mode kModes[] = {{"rectangular", 0.0, false, false},
                           {"support angle cos 0.5", 0.5, false, false},
                           {"radial", 0.0, true, false},
                           {"angular", 0.0, false, true}};

void check(const pp::Input& in, float radius, const std::vector<int>& queries,
           const std::string& label) {
    const pk::KdTree tree(in.cloud);
    for (const Mode& m : kModes) {
        pcl::SpinImageEstimation<pcl::PointXYZ, pcl::Normal, pcl::Histogram<153>> est(
            8, m.support_angle_cos, 0);
        est.setInputCloud(in.xyz);
        est.setInputNormals(in.normals);
        if (!queries.empty())
            est.setIndices(std::make_shared<pcl::Indices>(queries.begin(), queries.end()));
        est.setSearchMethod(std::make_shared<pcl::search::KdTree<pcl::PointXYZ>>());
        est.setRadiusSearch(radius);
        est.setRadialStructure(m.radial);
        est.setAngularDomain(m.angular);
        pcl::PointCloud<pcl::Histogram<153>> ref;
        est.compute(ref);
        const auto got = pk::compute_spin_image(in.cloud, tree,
                                                {.radius = radius,
                                                 .support_angle_cos = m.support_angle_cos,
                                                 .radial = m.radial,
                                                 .angular = m.angular},
                                                queries);
        EXPECT_EQ(got.descriptors.name, "spin_image");
        const auto c = pp::compare_rows(
            ref.size(), [&](std::size_t i) { return ref[i].histogram; }, got, pk::kSpinImageSize,
            label + " spin image " + m.name);
        EXPECT_GT(c.compared, 0u);
    }
}

}  // namespace

TEST(SpinImageParity, BunnyMatchesPcl) {
    POINTKIT_REQUIRE_DATA("pcl-test/bun0.pcd");
    check(pp::load_bunny(), 0.04f, {}, "bun0 r 0.04");
}

TEST(SpinImageParity, MilkKeyPointsMatchPcl) {
    POINTKIT_REQUIRE_DATA("pcl-test/milk.pcd");
    const pp::Input in = pp::load_milk();
    std::vector<int> queries;
    for (std::size_t i = 0; i < in.cloud.size(); i += 10) queries.push_back(static_cast<int>(i));
    check(in, 0.02f, queries, "milk r 0.02 key points");
}
