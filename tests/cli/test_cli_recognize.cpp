// SPDX-License-Identifier: BSD-3-Clause
// pointkit recognize.

#include <gtest/gtest.h>

#include <cmath>
#include <string>

#include <Eigen/Geometry>

#include <nlohmann/json.hpp>

#include "cli_run.hpp"
#include "png_decode.hpp"
#include "pointkit/io/point_cloud_io.hpp"
#include "pointkit/render/camera.hpp"
#include "pointkit/render/rasterizer.hpp"
#include "pointkit/viz/overlay.hpp"
#include "recognition_objects.hpp"
#include "test_data.hpp"

namespace pointkit {
namespace {

using testing::run_cli;
using testing::scratch;

constexpr const char* kModel = "pcl-tutorials/correspondence_grouping/milk.pcd";
constexpr const char* kScene =
    "pcl-tutorials/correspondence_grouping/milk_cartoon_all_small_clorox.pcd";

TEST(CliRecognize, FindsTheMilkCartonOnce) {
    POINTKIT_REQUIRE_DATA(kModel);
    POINTKIT_REQUIRE_DATA(kScene);
    const auto out = scratch() / "detections.json";
    const std::string model = pointkit::testing::data_path(kModel).string();
    const std::string scene = pointkit::testing::data_path(kScene).string();
    const auto r = run_cli("recognize --pipeline local --model '" + model + "' '" + scene +
                           "' -o '" + out.string() + "'");
    ASSERT_EQ(r.code, 0) << r.err;
    EXPECT_NE(r.out.find("1 detection(s)"), std::string::npos) << r.out;
    const auto j = nlohmann::json::parse(testing::slurp(out));
    ASSERT_EQ(j["detections"].size(), 1u);
    const auto& d = j["detections"][0];
    EXPECT_EQ(d["model"].get<std::string>(), "milk");
    EXPECT_GT(d["inliers"].get<int>(), 1000);
    ASSERT_EQ(d["T_scene_model"].size(), 4u);
    EXPECT_DOUBLE_EQ(d["T_scene_model"][3][3].get<double>(), 1.0);
    // The same model twice: one detection per copy at most, each a valid JSON entry.
    const auto two = run_cli("recognize --model '" + model + "' --model '" + model + "' '" + scene +
                             "' -o '" + out.string() + "' --grouping gc -q");
    ASSERT_EQ(two.code, 0) << two.err;
    const auto j2 = nlohmann::json::parse(testing::slurp(out));
    EXPECT_EQ(j2["models"].size(), 2u);
    EXPECT_GE(j2["detections"].size(), 1u);
    EXPECT_LE(j2["detections"].size(), 2u);
}

TEST(CliRecognize, OverlayDrawsTheDetectedModelAtItsPose) {
    POINTKIT_REQUIRE_DATA(kModel);
    POINTKIT_REQUIRE_DATA(kScene);
    const auto out = scratch() / "overlay_detections.json";
    const auto png = scratch() / "overlay.png";
    const std::string model = pointkit::testing::data_path(kModel).string();
    const std::string scene = pointkit::testing::data_path(kScene).string();
    const auto r = run_cli("recognize --model '" + model + "' '" + scene + "' -o '" + out.string() +
                           "' --overlay '" + png.string() + "'");
    ASSERT_EQ(r.code, 0) << r.err;
    const auto j = nlohmann::json::parse(testing::slurp(out));
    ASSERT_EQ(j["detections"].size(), 1u);
    Isometry3f T = Isometry3f::Identity();
    for (int row = 0; row < 4; ++row)
        for (int col = 0; col < 4; ++col)
            T.matrix()(row, col) = j["detections"][0]["T_scene_model"][row][col].get<float>();
    int w = 0, h = 0;
    std::size_t colours = 0;
    const std::vector<uint8_t> written = testing::decode(testing::slurp(png), w, h, colours);
    // The Kinect frame pixel for pixel, and what the library draws for the reported pose (the
    // JSON rounds nothing: floats are printed exactly).
    ASSERT_EQ(w, 640);
    ASSERT_EQ(h, 480);
    const PointCloud scene_cloud = read_point_cloud(scene);
    const PointCloud model_cloud = read_point_cloud(model);
    const std::array<OverlayModel, 1> drawn = {
        OverlayModel{.points = model_cloud.positions, .T_scene_model = T}};
    const RgbImage expected = render_overlay(scene_cloud, drawn);
    EXPECT_EQ(written, expected.pixels);
    // The carton covers thousands of pixels of the frame.
    const RgbImage bare = render_overlay(scene_cloud, {});
    std::size_t changed = 0;
    for (std::size_t i = 0; i < bare.pixels.size(); i += 3)
        changed +=
            bare.pixels[i] != expected.pixels[i] || bare.pixels[i + 1] != expected.pixels[i + 1];
    EXPECT_GT(changed, 2000u);
}

TEST(CliRecognize, TrainsFromAMesh) {
    const Mesh object = testing::make_bumpy_mesh();
    const auto mesh_path = scratch() / "blob.ply";
    write_mesh(mesh_path, object);
    Isometry3f T = Isometry3f::Identity();
    T.linear() =
        Eigen::AngleAxisf(1.0f, Eigen::Vector3f(0.3f, -1.0f, 0.5f).normalized()).toRotationMatrix();
    T.translation() = Eigen::Vector3f(0.03f, -0.02f, 0.6f);
    Mesh scene_mesh = object;
    for (auto& v : scene_mesh.vertices) v = T * v;
    const PinholeCamera camera = PinholeCamera::from_vertical_fov(640, 480, 0.8);
    const auto scene_path = scratch() / "blob_scene.pcd";
    write_point_cloud(
        scene_path, depth_to_cloud(render_depth(scene_mesh, camera, Isometry3f::Identity()), camera,
                                   {.organized = true}));
    const auto out = scratch() / "mesh_detections.json";
    const auto r =
        run_cli("recognize --mesh '" + mesh_path.string() + "' --views-level 0 --grouping gc '" +
                scene_path.string() + "' -o '" + out.string() + "'");
    ASSERT_EQ(r.code, 0) << r.err;
    const auto j = nlohmann::json::parse(testing::slurp(out));
    ASSERT_EQ(j["detections"].size(), 1u) << r.out;
    const auto& d = j["detections"][0];
    EXPECT_EQ(d["model"].get<std::string>(), "blob");
    EXPECT_EQ(d["model_file"].get<std::string>(), mesh_path.string());
    for (int k = 0; k < 3; ++k)
        EXPECT_NEAR(d["T_scene_model"][k][3].get<double>(), T.translation()[k], 0.003);
    // ISS 3D key points instead of uniform sampling (5 mm non-maximum radius on both sides).
    const auto iss_out = scratch() / "mesh_iss_detections.json";
    const auto iss = run_cli("recognize --mesh '" + mesh_path.string() +
                             "' --views-level 0 --grouping gc --keypoints iss --model-keypoints "
                             "0.005 --scene-keypoints 0.005 '" +
                             scene_path.string() + "' -o '" + iss_out.string() + "'");
    ASSERT_EQ(iss.code, 0) << iss.err;
    const auto ji = nlohmann::json::parse(testing::slurp(iss_out));
    ASSERT_EQ(ji["detections"].size(), 1u) << iss.out;
    EXPECT_NE(ji["scene_keypoints"], j["scene_keypoints"]);  // other key points
    for (int k = 0; k < 3; ++k)
        EXPECT_NEAR(ji["detections"][0]["T_scene_model"][k][3].get<double>(), T.translation()[k],
                    0.003);
    const auto bad = run_cli("recognize --mesh '" + mesh_path.string() + "' --keypoints harris '" +
                             scene_path.string() + "'");
    EXPECT_EQ(bad.code, 2) << bad.err;
}

TEST(CliRecognize, BadInputExitsTwoWithOneLine) {
    const auto missing = run_cli("recognize --model /nonexistent.pcd /nonexistent_scene.pcd");
    EXPECT_EQ(missing.code, 2);
    EXPECT_EQ(testing::count_lines(missing.err), 1) << missing.err;
    const auto no_model = run_cli("recognize /nonexistent_scene.pcd");
    EXPECT_EQ(no_model.code, 2);
    const auto mesh = scratch() / "bad_blob.ply";
    write_mesh(mesh, testing::make_bumpy_mesh());
    const auto no_scene_model = run_cli("recognize '" + mesh.string() + "'");
    EXPECT_EQ(no_scene_model.code, 2);
    EXPECT_EQ(testing::count_lines(no_scene_model.err), 1) << no_scene_model.err;
    const auto help = run_cli("recognize --help");
    EXPECT_EQ(help.code, 0);
    EXPECT_NE(help.out.find("--model"), std::string::npos);
    EXPECT_NE(help.out.find("--grouping"), std::string::npos);
}

}  // namespace
}  // namespace pointkit
