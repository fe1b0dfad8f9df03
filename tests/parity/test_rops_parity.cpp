// SPDX-License-Identifier: BSD-3-Clause
// pointkit::compute_rops against pcl::ROPSEstimation on PCL's RoPS tutorial data (a scan, its
// triangulation, 1000 key points; support radius 0.0285, 5 bins, 3 rotations): relative L1 <= 1e-3
// for >= 99% of key points, NaN in the same rows, the rest explained. pointkit's rows are compared
// as PCL reads them back from the PCD pointkit writes (pcl::io::loadPCDFile into Histogram<135>).
#include <gtest/gtest.h>

#include <cmath>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <string>
#include <vector>

#include <pcl/features/rops_estimation.h>
#include <pcl/io/pcd_io.h>
#include <pcl/point_types.h>
#include <pcl/search/kdtree.h>

#include "pointkit/features/rops.hpp"
#include "pointkit/io/point_cloud_io.hpp"
#include "test_data.hpp"

// PCL declares no field list for Histogram<N>; users register the sizes they need like this.
POINT_CLOUD_REGISTER_POINT_STRUCT(pcl::Histogram<135>, (float[135], histogram, histogram))

namespace pk = pointkit;

namespace {

struct RopsData {
    pcl::PointCloud<pcl::PointXYZ>::Ptr cloud{new pcl::PointCloud<pcl::PointXYZ>};
    std::vector<pcl::Vertices> triangles;
    pcl::IndicesPtr indices{new pcl::Indices};
    pk::Mesh mesh;
    std::vector<int> queries;
};

RopsData load() {
    RopsData d;
    EXPECT_EQ(pcl::io::loadPCDFile(pk::testing::data_path("pcl-tutorials/rops/points.pcd").string(),
                                   *d.cloud),
              0);
    std::ifstream tri(pk::testing::data_path("pcl-tutorials/rops/triangles.txt"));
    int a = 0, b = 0, c = 0;
    // The file numbers vertices from 1 (its largest index is the point count): shift to 0-based.
    while (tri >> a >> b >> c) {
        --a;
        --b;
        --c;
        pcl::Vertices v;
        v.vertices = {static_cast<pcl::index_t>(a), static_cast<pcl::index_t>(b),
                      static_cast<pcl::index_t>(c)};
        d.triangles.push_back(v);
        d.mesh.triangles.emplace_back(a, b, c);
    }
    std::ifstream idx(pk::testing::data_path("pcl-tutorials/rops/indices.txt"));
    int i = 0;
    while (idx >> i) {
        d.indices->push_back(i);
        d.queries.push_back(i);
    }
    for (const auto& p : *d.cloud) d.mesh.vertices.emplace_back(p.x, p.y, p.z);
    return d;
}

}  // namespace

TEST(RopsParity, MatchesPclOnTheTutorialScan) {
    POINTKIT_REQUIRE_DATA("pcl-tutorials/rops/points.pcd");
    const RopsData d = load();
    ASSERT_EQ(d.mesh.triangles.size(), 57619u);
    ASSERT_EQ(d.queries.size(), 1000u);
    constexpr float kRadius = 0.0285f;

    pcl::ROPSEstimation<pcl::PointXYZ, pcl::Histogram<135>> est;
    pcl::search::KdTree<pcl::PointXYZ>::Ptr pcl_tree(new pcl::search::KdTree<pcl::PointXYZ>);
    est.setInputCloud(d.cloud);
    est.setSearchSurface(d.cloud);
    est.setIndices(d.indices);
    est.setSearchMethod(pcl_tree);
    est.setRadiusSearch(kRadius);
    est.setSupportRadius(kRadius);
    est.setTriangles(d.triangles);
    est.setNumberOfPartitionBins(5);
    est.setNumberOfRotations(3);
    pcl::PointCloud<pcl::Histogram<135>> expected;
    est.compute(expected);
    ASSERT_EQ(expected.size(), d.queries.size());

    const pk::KdTree tree(d.mesh.vertices);
    const auto got = pk::compute_rops(d.mesh, tree, {.support_radius = kRadius}, d.queries);
    ASSERT_EQ(got.descriptors.rows(), d.queries.size());
    EXPECT_EQ(got.descriptors.name, "rops");

    // The file pointkit writes loads into PCL's type with the same values, bit for bit (NaN rows
    // included); the comparison below uses what PCL read.
    const auto dir = pk::testing::temp_dir("parity-rops");
    const auto path = dir / "rops.pcd";
    pk::write_descriptors(path, got.descriptors);
    pcl::PointCloud<pcl::Histogram<135>> loaded;
    ASSERT_EQ(pcl::io::loadPCDFile(path.string(), loaded), 0);
    ASSERT_EQ(loaded.size(), d.queries.size());
    for (std::size_t r = 0; r < loaded.size(); ++r) {
        const auto row = got.descriptors.row(r);
        for (int k = 0; k < 135; ++k) {
            const float a = loaded[r].histogram[k];
            const float b = row[static_cast<std::size_t>(k)];
            ASSERT_TRUE(std::memcmp(&a, &b, sizeof a) == 0 || (std::isnan(a) && std::isnan(b)))
                << r << " " << k;
        }
    }
    std::filesystem::remove_all(dir);

    int agree = 0;
    int nan_mismatch = 0;
    double worst = 0.0;
    for (std::size_t r = 0; r < d.queries.size(); ++r) {
        const float* e = expected[r].histogram;
        const bool pcl_nan = !std::isfinite(e[0]);
        const float* g = loaded[r].histogram;
        if (pcl_nan != !std::isfinite(g[0])) {
            ++nan_mismatch;
            continue;
        }
        if (pcl_nan) {
            ++agree;
            continue;
        }
        double diff = 0.0;
        double norm = 0.0;
        for (int k = 0; k < 135; ++k) {
            diff += std::abs(static_cast<double>(g[k]) - e[k]);
            norm += std::abs(static_cast<double>(e[k]));
        }
        const double rel = diff / std::max(norm, 1e-30);
        worst = std::max(worst, rel);
        agree += rel <= 1e-3 ? 1 : 0;
    }
    EXPECT_EQ(nan_mismatch, 0);
    EXPECT_GE(agree, static_cast<int>(0.99 * static_cast<double>(d.queries.size())))
        << agree << " of " << d.queries.size() << " rows within 1e-3; worst " << worst;
    std::printf("RoPS parity: %d of %zu rows within relative L1 1e-3 (worst %.3g), %zu invalid\n",
                agree, d.queries.size(), worst, got.invalid);
}
