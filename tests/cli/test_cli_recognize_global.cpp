// SPDX-License-Identifier: BSD-3-Clause
// pointkit recognize --pipeline global: two real meshes (libcgal-demo) written as PLY and OFF,
// a rendered Kinect tabletop scene holding both, each found at its pose.

#include <gtest/gtest.h>

#include <cmath>
#include <filesystem>
#include <limits>
#include <string>
#include <vector>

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

/// The detections placed within 5 mm and 3 degrees of the true pose `T`.
std::vector<nlohmann::json> detections_at(const nlohmann::json& detections,
                                          const Eigen::Isometry3f& T) {
    std::vector<nlohmann::json> hits;
    for (const auto& d : detections) {
        const PoseDifference diff = pose_difference(pose_of(d["T_scene_model"]), T.cast<double>());
        if (diff.translation < 0.005 && diff.angle < 3.0 * M_PI / 180.0) hits.push_back(d);
    }
    return hits;
}

/// Two CGAL meshes written as `dir`/elephant.ply and `dir`/cow.off and a rendered Kinect
/// tabletop scene holding both (`dir`/table.pcd), with the scene's ground truth.
struct TwoMeshTable {
    std::filesystem::path a, b, scene_path;
    testing::TabletopScene scene;
};

TwoMeshTable write_two_mesh_table(const std::filesystem::path& dir,
                                  const std::filesystem::path& a_path,
                                  const std::filesystem::path& b_path) {
    const std::vector<Mesh> meshes{testing::load_object_mesh(a_path),
                                   testing::load_object_mesh(b_path)};
    TwoMeshTable t{dir / "elephant.ply", dir / "cow.off", dir / "table.pcd", {}};
    write_mesh(t.a, meshes[0]);
    write_mesh(t.b, meshes[1]);
    t.scene = testing::render_tabletop_scene(
        meshes, {{0, {-0.15f, 0.0f, 1.0f}}, {1, {0.15f, 0.05f, -0.5f}}}, 4);
    write_point_cloud(t.scene_path, t.scene.cloud);
    return t;
}

TEST(CliRecognizeGlobal, FindsTwoMeshesOnARenderedTable) {
    POINTKIT_REQUIRE_CGAL_MESH(a_path, "elephant.off");
    POINTKIT_REQUIRE_CGAL_MESH(b_path, "cow.off");
    const auto dir = scratch();
    const auto [a, b, scene_path, scene] = write_two_mesh_table(dir, a_path, b_path);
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
            const auto hits = detections_at(j["detections"], obj.T_scene_model);
            EXPECT_FALSE(hits.empty()) << descriptor << ": object " << obj.model << "\n" << r.out;
            for (const auto& d : hits) {
                EXPECT_EQ(d["model"], obj.model == 0 ? "elephant" : "cow");
                EXPECT_EQ(d["rank"], 0);
            }
        }
    }
}

// pointkit train --global, then recognize --pipeline global --library: the same detections as
// training from the meshes on the fly (same view sphere), without rendering at recognition.
TEST(CliRecognizeGlobal, RecognisesFromATrainedLibrary) {
    POINTKIT_REQUIRE_CGAL_MESH(a_path, "elephant.off");
    POINTKIT_REQUIRE_CGAL_MESH(b_path, "cow.off");
    const auto dir = scratch() / "global_library";
    std::filesystem::create_directories(dir);
    const auto [a, b, scene_path, scene] = write_two_mesh_table(dir, a_path, b_path);
    const auto lib = dir / "lib.pkdb";
    const auto t = run_cli("train '" + a.string() + "' '" + b.string() +
                           "' --views-level 0 --global vfh,cvfh -o '" + lib.string() + "'");
    ASSERT_EQ(t.code, 0) << t.err;
    const auto from_lib = dir / "lib.json";
    const auto from_mesh = dir / "mesh.json";
    for (const char* descriptor : {"vfh", "cvfh"}) {
        const auto r = run_cli("recognize --pipeline global --library '" + lib.string() + "' '" +
                               scene_path.string() + "' --descriptor " + descriptor +
                               " --nn 5 -o '" + from_lib.string() + "'");
        ASSERT_EQ(r.code, 0) << r.err;
        EXPECT_NE(r.out.find("2 detection(s)"), std::string::npos) << r.out;
        const auto j = nlohmann::json::parse(testing::slurp(from_lib));
        EXPECT_EQ(j["library"], lib.string());
        ASSERT_EQ(j["detections"].size(), 2u);
        for (const auto& obj : scene.objects) {
            const auto hits = detections_at(j["detections"], obj.T_scene_model);
            EXPECT_FALSE(hits.empty()) << descriptor << ": object " << obj.model << "\n" << r.out;
            for (const auto& d : hits) {
                EXPECT_EQ(d["model"], obj.model == 0 ? "elephant" : "cow");
                EXPECT_EQ(d["model_file"], obj.model == 0 ? a.string() : b.string());
            }
        }
        // Trained on the fly from the same meshes and view sphere: the same hypotheses.
        const auto m =
            run_cli("recognize --pipeline global --views-level 0 --mesh '" + a.string() +
                    "' --mesh '" + b.string() + "' '" + scene_path.string() + "' --descriptor " +
                    descriptor + " --nn 5 -o '" + from_mesh.string() + "'");
        ASSERT_EQ(m.code, 0) << m.err;
        const auto k = nlohmann::json::parse(testing::slurp(from_mesh));
        ASSERT_EQ(j["clusters"].size(), k["clusters"].size());
        for (std::size_t c = 0; c < j["clusters"].size(); ++c) {
            const auto& x = j["clusters"][c]["best"];
            const auto& y = k["clusters"][c]["best"];
            ASSERT_EQ(x.size(), y.size());
            for (std::size_t h = 0; h < x.size(); ++h) {
                EXPECT_EQ(x[h]["model"], y[h]["model"]);
                EXPECT_EQ(x[h]["inliers"], y[h]["inliers"]);
                EXPECT_EQ(x[h]["T_scene_model"], y[h]["T_scene_model"]);
            }
        }
    }
    // A descriptor the library lacks, description parameters other than the training's, and a
    // library trained without --global: one line naming the library.
    const auto one_line = [&](const testing::CliRun& r, const std::string& what) {
        EXPECT_NE(r.code, 0) << r.out;
        EXPECT_EQ(testing::count_lines(r.err), 1) << r.err;
        EXPECT_NE(r.err.find(lib.string()), std::string::npos) << r.err;
        EXPECT_NE(r.err.find(what), std::string::npos) << r.err;
    };
    const std::string base = "recognize --pipeline global --library '" + lib.string() + "' '" +
                             scene_path.string() + "'";
    one_line(run_cli(base + " --descriptor esf"), "no global descriptor 'esf'");
    one_line(run_cli(base + " --resolution 0.01"), "trained with resolution 0.005");
    const auto local_only =
        run_cli("train '" + a.string() + "' --views-level 0 -o '" + lib.string() + "'");
    ASSERT_EQ(local_only.code, 0) << local_only.err;
    one_line(run_cli(base), "no fused model clouds");
    const auto both = run_cli(base + " --mesh '" + a.string() + "'");
    EXPECT_EQ(both.code, 2) << both.err;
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
