// SPDX-License-Identifier: BSD-3-Clause
// GFPFH against pcl::GFPFHEstimation on the milk model, bun0 and the mug-scene clusters, with RSD
// surface-type labels and with random labels over all 16 classes (issue 8: relative L1 <= 1e-3).
#include <gtest/gtest.h>

#include <cstdint>
#include <cstdio>
#include <numeric>
#include <random>
#include <string>
#include <vector>

#include <pcl/features/gfpfh.h>
#include <pcl/features/impl/gfpfh.hpp>

#include "global_parity_data.hpp"
#include "pointkit/features/gfpfh.hpp"

namespace pk = pointkit;
using pk::testing::ParityCloud;

namespace {

std::vector<float> pcl_gfpfh(const ParityCloud& c, const std::vector<uint32_t>& labels,
                             double leaf) {
    pcl::PointCloud<pcl::PointXYZL>::Ptr lab(new pcl::PointCloud<pcl::PointXYZL>);
    for (std::size_t i = 0; i < c.xyz->size(); ++i) {
        pcl::PointXYZL p;
        p.x = (*c.xyz)[i].x;
        p.y = (*c.xyz)[i].y;
        p.z = (*c.xyz)[i].z;
        p.label = labels[i];
        lab->push_back(p);
    }
    pcl::GFPFHEstimation<pcl::PointXYZ, pcl::PointXYZL, pcl::GFPFHSignature16> gfpfh;
    gfpfh.setInputCloud(c.xyz);
    gfpfh.setInputLabels(lab);
    gfpfh.setOctreeLeafSize(leaf);
    gfpfh.setNumberOfClasses(16);
    pcl::PointCloud<pcl::GFPFHSignature16> out;
    gfpfh.compute(out);
    return {out[0].histogram, out[0].histogram + pk::kGfpfhSize};
}

TEST(GfpfhParity, MatchesPclWithSurfaceTypeAndRandomLabels) {
    POINTKIT_REQUIRE_DATA(pk::testing::kBun0);
    POINTKIT_REQUIRE_DATA(pk::testing::kMilkModel);
    POINTKIT_REQUIRE_DATA(pk::testing::kMugScene);
    const std::vector<ParityCloud> clouds = pk::testing::load_parity_clouds();
    ASSERT_GE(clouds.size(), 3u);
    int compared = 0;
    for (const ParityCloud& c : clouds) {
        const pk::KdTree tree(c.cloud);
        std::vector<uint32_t> random(c.cloud.size());
        std::mt19937 rng(7);
        for (auto& l : random) l = static_cast<uint32_t>(rng() % 17);  // 0 (empty-like) .. 16
        const std::vector<std::pair<std::string, std::vector<uint32_t>>> labellings = {
            {"rsd types", pk::rsd_surface_labels(c.cloud, tree, 0.01f)}, {"random", random}};
        for (const auto& [name, labels] : labellings) {
            for (const double leaf : {0.01, 0.02}) {
                const auto got = pk::compute_gfpfh(c.cloud, labels, {.leaf_size = leaf});
                const std::vector<float> ref = pcl_gfpfh(c, labels, leaf);
                const double rel = pk::testing::relative_l1(got.descriptors.row(0), ref);
                std::printf("GFPFH %-16s %-9s leaf %.2f: rel L1 %.3g (%.0f lines)\n",
                            c.label.c_str(), name.c_str(), leaf, rel,
                            std::accumulate(ref.begin(), ref.end(), 0.0));
                EXPECT_LE(rel, 1e-3) << c.label << " " << name << " leaf " << leaf;
                ++compared;
            }
        }
    }
    EXPECT_GE(compared, 12);
}

}  // namespace
