// SPDX-License-Identifier: BSD-3-Clause
// `pointkit features rops`: on a mesh given (OFF, PLY) and on one built from a cloud by greedy
// projection; the PCD it writes (histogram[135], PCL's Histogram<135>), key points, the mesh
// written with --mesh-out, and the one-line summary.
#include <gtest/gtest.h>

#include <cmath>
#include <filesystem>
#include <string>

#include "cli_run.hpp"
#include "pointkit/io/point_cloud_io.hpp"
#include "test_data.hpp"

namespace pk = pointkit;
namespace fs = std::filesystem;

using pointkit::testing::CliRun;
using pointkit::testing::count_lines;
using pointkit::testing::run_cli;
using pointkit::testing::scratch;

namespace {

constexpr int kGrid = 30;
constexpr float kStep = 0.005f;

/// A 30 x 30 height field (5 mm spacing), two triangles per cell, as a mesh file `name`.
fs::path height_field_mesh(const std::string& name) {
    const fs::path out = scratch() / name;
    if (!fs::exists(out)) {
        pk::Mesh m;
        for (int i = 0; i < kGrid; ++i)
            for (int j = 0; j < kGrid; ++j) {
                const float x = kStep * static_cast<float>(i);
                const float y = kStep * static_cast<float>(j);
                m.vertices.emplace_back(x, y, 0.01f * std::sin(40.0f * x) * std::cos(30.0f * y));
            }
        for (int i = 0; i + 1 < kGrid; ++i)
            for (int j = 0; j + 1 < kGrid; ++j) {
                const int a = i * kGrid + j;
                m.triangles.emplace_back(a, a + kGrid, a + 1);
                m.triangles.emplace_back(a + 1, a + kGrid, a + kGrid + 1);
            }
        pk::write_mesh(out, m);
    }
    return out;
}

std::string fields_of(const fs::path& file) {
    std::string fields;
    for (const auto& f : pk::inspect_cloud_file(file).fields)
        fields += f.name + "[" + std::to_string(f.count) + "] ";
    return fields;
}

void expect_unit_l1(const pk::Descriptors& d) {
    for (std::size_t i = 0; i < d.rows(); ++i) {
        if (!d.is_valid(i)) continue;
        double s = 0;
        for (const float v : d.row(i)) s += std::fabs(static_cast<double>(v));
        EXPECT_NEAR(s, 1.0, 1e-4) << i;
    }
}

}  // namespace

TEST(CliRops, OnAGivenMeshEveryVertex) {
    for (const std::string name : {"rops_field.off", "rops_field.ply"}) {
        const fs::path out = scratch() / (name + ".rops.pcd");
        const CliRun r = run_cli("features rops '" + height_field_mesh(name).string() + "' -o '" +
                                 out.string() + "' --radius 0.02");
        ASSERT_EQ(r.code, 0) << r.err;
        EXPECT_EQ(count_lines(r.out), 1) << r.out;
        EXPECT_NE(r.out.find("mesh given: 900 vertices, 1682 triangles"), std::string::npos)
            << r.out;
        EXPECT_EQ(r.err, "");
        EXPECT_EQ(fields_of(out), "histogram[135] ");  // PCL's Histogram<135>
        const pk::Descriptors d = pk::read_descriptors(out);
        EXPECT_EQ(d.name, "rops");
        ASSERT_EQ(d.rows(), static_cast<std::size_t>(kGrid * kGrid));
        EXPECT_EQ(d.count_invalid(), 0u);
        expect_unit_l1(d);
    }
}

TEST(CliRops, OnAMeshBuiltFromTheCloudAtKeyPoints) {
    const fs::path cloud = scratch() / "rops_sphere.pcd";
    const CliRun g =
        run_cli("generate sphere -o '" + cloud.string() + "' --points 3000 --size 0.1 --seed 5");
    ASSERT_EQ(g.code, 0) << g.err;
    const fs::path out = scratch() / "rops_sphere_keys.pcd";
    const fs::path mesh = scratch() / "rops_sphere_mesh.ply";
    const CliRun r = run_cli("features rops '" + cloud.string() + "' -o '" + out.string() +
                             "' --radius 0.03 --mesh-radius 0.02 --keypoints uniform:0.03 "
                             "--mesh-out '" +
                             mesh.string() + "'");
    ASSERT_EQ(r.code, 0) << r.err;
    EXPECT_EQ(count_lines(r.out), 1) << r.out;
    EXPECT_NE(r.out.find("greedy mesh r 0.02 m"), std::string::npos) << r.out;
    EXPECT_NE(r.out.find("key points"), std::string::npos) << r.out;
    const pk::Descriptors d = pk::read_descriptors(out);
    EXPECT_EQ(d.name, "rops");
    EXPECT_EQ(d.dim, 135);
    ASSERT_GT(d.rows(), 5u);
    EXPECT_LT(d.rows(), 3000u);
    EXPECT_LT(d.count_invalid(), d.rows() / 10 + 1);
    expect_unit_l1(d);
    const pk::Mesh m = pk::read_mesh(mesh);
    EXPECT_GT(m.triangles.size(), 3000u);
}

TEST(CliRops, BadInputIsAOneLineError) {
    const fs::path out = scratch() / "rops_bad.pcd";
    const CliRun r = run_cli("features rops '" + height_field_mesh("rops_field.off").string() +
                             "' -o '" + out.string() + "' --radius 0.02 --bins 0");
    EXPECT_EQ(r.code, 2) << r.out;
    EXPECT_FALSE(fs::exists(out));
    // A cloud too sparse for the triangulation radius.
    const fs::path cloud = scratch() / "rops_sparse.pcd";
    ASSERT_EQ(
        run_cli("generate sphere -o '" + cloud.string() + "' --points 50 --size 1 --seed 2").code,
        0);
    const CliRun s =
        run_cli("features rops '" + cloud.string() + "' -o '" + out.string() + "' --radius 0.01");
    EXPECT_EQ(s.code, 2) << s.out;
    EXPECT_EQ(count_lines(s.err), 1) << s.err;
    EXPECT_NE(s.err.find("no triangle"), std::string::npos) << s.err;
    EXPECT_FALSE(fs::exists(out));
}
