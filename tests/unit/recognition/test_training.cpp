// SPDX-License-Identifier: BSD-3-Clause
// Training from a mesh: views of an asymmetric mesh rendered on a view sphere, then the mesh
// rendered into a scene (640 x 480 camera, organized, with a floor) at a known pose is
// recognised once at that pose.
#include <gtest/gtest.h>

#include <cmath>
#include <vector>

#include <Eigen/Geometry>

#include "pointkit/core/error.hpp"
#include "pointkit/recognition/training.hpp"
#include "pointkit/render/camera.hpp"
#include "pointkit/render/rasterizer.hpp"
#include "recognition_objects.hpp"

namespace pk = pointkit;

namespace {

double angle_deg(const Eigen::Matrix3f& a, const Eigen::Matrix3f& b) {
    return static_cast<double>(Eigen::AngleAxisf(a.transpose() * b).angle()) * 180.0 / M_PI;
}

}  // namespace

TEST(Training, ViewsOfAMeshRecogniseItInARenderedScene) {
    const pk::Mesh object = pk::testing::make_bumpy_mesh();
    pk::LocalTrainingParams tp;
    tp.views.level = 0;  // 20 views
    const std::vector<pk::LocalModel> models = pk::train_local_models(object, "L", tp);
    ASSERT_GE(models.size(), 10u);
    for (const auto& m : models) {
        EXPECT_EQ(m.name, "L");
        EXPECT_FALSE(m.keypoints.empty());
    }

    // The scene: the object 0.6 m in front of a Kinect-like camera, a floor behind it.
    const Eigen::Isometry3f T_scene_model = pk::testing::bumpy_scene_pose();
    const pk::PointCloud scene = pk::testing::render_scene(object, T_scene_model);
    ASSERT_EQ(scene.size(), 640u * 480u);

    const pk::LocalPipelineResult r = pk::recognize_local(scene, models, tp.pipeline);
    ASSERT_EQ(r.detections.size(), 1u)
        << r.hypotheses.size() << " hypotheses, " << r.correspondences.size() << " models";
    const pk::Detection& d = r.detections[0];
    EXPECT_EQ(d.model_name, "L");
    EXPECT_LT((d.T_scene_model.translation() - T_scene_model.translation()).norm(), 0.003f);
    EXPECT_LT(angle_deg(d.T_scene_model.linear(), T_scene_model.linear()), 2.0);
}

TEST(Training, BadInput) {
    EXPECT_THROW((void)pk::train_local_models(pk::Mesh{}, "empty"), pk::InvalidArgument);
    pk::LocalTrainingParams tp;
    tp.min_view_points = 0;
    EXPECT_THROW((void)pk::train_local_models(pk::testing::make_bumpy_mesh(), "L", tp),
                 pk::InvalidArgument);
    tp.min_view_points = 100000000;
    tp.views.level = 0;
    EXPECT_THROW((void)pk::train_local_models(pk::testing::make_bumpy_mesh(), "L", tp),
                 pk::InvalidArgument);
}
