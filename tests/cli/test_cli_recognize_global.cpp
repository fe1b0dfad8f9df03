// SPDX-License-Identifier: BSD-3-Clause
// pointkit recognize --pipeline global: two real meshes (libcgal-demo) written as PLY and OFF,
// a rendered Kinect tabletop scene holding both, each found at its pose.

#include <gtest/gtest.h>

#include <cmath>
#include <limits>
#include <string>

#include <nlohmann/json.hpp>

#include "../unit/render/cgal_meshes.hpp"
#include "cli_run.hpp"
#include "pointkit/core/transforms.hpp"
#include "pointkit/io/point_cloud_io.hpp"
#include "tabletop_scene.hpp"

namespace pointkit {
namespace {

using testing::run_cli;
using testing::scratch;

Eigen::Isometry3d pose_of(const nlohmann::json& m) {
    Eigen::Matrix4d T;
    for (int r = 0; r < 4; ++r)
        for (int c = 0; c < 4; ++c) T(r, c) = m[r][c].get<double>();
    return Eigen::Isometry3d(T);
}

TEST(CliRecognizeGlobal, FindsTwoMeshesOnARenderedTable) {
    POINTKIT_REQUIRE_CGAL_MESH(a_path, "elephant.off");
    POINTKIT_REQUIRE_CGAL_MESH(b_path, "cow.off");
    const std::vector<Mesh> meshes{testing::load_object_mesh(a_path),
                                   testing::load_object_mesh(b_path)};
    const auto dir = scratch();
    const auto a = dir / "elephant.ply";
    const auto b = dir / "cow.off";
    write_mesh(a, meshes[0]);
    write_mesh(b, meshes[1]);
    const testing::TabletopScene scene = testing::render_tabletop_scene(
        meshes, {{0, {-0.15f, 0.0f, 1.0f}}, {1, {0.15f, 0.05f, -0.5f}}}, 4);
    const auto scene_path = dir / "table.pcd";
    write_point_cloud(scene_path, scene.cloud);
    const auto out = dir / "global.json";
    for (const char* descriptor : {"vfh", "cvfh"}) {
        const auto r = run_cli("recognize --pipeline global --mesh '" + a.string() + "' --mesh '" +
                               b.string() + "' '" + scene_path.string() + "' --descriptor " +
                               descriptor + " --nn 5 -o '" + out.string() + "'");
        ASSERT_EQ(r.code, 0) << r.err;
        EXPECT_NE(r.out.find("2 detection(s)"), std::string::npos) << r.out;
        const auto j = nlohmann::json::parse(testing::slurp(out));
        EXPECT_EQ(j["pipeline"], "global");
        EXPECT_EQ(j["descriptor"], descriptor);
        EXPECT_TRUE(j["plane_found"].get<bool>());
        ASSERT_EQ(j["detections"].size(), 2u);
        for (const auto& obj : scene.objects) {
            bool found = false;
            for (const auto& d : j["detections"]) {
                const PoseDifference diff =
                    pose_difference(pose_of(d["T_scene_model"]), obj.T_scene_model.cast<double>());
                if (diff.translation < 0.005 && diff.angle < 3.0 * M_PI / 180.0) {
                    found = true;
                    EXPECT_EQ(d["model"], obj.model == 0 ? "elephant" : "cow");
                    EXPECT_EQ(d["rank"], 0);
                }
            }
            EXPECT_TRUE(found) << descriptor << ": object " << obj.model << "\n" << r.out;
        }
    }
}

TEST(CliRecognizeGlobal, BadInputsExitTwoWithOneLine) {
    POINTKIT_REQUIRE_CGAL_MESH(a_path, "elephant.off");
    const auto dir = scratch();
    const auto a = dir / "e.ply";
    write_mesh(a, testing::load_object_mesh(a_path));
    // A scene without a finite point.
    PointCloud nan;
    nan.positions.assign(20, Eigen::Vector3f::Constant(std::numeric_limits<float>::quiet_NaN()));
    nan.width = 20;
    const auto nan_path = dir / "nan.pcd";
    write_point_cloud(nan_path, nan);
    const auto r = run_cli("recognize --pipeline global --views-level 0 --mesh '" + a.string() +
                           "' '" + nan_path.string() + "'");
    EXPECT_EQ(r.code, 2);
    EXPECT_NE(r.err.find("no finite point"), std::string::npos) << r.err;
    // The global pipeline trains from meshes only.
    const auto m = run_cli("recognize --pipeline global --model '" + nan_path.string() + "' '" +
                           nan_path.string() + "'");
    EXPECT_EQ(m.code, 2);
    EXPECT_NE(m.err.find("--mesh"), std::string::npos) << m.err;
    const auto d = run_cli("recognize --pipeline global --descriptor shot --mesh '" + a.string() +
                           "' '" + nan_path.string() + "'");
    EXPECT_EQ(d.code, 2);
}

}  // namespace
}  // namespace pointkit
