// SPDX-License-Identifier: BSD-3-Clause
// pointkit render: view-sphere training views and virtual turntable frames, written as PCD files
// with a poses file.
#include <gtest/gtest.h>

#include <cmath>
#include <filesystem>
#include <fstream>
#include <sstream>
#include <string>
#include <vector>

#include "cli_run.hpp"
#include "pointkit/io/point_cloud_io.hpp"
#include "pointkit/render/icosphere.hpp"

namespace pk = pointkit;
namespace fs = std::filesystem;

using pointkit::testing::count_lines;
using pointkit::testing::run_cli;
using pointkit::testing::scratch;
using pointkit::testing::slurp;

namespace {

/// Data lines of poses.txt: file name and the numbers after it.
std::vector<std::pair<std::string, std::vector<double>>> read_poses(const fs::path& p) {
    std::vector<std::pair<std::string, std::vector<double>>> rows;
    std::istringstream in(slurp(p));
    std::string line;
    while (std::getline(in, line)) {
        if (line.empty() || line[0] == '#') continue;
        std::istringstream words(line);
        std::string name;
        words >> name;
        std::vector<double> v;
        double x = 0.0;
        while (words >> x) v.push_back(x);
        rows.emplace_back(name, v);
    }
    return rows;
}

Eigen::Isometry3f pose(const std::vector<double>& v, std::size_t offset) {
    Eigen::Matrix4f M;
    for (int r = 0; r < 4; ++r)
        for (int c = 0; c < 4; ++c)
            M(r, c) = static_cast<float>(v[offset + static_cast<std::size_t>(4 * r + c)]);
    return Eigen::Isometry3f(M);
}

fs::path sphere_mesh(float radius) {
    const fs::path p = scratch() / ("render_sphere_" + std::to_string(radius) + ".ply");
    if (!fs::exists(p))
        pk::write_mesh(p, pk::make_icosphere(4, radius, Eigen::Vector3f(0.1f, 0.2f, 0.3f)));
    return p;
}

}  // namespace

TEST(CliRender, ViewsWithPosesReproduceTheMesh) {
    const fs::path dir = scratch() / "render_views";
    fs::remove_all(dir);
    const pk::testing::CliRun r = run_cli("render '" + sphere_mesh(0.5f).string() + "' -o '" +
                                          dir.string() + "' --level 0 --resolution 64");
    ASSERT_EQ(r.code, 0) << r.err;
    EXPECT_NE(r.out.find("20 views"), std::string::npos) << r.out;
    const auto rows = read_poses(dir / "poses.txt");
    ASSERT_EQ(rows.size(), 20u);
    for (const auto& [name, v] : rows) {
        ASSERT_EQ(v.size(), 17u) << name;  // 16 matrix entries + visible fraction
        const pk::PointCloud cloud = pk::read_point_cloud(dir / name);
        ASSERT_GT(cloud.size(), 500u) << name;
        const Eigen::Isometry3f T = pose(v, 0);
        for (const auto& p : cloud.positions) {
            const Eigen::Vector3f q = T * p;
            EXPECT_NEAR((q - Eigen::Vector3f(0.1f, 0.2f, 0.3f)).norm(), 0.5f, 2e-3f)
                << name;  // facets
        }
    }
    // --views 80 is level 1; --model-frame writes model coordinates directly.
    const fs::path dir80 = scratch() / "render_views80";
    fs::remove_all(dir80);
    ASSERT_EQ(run_cli("render '" + sphere_mesh(0.5f).string() + "' -o '" + dir80.string() +
                      "' --views 80 --resolution 32 --model-frame -q")
                  .code,
              0);
    EXPECT_EQ(read_poses(dir80 / "poses.txt").size(), 80u);
    const pk::PointCloud v0 = pk::read_point_cloud(dir80 / "view_079.pcd");
    ASSERT_FALSE(v0.empty());
    EXPECT_NEAR((v0.positions[0] - Eigen::Vector3f(0.1f, 0.2f, 0.3f)).norm(), 0.5f, 3e-3f);
}

TEST(CliRender, KinectViewsAreQuantisedAndOrganized) {
    const fs::path dir = scratch() / "render_kinect";
    fs::remove_all(dir);
    ASSERT_EQ(run_cli("render '" + sphere_mesh(1.0f).string() + "' -o '" + dir.string() +
                      "' --level 0 --resolution 48 --sensor kinect2 --organized --seed 4 -q")
                  .code,
              0);
    const pk::PointCloud c = pk::read_point_cloud(dir / "view_000.pcd");
    EXPECT_EQ(c.width, 48u);
    EXPECT_EQ(c.height, 48u);
    std::size_t n = 0;
    for (const auto& p : c.positions) {
        if (!pk::is_finite(p)) continue;
        EXPECT_NEAR(p.z() * 1000.0f, std::round(p.z() * 1000.0f), 2e-3f);
        ++n;
    }
    EXPECT_GT(n, 500u);
}

TEST(CliRender, TurntableFrames) {
    const fs::path dir = scratch() / "render_turntable";
    fs::remove_all(dir);
    const pk::testing::CliRun r = run_cli("render '" + sphere_mesh(0.2f).string() + "' -o '" +
                                          dir.string() + "' --turntable --frames 4 --organized");
    ASSERT_EQ(r.code, 0) << r.err;
    const auto rows = read_poses(dir / "poses.txt");
    ASSERT_EQ(rows.size(), 4u);
    EXPECT_DOUBLE_EQ(rows[1].second[0], 90.0);
    const pk::PointCloud f = pk::read_point_cloud(dir / "frame_002.pcd");
    EXPECT_EQ(f.width, 512u);
    EXPECT_EQ(f.height, 424u);
    EXPECT_GT(f.size() - f.count_invalid(), 50000u);  // object, table and wall
    EXPECT_TRUE(fs::exists(dir / "object_placed.ply"));
    // The object's points map into the placed object's frame by the inverse ground-truth pose:
    // the ball (radius 0.2, resting on the table) is centred at (0, 0.2, 0) there.
    const Eigen::Isometry3f T_object_camera = pose(rows[2].second, 1).inverse();
    std::size_t on_ball = 0;
    for (const auto& p : f.positions)
        if (pk::is_finite(p) &&
            std::abs(((T_object_camera * p) - Eigen::Vector3f(0, 0.2f, 0)).norm() - 0.2f) < 0.01f)
            ++on_ball;
    EXPECT_GT(on_ball, 3000u);
}

TEST(CliRender, BadInputsExitTwoWithOneLine) {
    const fs::path dir = scratch() / "render_bad";
    const pk::testing::CliRun views =
        run_cli("render '" + sphere_mesh(0.5f).string() + "' -o '" + dir.string() + "' --views 81");
    EXPECT_EQ(views.code, 2);
    EXPECT_EQ(count_lines(views.err), 1) << views.err;
    EXPECT_NE(views.err.find("--views 81"), std::string::npos) << views.err;
    EXPECT_EQ(run_cli("render /nonexistent/mesh.off -o '" + dir.string() + "'").code, 2);
    EXPECT_EQ(
        run_cli("render '" + sphere_mesh(0.5f).string() + "' -o '" + dir.string() + "' --frames 3")
            .code,
        2);
    const fs::path bad_mesh = scratch() / "render_bad.off";
    std::ofstream(bad_mesh) << "OFF\n3 1 0\n0 0 0\n";
    const pk::testing::CliRun corrupt =
        run_cli("render '" + bad_mesh.string() + "' -o '" + dir.string() + "'");
    EXPECT_EQ(corrupt.code, 2);
    EXPECT_EQ(count_lines(corrupt.err), 1) << corrupt.err;
}
