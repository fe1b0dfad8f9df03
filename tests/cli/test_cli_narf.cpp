// SPDX-License-Identifier: BSD-3-Clause
// `pointkit range-image`, `pointkit keypoints narf` and `pointkit features narf` on the milk
// scene (0.5 deg, the scene's camera looks along -z: --viewpoint with a half turn about x).
#include <gtest/gtest.h>

#include <cmath>
#include <filesystem>
#include <sstream>
#include <string>
#include <vector>

#include "cli_run.hpp"
#include "pointkit/io/point_cloud_io.hpp"
#include "test_data.hpp"

namespace pk = pointkit;
namespace fs = std::filesystem;

using pointkit::testing::CliRun;
using pointkit::testing::count_lines;
using pointkit::testing::run_cli;
using pointkit::testing::scratch;
using pointkit::testing::slurp;

namespace {

constexpr const char* kScene =
    "pcl-tutorials/correspondence_grouping/milk_cartoon_all_small_clorox.pcd";
constexpr const char* kView = " --viewpoint 0,0,0,0,1,0,0 --resolution 0.5";

/// "<command> '<scene>' -o '<out>' <args> <kView>" (built with += to dodge GCC 12's -Wrestrict
/// false positive on chained operator+ of temporaries).
std::string command(const std::string& cmd, const fs::path& out, const std::string& args,
                    bool view = true) {
    std::string s = cmd;
    s += " '";
    s += pk::testing::data_path(kScene).string();
    s += "' -o '";
    s += out.string();
    s += "' ";
    s += args;
    if (view) s += kView;
    return s;
}

}  // namespace

TEST(CliNarf, RangeImageAsPcdAndPng) {
    POINTKIT_REQUIRE_DATA(kScene);
    const fs::path pcd = scratch() / "narf_range.pcd";
    const CliRun r = run_cli(command("range-image", pcd, ""));
    ASSERT_EQ(r.code, 0) << r.err;
    EXPECT_EQ(count_lines(r.out), 1) << r.out;
    EXPECT_NE(r.out.find("range image 121 x 95"), std::string::npos) << r.out;
    const pk::PointCloud image = pk::read_point_cloud(pcd);
    EXPECT_EQ(image.width, 121u);
    EXPECT_EQ(image.height, 95u);
    EXPECT_NE(image.find_extra("range"), nullptr);

    const fs::path png = scratch() / "narf_range.png";
    const CliRun p = run_cli(command("range-image", png, ""));
    ASSERT_EQ(p.code, 0) << p.err;
    const std::string bytes = slurp(png);
    ASSERT_GT(bytes.size(), 8u);
    EXPECT_EQ(bytes[1], 'P');
    EXPECT_EQ(bytes[2], 'N');
    EXPECT_EQ(bytes[3], 'G');
}

TEST(CliNarf, KeypointsAndDescriptors) {
    POINTKIT_REQUIRE_DATA(kScene);
    const fs::path keys = scratch() / "narf_keys.pcd";
    const fs::path idx = scratch() / "narf_keys.txt";
    const CliRun k = run_cli(
        command("keypoints narf", keys, "--support 0.2 --indices-out '" + idx.string() + "'"));
    ASSERT_EQ(k.code, 0) << k.err;
    EXPECT_EQ(count_lines(k.out), 1) << k.out;
    const pk::PointCloud kp = pk::read_point_cloud(keys);
    EXPECT_GT(kp.size(), 5u);
    ASSERT_EQ(kp.intensities.size(), kp.size());
    std::istringstream s(slurp(idx));
    std::size_t lines = 0;
    int i = 0;
    while (s >> i) ++lines;
    EXPECT_EQ(lines, kp.size());

    const fs::path narf = scratch() / "narf36.pcd";
    const CliRun f = run_cli(command("features narf", narf, "--support 0.2"));
    ASSERT_EQ(f.code, 0) << f.err;
    EXPECT_EQ(count_lines(f.out), 1) << f.out;
    const pk::Descriptors d = pk::read_descriptors(narf);
    EXPECT_EQ(d.dim, 36);
    EXPECT_EQ(d.rows(), kp.size());
}

TEST(CliNarf, BadInputExitsTwo) {
    POINTKIT_REQUIRE_DATA(kScene);
    const fs::path out = scratch() / "narf_bad.txt";
    const CliRun r = run_cli(command("range-image", out, ""));
    EXPECT_EQ(r.code, 2);
    EXPECT_EQ(count_lines(r.err), 1) << r.err;
    const CliRun v =
        run_cli(command("keypoints narf", out, "--support 0.2 --viewpoint 1,2,3", false));
    EXPECT_NE(v.code, 0);
    const CliRun m = run_cli(command("features narf", out, "", false));  // --support missing
    EXPECT_NE(m.code, 0);
}
