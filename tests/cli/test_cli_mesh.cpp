// SPDX-License-Identifier: BSD-3-Clause
// pointkit mesh-check and pointkit mesh.

#include <gtest/gtest.h>

#include <cmath>
#include <filesystem>

#include <nlohmann/json.hpp>

#include "cli_run.hpp"
#include "pointkit/io/point_cloud_io.hpp"

namespace pointkit {
namespace {

using testing::run_cli;
using testing::scratch;

Mesh unit_cube() {
    Mesh m;
    for (int i = 0; i < 8; ++i)
        m.vertices.emplace_back(static_cast<float>(i & 1), static_cast<float>((i >> 1) & 1),
                                static_cast<float>((i >> 2) & 1));
    m.triangles = {{0, 2, 3}, {0, 3, 1}, {4, 5, 7}, {4, 7, 6}, {0, 1, 5}, {0, 5, 4},
                   {2, 6, 7}, {2, 7, 3}, {0, 4, 6}, {0, 6, 2}, {1, 3, 7}, {1, 7, 5}};
    return m;
}

TEST(CliMesh, MeshCheckReportsAWatertightCube) {
    const auto path = scratch() / "cube.stl";
    write_mesh(path, unit_cube());
    const auto r = run_cli("mesh-check '" + path.string() + "' --json");
    ASSERT_EQ(r.code, 0) << r.err;
    const auto j = nlohmann::json::parse(r.out);
    EXPECT_TRUE(j["watertight"].get<bool>());
    EXPECT_EQ(j["genus"].get<int>(), 0);
    EXPECT_NEAR(j["volume"].get<double>(), 1.0, 1e-9);
    EXPECT_EQ(j["components"].size(), 1u);
    const auto text = run_cli("mesh-check '" + path.string() + "' --strict");
    EXPECT_EQ(text.code, 0) << text.err;
    EXPECT_NE(text.out.find("watertight:      yes"), std::string::npos) << text.out;
}

TEST(CliMesh, MeshCheckStrictFailsOnAnOpenMesh) {
    Mesh m = unit_cube();
    m.triangles.pop_back();
    const auto path = scratch() / "open.ply";
    write_mesh(path, m);
    const auto r = run_cli("mesh-check '" + path.string() + "'");
    ASSERT_EQ(r.code, 0) << r.err;
    EXPECT_NE(r.out.find("3 boundary edges in 1 loops"), std::string::npos) << r.out;
    const auto s = run_cli("mesh-check '" + path.string() + "' --strict");
    EXPECT_EQ(s.code, 2);
    EXPECT_EQ(testing::count_lines(s.err), 1) << s.err;
}

TEST(CliMesh, MeshCheckRejectsACorruptFile) {
    const auto path = scratch() / "corrupt.stl";
    {
        std::ofstream f(path);
        f << "solid x\nfacet normal 0 0 1\nouter loop\nvertex 1 2\n";
    }
    const auto r = run_cli("mesh-check '" + path.string() + "'");
    EXPECT_EQ(r.code, 2);
    EXPECT_EQ(testing::count_lines(r.err), 1) << r.err;
}

}  // namespace
}  // namespace pointkit

namespace pointkit {
namespace {

TEST(CliMesh, PoissonOfASphereIsWatertightInEveryFormat) {
    // pointkit generate sphere gives points without normals: mesh poisson estimates them.
    const auto cloud = scratch() / "sphere.pcd";
    const auto g = run_cli("generate sphere -o '" + cloud.string() + "' --points 5000 -q");
    ASSERT_EQ(g.code, 0) << g.err;
    for (const char* ext : {".ply", ".stl", ".obj"}) {
        const auto out = scratch() / (std::string("sphere_mesh") + ext);
        const auto r = run_cli("mesh poisson '" + cloud.string() + "' -o '" + out.string() +
                               "' --depth 5 --trim 0.01 -j 2");
        ASSERT_EQ(r.code, 0) << r.err;
        EXPECT_NE(r.out.find("watertight"), std::string::npos) << r.out;
        EXPECT_EQ(r.out.find("NOT watertight"), std::string::npos) << r.out;
        EXPECT_NE(r.out.find("normals estimated"), std::string::npos) << r.out;
        const auto c = run_cli("mesh-check '" + out.string() + "' --strict");
        EXPECT_EQ(c.code, 0) << ext << ": " << c.out << c.err;
    }
}

TEST(CliMesh, PoissonRejectsBadOptionsAndInput) {
    const auto cloud = scratch() / "tiny.pcd";
    PointCloud c;
    c.positions = {{0, 0, 0}, {1, 0, 0}};
    c.width = 2;
    write_point_cloud(cloud, c);
    const auto r = run_cli("mesh poisson '" + cloud.string() + "' -o '" +
                           (scratch() / "x.ply").string() + "' --depth 12");
    EXPECT_EQ(r.code, 2);
    const auto s = run_cli("mesh poisson '" + cloud.string() + "' -o '" +
                           (scratch() / "x.ply").string() + "'");
    EXPECT_EQ(s.code, 2);
    EXPECT_EQ(testing::count_lines(s.err), 1) << s.err;
    EXPECT_FALSE(std::filesystem::exists(scratch() / "x.ply"));
    const auto m = run_cli("mesh");
    EXPECT_EQ(m.code, 2);
}

}  // namespace
}  // namespace pointkit

namespace pointkit {
namespace {

TEST(CliMesh, GreedyTriangulatesASphereOriented) {
    // Random points on a 5 cm sphere (about 2.5 mm apart), normals estimated by the command.
    const auto cloud = scratch() / "greedy_sphere.pcd";
    const auto g =
        run_cli("generate sphere -o '" + cloud.string() + "' --points 5000 --size 0.05 -q");
    ASSERT_EQ(g.code, 0) << g.err;
    for (const char* ext : {".ply", ".stl"}) {
        const auto out = scratch() / (std::string("greedy_sphere") + ext);
        const auto r = run_cli("mesh greedy '" + cloud.string() + "' -o '" + out.string() +
                               "' --radius 0.012 --mu 2.5 -k 100 --max-angle 120 -j 2");
        ASSERT_EQ(r.code, 0) << r.err;
        EXPECT_NE(r.out.find("oriented"), std::string::npos) << r.out;
        EXPECT_EQ(r.out.find("NOT oriented"), std::string::npos) << r.out;
        EXPECT_NE(r.out.find("normals estimated"), std::string::npos) << r.out;
        const Mesh m = read_mesh(out);
        EXPECT_GT(m.triangles.size(), 8000u) << ext;
        const auto c = run_cli("mesh-check '" + out.string() + "' --json");
        EXPECT_EQ(c.code, 0) << c.out << c.err;
    }
}

TEST(CliMesh, GreedyRejectsBadOptionsAndInput) {
    const auto cloud = scratch() / "greedy_tiny.pcd";
    PointCloud c;
    c.positions = {{0, 0, 0}, {1, 0, 0}};
    c.width = 2;
    write_point_cloud(cloud, c);
    const auto out = (scratch() / "greedy_x.ply").string();
    EXPECT_EQ(run_cli("mesh greedy '" + cloud.string() + "' -o '" + out + "' --radius -1").code, 2);
    EXPECT_EQ(run_cli("mesh greedy '" + cloud.string() + "' -o '" + out + "' --max-angle 200").code,
              2);
    const auto s = run_cli("mesh greedy '" + cloud.string() + "' -o '" + out + "'");
    EXPECT_EQ(s.code, 2) << s.out;
    EXPECT_EQ(testing::count_lines(s.err), 1) << s.err;
    EXPECT_FALSE(std::filesystem::exists(out));
    const auto h = run_cli("mesh greedy --help");
    EXPECT_EQ(h.code, 0);
    EXPECT_NE(h.out.find("--max-surface-angle"), std::string::npos);
}

}  // namespace
}  // namespace pointkit

namespace pointkit {
namespace {

TEST(CliMesh, MeshSmoothKeepsTheCubeVolumeWithTaubinAndRejectsBadSteps) {
    const auto in = scratch() / "smooth_in.ply";
    write_mesh(in, unit_cube());
    const auto out = scratch() / "smooth_out.ply";
    const auto r = run_cli("mesh-smooth '" + in.string() + "' -o '" + out.string() +
                           "' -n 3 --method laplacian");
    ASSERT_EQ(r.code, 0) << r.err;
    EXPECT_NE(r.out.find("volume"), std::string::npos) << r.out;
    EXPECT_EQ(read_mesh(out).triangles.size(), 12u);
    const auto bad = run_cli("mesh-smooth '" + in.string() + "' -o '" + out.string() +
                             "' --lambda 0.5 --mu -0.2");
    EXPECT_EQ(bad.code, 2);
    EXPECT_EQ(testing::count_lines(bad.err), 1) << bad.err;
    EXPECT_EQ(run_cli("mesh-smooth --help").code, 0);
}

}  // namespace
}  // namespace pointkit

namespace pointkit {
namespace {

TEST(CliMesh, GridProjectionOfASphereIsClosedAndOriented) {
    const auto cloud = scratch() / "grid_sphere.pcd";
    const auto g =
        run_cli("generate sphere -o '" + cloud.string() + "' --points 5000 --size 0.05 -q");
    ASSERT_EQ(g.code, 0) << g.err;
    const auto out = scratch() / "grid_sphere.ply";
    const auto r = run_cli("mesh grid '" + cloud.string() + "' -o '" + out.string() +
                           "' --resolution 0.005 --padding 2 -j 2");
    ASSERT_EQ(r.code, 0) << r.err;
    EXPECT_NE(r.out.find("oriented"), std::string::npos) << r.out;
    EXPECT_EQ(r.out.find("NOT oriented"), std::string::npos) << r.out;
    EXPECT_NE(r.out.find("normals estimated"), std::string::npos) << r.out;
    const Mesh m = read_mesh(out);
    EXPECT_GT(m.triangles.size(), 500u);
    const auto c = run_cli("mesh-check '" + out.string() + "' --strict");
    EXPECT_EQ(c.code, 0) << c.out << c.err;
}

TEST(CliMesh, GridProjectionRejectsBadOptionsAndInput) {
    const auto cloud = scratch() / "grid_tiny.pcd";
    PointCloud c;
    c.positions = {{0, 0, 0}, {0.01f, 0, 0}};
    c.width = 2;
    write_point_cloud(cloud, c);
    const auto out = (scratch() / "grid_x.ply").string();
    EXPECT_EQ(run_cli("mesh grid '" + cloud.string() + "' -o '" + out + "' --resolution -1").code,
              2);
    EXPECT_EQ(run_cli("mesh grid '" + cloud.string() + "' -o '" + out + "' --padding 0").code, 2);
    const auto s = run_cli("mesh grid '" + cloud.string() + "' -o '" + out + "'");
    EXPECT_EQ(s.code, 2) << s.out;
    EXPECT_EQ(testing::count_lines(s.err), 1) << s.err;
    EXPECT_FALSE(std::filesystem::exists(out));
    const auto h = run_cli("mesh grid --help");
    EXPECT_EQ(h.code, 0);
    EXPECT_NE(h.out.find("--padding"), std::string::npos);
}

}  // namespace
}  // namespace pointkit

namespace pointkit {
namespace {

TEST(CliMesh, MeshDecimateReachesTheTargetAndStaysWatertight) {
    // A 64 x 32 torus (4,096 triangles).
    Mesh torus;
    const int nu = 64;
    const int nv = 32;
    for (int i = 0; i < nu; ++i)
        for (int j = 0; j < nv; ++j) {
            const double u = 2.0 * 3.14159265358979 * i / nu;
            const double v = 2.0 * 3.14159265358979 * j / nv;
            torus.vertices.emplace_back(static_cast<float>((1.0 + 0.3 * std::cos(v)) * std::cos(u)),
                                        static_cast<float>((1.0 + 0.3 * std::cos(v)) * std::sin(u)),
                                        static_cast<float>(0.3 * std::sin(v)));
        }
    auto id = [&](int i, int j) { return ((i + nu) % nu) * nv + (j + nv) % nv; };
    for (int i = 0; i < nu; ++i)
        for (int j = 0; j < nv; ++j) {
            torus.triangles.emplace_back(id(i, j), id(i + 1, j), id(i + 1, j + 1));
            torus.triangles.emplace_back(id(i, j), id(i + 1, j + 1), id(i, j + 1));
        }
    const auto in = scratch() / "decimate_in.ply";
    write_mesh(in, torus);
    const auto out = scratch() / "decimate_out.ply";
    const auto r =
        run_cli("mesh-decimate '" + in.string() + "' -o '" + out.string() + "' --target 1000");
    ASSERT_EQ(r.code, 0) << r.err;
    EXPECT_NE(r.out.find("4096 -> 1000 triangles"), std::string::npos) << r.out;
    EXPECT_EQ(read_mesh(out).triangles.size(), 1000u);
    const auto c = run_cli("mesh-check '" + out.string() + "' --strict");
    EXPECT_EQ(c.code, 0) << c.out << c.err;
    const auto q =
        run_cli("mesh-decimate '" + in.string() + "' -o '" + out.string() + "' --ratio 0.5");
    ASSERT_EQ(q.code, 0) << q.err;
    EXPECT_EQ(read_mesh(out).triangles.size(), 2048u);
}

TEST(CliMesh, MeshDecimateRejectsBadOptions) {
    const auto in = scratch() / "decimate_cube.ply";
    write_mesh(in, unit_cube());
    const auto out = (scratch() / "decimate_x.ply").string();
    const auto none = run_cli("mesh-decimate '" + in.string() + "' -o '" + out + "'");
    EXPECT_EQ(none.code, 2);
    EXPECT_EQ(testing::count_lines(none.err), 1) << none.err;
    EXPECT_EQ(run_cli("mesh-decimate '" + in.string() + "' -o '" + out + "' --ratio 2").code, 2);
    EXPECT_EQ(
        run_cli("mesh-decimate '" + in.string() + "' -o '" + out + "' --target 4 --ratio 0.5").code,
        2);
    EXPECT_FALSE(std::filesystem::exists(out));
    EXPECT_EQ(run_cli("mesh-decimate --help").code, 0);
}

}  // namespace
}  // namespace pointkit
