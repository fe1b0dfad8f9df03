// SPDX-License-Identifier: BSD-3-Clause
// `pointkit keypoints` and `pointkit features`: outputs, summaries (one line, counts, never one
// message per point), indices files, normals computed when absent, and bad input.
#include <gtest/gtest.h>

#include <algorithm>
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

fs::path sphere_file() {
    const fs::path in = scratch() / "kp_sphere.pcd";
    if (!fs::exists(in)) {
        const CliRun g =
            run_cli("generate sphere -o '" + in.string() + "' --points 5000 --size 0.1 --seed 3");
        EXPECT_EQ(g.code, 0) << g.err;
    }
    return in;
}

std::vector<int> read_indices(const fs::path& p) {
    std::istringstream s(slurp(p));
    std::vector<int> v;
    int i = 0;
    while (s >> i) v.push_back(i);
    return v;
}

}  // namespace

TEST(CliKeypoints, UniformWritesPointsAndIndices) {
    const fs::path in = sphere_file();
    const fs::path out = scratch() / "kp_uniform.pcd";
    const fs::path idx = scratch() / "kp_uniform.txt";
    const CliRun r = run_cli("keypoints uniform '" + in.string() + "' -o '" + out.string() +
                             "' --radius 0.03 --indices-out '" + idx.string() + "'");
    ASSERT_EQ(r.code, 0) << r.err;
    EXPECT_EQ(count_lines(r.out), 1) << r.out;
    EXPECT_NE(r.out.find("key points"), std::string::npos) << r.out;
    const pk::PointCloud input = pk::read_point_cloud(in);
    const pk::PointCloud keys = pk::read_point_cloud(out);
    const std::vector<int> indices = read_indices(idx);
    ASSERT_FALSE(indices.empty());
    ASSERT_EQ(indices.size(), keys.size());
    for (std::size_t k = 0; k < indices.size(); ++k)
        EXPECT_EQ(keys.positions[k], input.positions[static_cast<std::size_t>(indices[k])]);
    EXPECT_TRUE(std::is_sorted(indices.begin(), indices.end()));
}

TEST(CliKeypoints, IssAndHarrisWriteResponses) {
    const fs::path in = sphere_file();
    for (const std::string det : {"iss", "harris"}) {
        const fs::path out = scratch() / ("kp_" + det + ".pcd");
        const std::string extra = det == "harris" ? " --radius 0.02 --method tomasi" : "";
        const CliRun r = run_cli("keypoints " + det + " '" + in.string() + "' -o '" + out.string() +
                                 "'" + extra);
        ASSERT_EQ(r.code, 0) << det << ": " << r.err;
        EXPECT_EQ(count_lines(r.out), 1) << r.out;
        const pk::PointCloud keys = pk::read_point_cloud(out);
        EXPECT_TRUE(keys.has_intensities()) << det;
    }
}

TEST(CliKeypoints, BadInputIsOneLineExitTwo) {
    const fs::path in = sphere_file();
    const CliRun missing = run_cli("keypoints iss /nonexistent.pcd -o /tmp/x.pcd");
    EXPECT_EQ(missing.code, 2);
    const CliRun bad =
        run_cli("features fpfh '" + in.string() + "' -o /tmp/x.pcd --radius 0.02 --keypoints sift");
    EXPECT_EQ(bad.code, 2);
    EXPECT_EQ(count_lines(bad.err), 1) << bad.err;
    const CliRun unknown = run_cli("features nosuch '" + in.string() + "' -o /tmp/x.pcd -r 0.02");
    EXPECT_EQ(unknown.code, 2);
}

TEST(CliFeatures, FpfhAtKeyPointsWithComputedNormals) {
    const fs::path in = sphere_file();  // no normals: the command computes them
    const fs::path out = scratch() / "kp_fpfh.pcd";
    const fs::path keys = scratch() / "kp_for_fpfh.txt";
    ASSERT_EQ(run_cli("keypoints uniform '" + in.string() + "' -o '" +
                      (scratch() / "kp_tmp.pcd").string() + "' --radius 0.015 --indices-out '" +
                      keys.string() + "'")
                  .code,
              0);
    const CliRun r = run_cli("features fpfh '" + in.string() + "' -o '" + out.string() +
                             "' --radius 0.03 --normal-radius 0.015 --keypoints uniform:0.015");
    ASSERT_EQ(r.code, 0) << r.err;
    EXPECT_EQ(count_lines(r.out), 1) << r.out;
    EXPECT_EQ(r.err, "");
    EXPECT_NE(r.out.find("rows written"), std::string::npos) << r.out;
    EXPECT_NE(r.out.find("invalid"), std::string::npos) << r.out;
    const pk::Descriptors d = pk::read_descriptors(out);
    EXPECT_EQ(d.name, "fpfh");
    EXPECT_EQ(d.dim, 33);
    EXPECT_EQ(d.rows(), read_indices(keys).size());
    // All points, PFH.
    const fs::path pfh = scratch() / "kp_pfh.pcd";
    const CliRun all = run_cli("features pfh '" + in.string() + "' -o '" + pfh.string() +
                               "' --radius 0.02 --normal-radius 0.01");
    ASSERT_EQ(all.code, 0) << all.err;
    EXPECT_EQ(pk::read_descriptors(pfh).rows(), 5000u);
}

TEST(CliFeatures, IsolatedPointsAreCountedNotPrinted) {
    // A sparse cloud where most points have no neighbour within the radius: many NaN rows, one
    // summary line, nothing on stderr.
    const fs::path in = scratch() / "kp_sparse.pcd";
    ASSERT_EQ(
        run_cli("generate sphere -o '" + in.string() + "' --points 300 --size 1 --seed 1").code, 0);
    const fs::path out = scratch() / "kp_sparse_fpfh.pcd";
    const CliRun r = run_cli("features fpfh '" + in.string() + "' -o '" + out.string() +
                             "' --radius 0.05 --normal-radius 0.2");
    ASSERT_EQ(r.code, 0) << r.err;
    EXPECT_EQ(count_lines(r.out), 1) << r.out;
    EXPECT_EQ(r.err, "");
    const pk::Descriptors d = pk::read_descriptors(out);
    EXPECT_GT(d.count_invalid(), 0u);
    EXPECT_NE(r.out.find(std::to_string(d.count_invalid()) + " invalid"), std::string::npos)
        << r.out;
}

TEST(CliFeatures, ShotCarriesItsLocalReferenceFrames) {
    const fs::path in = sphere_file();
    const fs::path out = scratch() / "kp_shot.pcd";
    const CliRun r = run_cli("features shot '" + in.string() + "' -o '" + out.string() +
                             "' --radius 0.04 --normal-radius 0.015 --keypoints uniform:0.03");
    ASSERT_EQ(r.code, 0) << r.err;
    const pk::Descriptors d = pk::read_descriptors(out);
    EXPECT_EQ(d.name, "shot");
    EXPECT_EQ(d.dim, 352);
    ASSERT_GT(d.rows(), 0u);
    ASSERT_EQ(d.frames.size(), 9 * d.rows()) << "rf[9] per row";
    // Each valid row's frame is orthonormal (a rotation), not the zeros of a missing frame.
    for (std::size_t i = 0; i < d.rows(); ++i) {
        if (!d.is_valid(i)) continue;
        Eigen::Matrix3f f;
        for (int k = 0; k < 9; ++k) f(k / 3, k % 3) = d.frames[9 * i + static_cast<std::size_t>(k)];
        EXPECT_NEAR((f * f.transpose() - Eigen::Matrix3f::Identity()).norm(), 0.0f, 1e-4f) << i;
    }
    const CliRun color = run_cli("features shot-color '" + in.string() + "' -o '" +
                                 (scratch() / "kp_shotc.pcd").string() + "' --radius 0.04");
    EXPECT_EQ(color.code, 2) << "no RGB in a generated sphere: one-line error";
    EXPECT_EQ(count_lines(color.err), 1) << color.err;
}
