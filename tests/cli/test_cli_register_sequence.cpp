// SPDX-License-Identifier: BSD-3-Clause
// `pointkit register-sequence` on two Stanford bunny scans, and its errors.
#include <gtest/gtest.h>

#include <filesystem>
#include <sstream>
#include <string>

#include "cli_run.hpp"

using pointkit::testing::run_cli;
using pointkit::testing::scratch;

TEST(CliRegisterSequence, TwoBunnyScansWritePosesAndFusedCloud) {
    POINTKIT_REQUIRE_DATA("stanford-bunny-scans/bun045.ply");
    const std::string a = pointkit::testing::data_path("stanford-bunny-scans/bun000.ply").string();
    const std::string b = pointkit::testing::data_path("stanford-bunny-scans/bun045.ply").string();
    const auto fused = scratch() / "fused.pcd";
    const auto poses = scratch() / "poses.txt";
    const auto r =
        run_cli("-q register-sequence " + a + " " + b + " -o " + fused.string() + " --poses " +
                poses.string() + " --viewpoint 0,0,1 --iterations 2000 --fuse-voxel 0.002");
    ASSERT_EQ(r.code, 0) << r.err;
    ASSERT_TRUE(std::filesystem::exists(fused));
    std::istringstream lines(pointkit::testing::slurp(poses));
    std::string header, first, second;
    std::getline(lines, header);
    std::getline(lines, first);
    std::getline(lines, second);
    EXPECT_EQ(header[0], '#');
    EXPECT_EQ(first, a + " 0 0 0 0 0 0 1");
    // bun045 is about 34 degrees about y from bun000 (bun.conf): qy ~ +-0.29.
    std::istringstream s(second);
    std::string file;
    double tx, ty, tz, qx, qy, qz, qw;
    s >> file >> tx >> ty >> tz >> qx >> qy >> qz >> qw;
    EXPECT_EQ(file, b);
    EXPECT_NEAR(std::abs(qy), 0.2946, 0.01) << second;
    const auto info = run_cli("info " + fused.string());
    EXPECT_EQ(info.code, 0);
}

TEST(CliRegisterSequence, BadInputIsOneLineExitTwo) {
    const auto missing =
        run_cli("register-sequence /nonexistent/a.pcd -o " + (scratch() / "x.pcd").string());
    EXPECT_EQ(missing.code, 2);
    const auto cloud = scratch() / "one.pcd";
    ASSERT_EQ(run_cli("generate sphere -o " + cloud.string() + " --points 500").code, 0);
    const auto bad_prior = run_cli("register-sequence " + cloud.string() + " -o " +
                                   (scratch() / "y.pcd").string() + " --prior spin:1,2");
    EXPECT_EQ(bad_prior.code, 2);
    EXPECT_NE(bad_prior.err.find("--prior"), std::string::npos) << bad_prior.err;
    EXPECT_EQ(pointkit::testing::count_lines(bad_prior.err), 1) << bad_prior.err;
    EXPECT_FALSE(std::filesystem::exists(scratch() / "y.pcd"));
}
