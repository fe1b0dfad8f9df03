// SPDX-License-Identifier: BSD-3-Clause
// Training from a mesh: views of an asymmetric mesh rendered on a view sphere, then the mesh
// rendered into a scene (640 x 480 camera, organized, with a floor) at a known pose is
// recognised once at that pose.
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <limits>
#include <vector>

#include <Eigen/Geometry>

#include "pointkit/core/error.hpp"
#include "pointkit/keypoints/iss.hpp"
#include "pointkit/recognition/training.hpp"
#include "pointkit/render/camera.hpp"
#include "pointkit/render/rasterizer.hpp"
#include "pointkit/search/kdtree.hpp"
#include "recognition_objects.hpp"

namespace pk = pointkit;

namespace {

double angle_deg(const Eigen::Matrix3f& a, const Eigen::Matrix3f& b) {
    return static_cast<double>(Eigen::AngleAxisf(a.transpose() * b).angle()) * 180.0 / M_PI;
}

/// Recognises the bumpy mesh rendered at the test pose and returns its one detection, asserting
/// it is model "L" within 3 mm of the true position (the rotation is checked by each test).
pk::Detection detect_once(const std::vector<pk::LocalModel>& models,
                          const pk::LocalPipelineParams& params,
                          const Eigen::Isometry3f& T_scene_model) {
    const pk::PointCloud scene =
        pk::testing::render_scene(pk::testing::make_bumpy_mesh(), T_scene_model);
    EXPECT_EQ(scene.size(), 640u * 480u);
    const pk::LocalPipelineResult r = pk::recognize_local(scene, models, params);
    EXPECT_EQ(r.detections.size(), 1u)
        << r.hypotheses.size() << " hypotheses, " << r.correspondences.size() << " models";
    if (r.detections.empty()) return {};
    const pk::Detection& d = r.detections[0];
    EXPECT_EQ(d.model_name, "L");
    EXPECT_LT((d.T_scene_model.translation() - T_scene_model.translation()).norm(), 0.003f);
    return d;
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
    const pk::Detection d = detect_once(models, tp.pipeline, T_scene_model);
    EXPECT_LT(angle_deg(d.T_scene_model.linear(), T_scene_model.linear()), 2.0);
}

TEST(Training, RopsViewsOfAMeshRecogniseItInARenderedScene) {
    // RoPS on the pixel-grid meshes of the organized training views and of the organized scene.
    const pk::Mesh object = pk::testing::make_bumpy_mesh();
    pk::LocalTrainingParams tp;
    tp.views.level = 0;
    tp.pipeline.descriptor = pk::LocalDescriptor::kRops;
    tp.pipeline.descriptor_radius = 0.04f;
    tp.pipeline.match_threshold = std::numeric_limits<float>::infinity();
    tp.pipeline.grouping = pk::GroupingMethod::kGeometricConsistency;
    const std::vector<pk::LocalModel> models = pk::train_local_models(object, "L", tp);
    ASSERT_GE(models.size(), 10u);
    for (const auto& m : models) {
        EXPECT_TRUE(m.cloud.is_organized());  // the view's image layout, kept for the mesh
        EXPECT_EQ(m.descriptors.dim, 135);
        EXPECT_LT(m.descriptors.count_invalid(), m.descriptors.rows());
    }

    const Eigen::Isometry3f T_scene_model = pk::testing::bumpy_scene_pose();
    const pk::Detection d = detect_once(models, tp.pipeline, T_scene_model);
    // The bumpy mesh's radius is even in phi (y -> -y) and in theta -> pi - theta (z -> -z), so
    // the surface is symmetric under the 180° turn about x (both mirrors): either pose fits it.
    const Eigen::Matrix3f flipped =
        T_scene_model.linear() *
        Eigen::AngleAxisf(M_PI, Eigen::Vector3f::UnitX()).toRotationMatrix();
    const double true_angle = angle_deg(d.T_scene_model.linear(), T_scene_model.linear());
    const double flipped_angle = angle_deg(d.T_scene_model.linear(), flipped);
    EXPECT_LT(std::min(true_angle, flipped_angle), 2.0) << true_angle << " " << flipped_angle;
}

// ISS 3D key points instead of uniform sampling, on the training views and on the scene: the key
// points are ISS's (non-maximum radius = the key point radius, salient radius 1.5 times it) and
// the mesh is still recognised once at its pose (tutorial parameters otherwise, Hough voting).
// ISS keeps local maxima only, far fewer points than a uniform voxel of the same size: 5 mm
// gives 132 key points on the first view and 112 in the scene; 10 mm only 15 and 21, too few
// votes for Hough's threshold.
TEST(Training, IssKeypointsRecogniseTheMeshInARenderedScene) {
    const pk::Mesh object = pk::testing::make_bumpy_mesh();
    pk::LocalTrainingParams tp;
    tp.views.level = 0;
    tp.pipeline.keypoints = pk::LocalKeypoints::kIss;
    tp.pipeline.model_keypoint_radius = 0.005f;
    tp.pipeline.scene_keypoint_radius = 0.005f;
    const std::vector<pk::LocalModel> models = pk::train_local_models(object, "L", tp);
    ASSERT_GE(models.size(), 10u);
    pk::LocalTrainingParams uniform = tp;
    uniform.pipeline.keypoints = pk::LocalKeypoints::kUniform;
    const std::vector<pk::LocalModel> uniform_models = pk::train_local_models(object, "L", uniform);
    ASSERT_EQ(uniform_models.size(), models.size());
    std::size_t differ = 0;
    for (std::size_t i = 0; i < models.size(); ++i) {
        const pk::LocalModel& m = models[i];
        const pk::KdTree tree(m.cloud);
        pk::IssParams iss;
        iss.non_max_radius = tp.pipeline.model_keypoint_radius;
        iss.salient_radius = 1.5f * tp.pipeline.model_keypoint_radius;
        EXPECT_EQ(m.keypoints, pk::detect_iss_keypoints(m.cloud, tree, iss).indices) << i;
        EXPECT_FALSE(m.keypoints.empty()) << i;
        differ += m.keypoints != uniform_models[i].keypoints ? 1 : 0;
    }
    EXPECT_EQ(differ, models.size());  // not uniform sampling's key points
    const Eigen::Isometry3f T_scene_model = pk::testing::bumpy_scene_pose();
    const pk::Detection d = detect_once(models, tp.pipeline, T_scene_model);
    EXPECT_LT(angle_deg(d.T_scene_model.linear(), T_scene_model.linear()), 2.0);
    // A bad salient ratio is an error naming it.
    pk::LocalPipelineParams bad = tp.pipeline;
    bad.iss_salient_ratio = 0.0f;
    EXPECT_THROW((void)pk::prepare_local_model(models[0].cloud, "L", bad), pk::InvalidArgument);
    EXPECT_EQ(pk::local_keypoints_from_string("iss"), pk::LocalKeypoints::kIss);
    EXPECT_EQ(pk::to_string(pk::LocalKeypoints::kUniform), "uniform");
    EXPECT_THROW((void)pk::local_keypoints_from_string("harris"), pk::InvalidArgument);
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
