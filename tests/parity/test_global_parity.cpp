// SPDX-License-Identifier: BSD-3-Clause
// Global descriptors against PCL 1.13 on the milk model, bun0 and the clusters of the mug scene:
// relative L1 <= 1e-3 (issue 8).
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <span>
#include <string>
#include <vector>

#include <pcl/features/vfh.h>
#include <pcl/search/kdtree.h>

#include "global_parity_data.hpp"
#include "pointkit/features/vfh.hpp"

namespace pk = pointkit;
using pk::testing::ParityCloud;

namespace {

constexpr double kMaxRelativeL1 = 1e-3;

const std::vector<ParityCloud>& clouds() {
    static const std::vector<ParityCloud> c = pk::testing::load_parity_clouds();
    return c;
}

#define REQUIRE_PARITY_CLOUDS()                                                      \
    do {                                                                             \
        POINTKIT_REQUIRE_DATA(pk::testing::kBun0);                                   \
        POINTKIT_REQUIRE_DATA(pk::testing::kMilkModel);                              \
        POINTKIT_REQUIRE_DATA(pk::testing::kMugScene);                               \
        ASSERT_GE(clouds().size(), 3u) << "milk, bun0 and at least one mug cluster"; \
    } while (0)

void expect_close(std::span<const float> got, std::span<const float> ref, const std::string& what,
                  double tolerance = kMaxRelativeL1) {
    ASSERT_EQ(got.size(), ref.size()) << what;
    const double rel = pk::testing::relative_l1(got, ref);
    std::printf("%-48s rel L1 %.3g\n", what.c_str(), rel);
    EXPECT_LE(rel, tolerance) << what;
}

// ---------------------------------------------------------------------------------------- VFH

struct VfhVariant {
    const char* name;
    pk::VfhParams params;
};

std::vector<VfhVariant> vfh_variants(const ParityCloud& c) {
    const Eigen::Vector3f centre = c.cloud.positions[c.cloud.size() / 2];
    return {
        {"default", {}},
        {"viewpoint", {.viewpoint = Eigen::Vector3f(0.3f, -0.2f, -0.5f)}},
        {"size", {.size_component = true}},
        {"size normalised", {.normalize_distances = true, .size_component = true}},
        {"counts", {.normalize_bins = false, .size_component = true}},
        {"given centre, normal",
         {.normalize_distances = true,
          .size_component = true,
          .centroid = centre,
          .normal = Eigen::Vector3f(0.2f, -0.3f, -0.9f).normalized()}},
    };
}

TEST(GlobalParity, VfhMatchesPcl) {
    REQUIRE_PARITY_CLOUDS();
    for (const ParityCloud& c : clouds()) {
        for (const VfhVariant& v : vfh_variants(c)) {
            pcl::VFHEstimation<pcl::PointXYZ, pcl::Normal, pcl::VFHSignature308> vfh;
            vfh.setInputCloud(c.xyz);
            vfh.setInputNormals(c.normals);
            vfh.setSearchMethod(std::make_shared<pcl::search::KdTree<pcl::PointXYZ>>());
            const auto& p = v.params;
            vfh.setViewPoint(p.viewpoint.x(), p.viewpoint.y(), p.viewpoint.z());
            vfh.setNormalizeBins(p.normalize_bins);
            vfh.setNormalizeDistance(p.normalize_distances);
            vfh.setFillSizeComponent(p.size_component);
            if (p.centroid) {
                vfh.setUseGivenCentroid(true);
                vfh.setCentroidToUse(*p.centroid);
            }
            if (p.normal) {
                vfh.setUseGivenNormal(true);
                vfh.setNormalToUse(*p.normal);
            }
            pcl::PointCloud<pcl::VFHSignature308> ref;
            vfh.compute(ref);
            ASSERT_EQ(ref.size(), 1u);
            const pk::DescriptorResult got = pk::compute_vfh(c.cloud, p);
            ASSERT_EQ(got.descriptors.rows(), 1u);
            EXPECT_EQ(got.invalid, 0u);
            expect_close(got.descriptors.row(0), {ref[0].histogram, pk::kVfhSize},
                         "VFH " + c.label + " " + v.name);
        }
    }
}

}  // namespace
