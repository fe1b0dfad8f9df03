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

namespace pk = pointkit;

namespace {

/// Appends a closed axis-aligned box (outward, counter-clockwise faces).
void add_box(pk::Mesh& mesh, const Eigen::Vector3f& lo, const Eigen::Vector3f& hi) {
    const int base = static_cast<int>(mesh.vertices.size());
    for (int i = 0; i < 8; ++i)
        mesh.vertices.emplace_back((i & 1) ? hi.x() : lo.x(), (i & 2) ? hi.y() : lo.y(),
                                   (i & 4) ? hi.z() : lo.z());
    const int faces[6][4] = {{0, 2, 3, 1}, {4, 5, 7, 6}, {0, 1, 5, 4},
                             {2, 6, 7, 3}, {0, 4, 6, 2}, {1, 3, 7, 5}};
    for (const auto& f : faces) {
        mesh.triangles.emplace_back(base + f[0], base + f[1], base + f[2]);
        mesh.triangles.emplace_back(base + f[0], base + f[2], base + f[3]);
    }
}

/// A bumpy closed surface (latitude-longitude mesh, radius modulated: no symmetry), about
/// 16 x 13 x 19 cm.
pk::Mesh make_object() {
    pk::Mesh m;
    constexpr int kRows = 60;
    constexpr int kCols = 120;
    for (int i = 0; i <= kRows; ++i) {
        const double theta = M_PI * i / kRows;
        for (int j = 0; j < kCols; ++j) {
            const double phi = 2.0 * M_PI * j / kCols;
            const double r = 0.08 * (1.0 + 0.25 * std::sin(3.0 * theta) * std::cos(2.0 * phi) +
                                     0.1 * std::cos(5.0 * phi) + 0.05 * std::sin(7.0 * theta));
            m.vertices.emplace_back(static_cast<float>(r * std::sin(theta) * std::cos(phi)),
                                    static_cast<float>(0.8 * r * std::sin(theta) * std::sin(phi)),
                                    static_cast<float>(1.2 * r * std::cos(theta)));
        }
    }
    for (int i = 0; i < kRows; ++i) {
        for (int j = 0; j < kCols; ++j) {
            const int a = i * kCols + j;
            const int b = i * kCols + (j + 1) % kCols;
            const int c = (i + 1) * kCols + j;
            const int d = (i + 1) * kCols + (j + 1) % kCols;
            m.triangles.emplace_back(a, c, b);
            m.triangles.emplace_back(b, c, d);
        }
    }
    return m;
}

double angle_deg(const Eigen::Matrix3f& a, const Eigen::Matrix3f& b) {
    return static_cast<double>(Eigen::AngleAxisf(a.transpose() * b).angle()) * 180.0 / M_PI;
}

}  // namespace

TEST(Training, ViewsOfAMeshRecogniseItInARenderedScene) {
    const pk::Mesh object = make_object();
    pk::LocalTrainingParams tp;
    tp.views.level = 0;  // 20 views
    const std::vector<pk::LocalModel> models = pk::train_local_models(object, "L", tp);
    ASSERT_GE(models.size(), 10u);
    for (const auto& m : models) {
        EXPECT_EQ(m.name, "L");
        EXPECT_FALSE(m.keypoints.empty());
    }

    // The scene: the object 0.6 m in front of a Kinect-like camera, a floor behind it.
    Eigen::Isometry3f T_scene_model = Eigen::Isometry3f::Identity();
    T_scene_model.linear() =
        Eigen::AngleAxisf(2.0f, Eigen::Vector3f(0.3f, -1.0f, 0.5f).normalized()).toRotationMatrix();
    T_scene_model.translation() = Eigen::Vector3f(0.03f, -0.02f, 0.6f);
    pk::Mesh scene_mesh;
    for (const auto& v : object.vertices) scene_mesh.vertices.push_back(T_scene_model * v);
    scene_mesh.triangles = object.triangles;
    add_box(scene_mesh, {-0.5f, -0.5f, 0.75f}, {0.5f, 0.5f, 0.76f});
    const pk::PinholeCamera camera = pk::PinholeCamera::from_vertical_fov(640, 480, 0.8);
    const pk::DepthImage image =
        pk::render_depth(scene_mesh, camera, Eigen::Isometry3f::Identity());
    const pk::PointCloud scene = pk::depth_to_cloud(image, camera, {.organized = true});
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
    EXPECT_THROW((void)pk::train_local_models(make_object(), "L", tp), pk::InvalidArgument);
    tp.min_view_points = 100000000;
    tp.views.level = 0;
    EXPECT_THROW((void)pk::train_local_models(make_object(), "L", tp), pk::InvalidArgument);
}
