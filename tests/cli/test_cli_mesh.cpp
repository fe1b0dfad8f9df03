// SPDX-License-Identifier: BSD-3-Clause
// pointkit mesh-check and pointkit mesh.

#include <gtest/gtest.h>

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
