// SPDX-License-Identifier: BSD-3-Clause
// pointkit train and pointkit recognize --library: a library trained from a mesh finds it in a
// rendered scene at the pose --mesh finds; the milk carton found from a library exactly as from
// --model; conflicting options, corrupt libraries and meshes that render empty give one line.

#include <gtest/gtest.h>

#include <filesystem>
#include <fstream>
#include <string>

#include <nlohmann/json.hpp>

#include "cli_run.hpp"
#include "pointkit/io/point_cloud_io.hpp"
#include "pointkit/recognition/descriptor_matcher.hpp"
#include "recognition_objects.hpp"
#include "test_data.hpp"

namespace pointkit {
namespace {

using testing::run_cli;
using testing::scratch;

constexpr const char* kModel = "pcl-tutorials/correspondence_grouping/milk.pcd";
constexpr const char* kScene =
    "pcl-tutorials/correspondence_grouping/milk_cartoon_all_small_clorox.pcd";

/// The path in single quotes, for the shell.
std::string q(const std::filesystem::path& p) {
    std::string s(1, '\'');
    s += p.string();
    s += '\'';
    return s;
}

/// The detections of a recognize run's JSON.
nlohmann::json detections(const std::filesystem::path& json) {
    return nlohmann::json::parse(testing::slurp(json))["detections"];
}

TEST(CliTrain, LibraryFromAMeshRecognisesItAsTheMeshDoes) {
    const Mesh object = testing::make_bumpy_mesh();
    const auto mesh = scratch() / "bumpy.ply";
    write_mesh(mesh, object);
    const Isometry3f T = testing::bumpy_scene_pose();
    const auto scene = scratch() / "bumpy_scene.pcd";
    write_point_cloud(scene, testing::render_scene(object, T));
    const auto lib = scratch() / "bumpy.pkdb";
    const auto train = run_cli("train " + q(mesh) + " --views-level 0 -o " + q(lib));
    ASSERT_EQ(train.code, 0) << train.err;
    EXPECT_NE(train.out.find("1 model(s) (1 meshes), 20 views"), std::string::npos) << train.out;
    ASSERT_TRUE(std::filesystem::exists(lib));
    // With global descriptors for the global pipeline: one VFH row per view.
    const auto lib_global = scratch() / "bumpy_global.pkdb";
    const auto tg =
        run_cli("train " + q(mesh) + " --views-level 0 --global vfh -o " + q(lib_global));
    ASSERT_EQ(tg.code, 0) << tg.err;
    EXPECT_NE(tg.out.find("global vfh: 20 rows of 308 values in 20 view(s)"), std::string::npos)
        << tg.out;
    const auto bad = run_cli("train " + q(mesh) + " --global nope -o " + q(lib_global));
    EXPECT_EQ(bad.code, 2);
    EXPECT_NE(bad.err.find("unknown descriptor 'nope'"), std::string::npos) << bad.err;

    const auto from_lib = scratch() / "bumpy_lib.json";
    const auto r = run_cli("recognize --library " + q(lib) + " " + q(scene) + " -o " + q(from_lib));
    ASSERT_EQ(r.code, 0) << r.err;
    const auto d = detections(from_lib);
    ASSERT_EQ(d.size(), 1u) << r.out;
    EXPECT_EQ(d[0]["model"].get<std::string>(), "bumpy");
    EXPECT_EQ(d[0]["model_file"].get<std::string>(), mesh.string());
    for (int k = 0; k < 3; ++k)
        EXPECT_NEAR(d[0]["T_scene_model"][k][3].get<double>(), T.translation()[k], 0.003);

    const auto from_mesh = scratch() / "bumpy_mesh.json";
    const auto m = run_cli("recognize --mesh " + q(mesh) + " --views-level 0 " + q(scene) + " -o " +
                           q(from_mesh) + " -q");
    ASSERT_EQ(m.code, 0) << m.err;
    const auto dm = detections(from_mesh);
    ASSERT_EQ(dm.size(), 1u);
    EXPECT_EQ(d[0]["T_scene_model"], dm[0]["T_scene_model"]);
    EXPECT_EQ(d[0]["score"], dm[0]["score"]);
    EXPECT_EQ(d[0]["inliers"], dm[0]["inliers"]);
}

TEST(CliTrain, MilkFromALibraryAsFromTheModel) {
    POINTKIT_REQUIRE_DATA(kModel);
    POINTKIT_REQUIRE_DATA(kScene);
    const auto model = testing::data_path(kModel);
    const auto scene = testing::data_path(kScene);
    const auto lib = scratch() / "milk.pkdb";
    const auto train = run_cli("train " + q(model) + " -o " + q(lib));
    ASSERT_EQ(train.code, 0) << train.err;
    EXPECT_NE(train.out.find("1 views"), std::string::npos) << train.out;
    const auto a = scratch() / "milk_lib.json";
    const auto b = scratch() / "milk_model.json";
    const auto ra = run_cli("recognize --library " + q(lib) + " " + q(scene) + " -o " + q(a));
    ASSERT_EQ(ra.code, 0) << ra.err;
    const auto rb = run_cli("recognize --model " + q(model) + " " + q(scene) + " -o " + q(b));
    ASSERT_EQ(rb.code, 0) << rb.err;
    const auto da = detections(a);
    const auto db = detections(b);
    ASSERT_EQ(da.size(), 1u) << ra.out;
    ASSERT_EQ(db.size(), 1u) << rb.out;
    EXPECT_EQ(da[0]["T_scene_model"], db[0]["T_scene_model"]);
    EXPECT_EQ(da[0]["score"], db[0]["score"]);
    EXPECT_EQ(da[0]["inliers"], db[0]["inliers"]);
    EXPECT_EQ(da[0]["correspondences"], db[0]["correspondences"]);
    EXPECT_EQ(da[0]["model_file"].get<std::string>(), model.string());
    // FAISS's exact matcher finds the same nearest descriptors, hence the same detection.
    if (!faiss_available()) GTEST_SKIP() << "built without FAISS";
    const auto c = scratch() / "milk_faiss.json";
    const auto rc = run_cli("recognize --library " + q(lib) + " " + q(scene) +
                            " --matcher faiss-flat -o " + q(c));
    ASSERT_EQ(rc.code, 0) << rc.err;
    const auto dc = detections(c);
    ASSERT_EQ(dc.size(), 1u) << rc.out;
    EXPECT_EQ(dc[0]["T_scene_model"], da[0]["T_scene_model"]);
}

TEST(CliTrain, BadInputExitsTwoWithOneLine) {
    const auto mesh = scratch() / "err_bumpy.ply";
    write_mesh(mesh, testing::make_bumpy_mesh());
    const auto lib = scratch() / "err.pkdb";
    // A mesh whose views are all too small: the error names the mesh.
    const auto small = run_cli("train " + q(mesh) +
                               " --views-level 0 --min-view-points 100000000 "
                               "-o " +
                               q(lib));
    EXPECT_EQ(small.code, 2);
    EXPECT_EQ(testing::count_lines(small.err), 1) << small.err;
    EXPECT_NE(small.err.find(mesh.string()), std::string::npos) << small.err;
    EXPECT_FALSE(std::filesystem::exists(lib));
    // A mesh without area renders nothing.
    Mesh flat;
    flat.vertices = {{0, 0, 0}, {1, 0, 0}, {2, 0, 0}};
    flat.triangles = {{0, 1, 2}};
    const auto flat_path = scratch() / "flat.off";
    write_mesh(flat_path, flat);
    const auto empty = run_cli("train " + q(flat_path) + " -o " + q(lib));
    EXPECT_EQ(empty.code, 2);
    EXPECT_EQ(testing::count_lines(empty.err), 1) << empty.err;
    EXPECT_NE(empty.err.find(flat_path.string()), std::string::npos) << empty.err;

    // A good library, then options that contradict it and a corrupt copy.
    PointCloud cloud;
    cloud.positions = testing::make_bumpy_mesh().vertices;
    cloud.width = static_cast<uint32_t>(cloud.size());
    const auto cloud_path = scratch() / "err_cloud.pcd";
    write_point_cloud(cloud_path, cloud);
    ASSERT_EQ(run_cli("train " + q(cloud_path) + " -o " + q(lib) + " -q").code, 0);
    const auto conflict =
        run_cli("recognize --library " + q(lib) + " --descriptor-radius 0.03 " + q(cloud_path));
    EXPECT_EQ(conflict.code, 2);
    EXPECT_EQ(testing::count_lines(conflict.err), 1) << conflict.err;
    EXPECT_NE(conflict.err.find(lib.string() + ": trained with descriptor_radius 0.02"),
              std::string::npos)
        << conflict.err;
    const auto same = run_cli("recognize --library " + q(lib) + " --descriptor-radius 0.02 " +
                              q(cloud_path) + " -q");
    EXPECT_EQ(same.code, 0) << same.err;  // agreeing with the library is fine
    const auto both = run_cli("recognize --library " + q(lib) + " --model " + q(cloud_path) + " " +
                              q(cloud_path));
    EXPECT_EQ(both.code, 2);
    EXPECT_EQ(testing::count_lines(both.err), 1) << both.err;
    const std::string bytes = testing::slurp(lib);
    const auto cut = scratch() / "cut.pkdb";
    std::ofstream(cut, std::ios::binary) << bytes.substr(0, bytes.size() / 2);
    const auto truncated = run_cli("recognize --library " + q(cut) + " " + q(cloud_path));
    EXPECT_EQ(truncated.code, 2);
    EXPECT_EQ(testing::count_lines(truncated.err), 1) << truncated.err;
    EXPECT_NE(truncated.err.find(cut.string() + ": truncated"), std::string::npos) << truncated.err;

    const auto help = run_cli("train --help");
    EXPECT_EQ(help.code, 0);
    EXPECT_NE(help.out.find("--views-level"), std::string::npos);
    EXPECT_NE(help.out.find("--output"), std::string::npos);
    EXPECT_NE(run_cli("recognize --help").out.find("--library"), std::string::npos);
}

}  // namespace
}  // namespace pointkit
