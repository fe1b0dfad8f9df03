// SPDX-License-Identifier: BSD-3-Clause
// Every .pcd and .ply file of the shared real data loads, and round-trips through every PCD
// encoding and PLY with identical values. Skipped when the data folder is absent.
#include <gtest/gtest.h>

#include <filesystem>

#include "io_test_util.hpp"
#include "pointkit/io/pcd.hpp"
#include "pointkit/io/ply.hpp"
#include "pointkit/io/point_cloud_io.hpp"
#include "test_data.hpp"

namespace pk = pointkit;
namespace fs = std::filesystem;

namespace {

std::vector<fs::path> data_files() {
    std::vector<fs::path> files;
    if (!fs::exists(pk::testing::data_root())) return files;
    for (const auto& e : fs::recursive_directory_iterator(pk::testing::data_root())) {
        const auto ext = e.path().extension().string();
        if (e.is_regular_file() && (ext == ".pcd" || ext == ".ply")) files.push_back(e.path());
    }
    std::sort(files.begin(), files.end());
    return files;
}

TEST(RealData, EveryCloudLoadsAndRoundTrips) {
    const auto files = data_files();
    if (files.empty()) GTEST_SKIP() << "shared data not found: " << pk::testing::data_root();
    for (const auto& path : files) {
        SCOPED_TRACE(path.string());
        const auto cloud = pk::read_point_cloud(path);
        const auto info = pk::inspect_cloud_file(path);
        ASSERT_EQ(cloud.size(), info.points);
        ASSERT_GT(cloud.size(), 0u);
        cloud.validate();
        for (auto enc : {pk::PcdEncoding::kAscii, pk::PcdEncoding::kBinary,
                         pk::PcdEncoding::kBinaryCompressed})
            pk::testing::expect_same_cloud(
                cloud, pk::read_pcd_from_memory(pk::write_pcd_to_memory(cloud, enc)));
        pk::testing::expect_same_cloud(cloud,
                                       pk::read_ply_from_memory(pk::write_ply_to_memory(cloud)),
                                       {.layout = false, .extra_types = false});
    }
}

TEST(RealData, KnownFilesHaveExpectedContent) {
    POINTKIT_REQUIRE_DATA("pcl-test/bun0.pcd");
    const auto bun = pk::read_point_cloud(pk::testing::data_path("pcl-test/bun0.pcd"));
    EXPECT_EQ(bun.size(), 397u);
    EXPECT_TRUE(bun.has_normals());
    EXPECT_TRUE(bun.has_curvatures());
    POINTKIT_REQUIRE_DATA("pcl-test/table_scene_mug_stereo_textured.pcd");
    const auto mug = pk::read_point_cloud(
        pk::testing::data_path("pcl-test/table_scene_mug_stereo_textured.pcd"));
    EXPECT_EQ(mug.width, 640u);
    EXPECT_EQ(mug.height, 480u);
    EXPECT_TRUE(mug.has_colors());
    EXPECT_GT(mug.count_invalid(), 0u);
    POINTKIT_REQUIRE_DATA("pcl-tutorials/template_alignment/object_template_0.pcd");
    const auto tpl = pk::read_point_cloud(
        pk::testing::data_path("pcl-tutorials/template_alignment/object_template_0.pcd"));
    EXPECT_TRUE(tpl.extra_fields.empty());  // `_` padding dropped
}

TEST(RealData, StanfordScansLoadAsCloudsAndMeshes) {
    POINTKIT_REQUIRE_DATA("stanford-bunny-scans/bun000.ply");
    const auto cloud =
        pk::read_point_cloud(pk::testing::data_path("stanford-bunny-scans/bun000.ply"));
    EXPECT_EQ(cloud.size(), 40256u);
    const auto mesh = pk::read_mesh(pk::testing::data_path("stanford-bunny-scans/bun000.ply"));
    EXPECT_EQ(mesh.vertices.size(), 40256u);
    EXPECT_TRUE(mesh.triangles.empty());  // range_grid is not a face element
}

}  // namespace
