// SPDX-License-Identifier: BSD-3-Clause
#pragma once
// Synthetic recognition objects shared by the training and model library tests: an asymmetric
// bumpy mesh, boxes, and a Kinect-like scene with the mesh at a known pose in front of a floor.

#include <cmath>

#include <Eigen/Geometry>

#include "pointkit/core/mesh.hpp"
#include "pointkit/core/point_cloud.hpp"
#include "pointkit/render/camera.hpp"
#include "pointkit/render/rasterizer.hpp"

namespace pointkit::testing {

/// Appends a closed axis-aligned box (outward, counter-clockwise faces).
inline void add_box(Mesh& mesh, const Eigen::Vector3f& lo, const Eigen::Vector3f& hi) {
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
inline Mesh make_bumpy_mesh() {
    Mesh m;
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

/// The mesh at T_scene_model 0.6 m in front of a 640 x 480 camera at the origin (organized,
/// NaN where nothing is hit), a floor behind it.
inline PointCloud render_scene(const Mesh& object, const Eigen::Isometry3f& T_scene_model) {
    Mesh scene_mesh;
    for (const auto& v : object.vertices) scene_mesh.vertices.push_back(T_scene_model * v);
    scene_mesh.triangles = object.triangles;
    add_box(scene_mesh, {-0.5f, -0.5f, 0.75f}, {0.5f, 0.5f, 0.76f});
    const PinholeCamera camera = PinholeCamera::from_vertical_fov(640, 480, 0.8);
    const DepthImage image = render_depth(scene_mesh, camera, Eigen::Isometry3f::Identity());
    return depth_to_cloud(image, camera, {.organized = true});
}

/// The pose test_training and test_model_library place the bumpy mesh at.
inline Eigen::Isometry3f bumpy_scene_pose() {
    Eigen::Isometry3f T = Eigen::Isometry3f::Identity();
    T.linear() =
        Eigen::AngleAxisf(2.0f, Eigen::Vector3f(0.3f, -1.0f, 0.5f).normalized()).toRotationMatrix();
    T.translation() = Eigen::Vector3f(0.03f, -0.02f, 0.6f);
    return T;
}

}  // namespace pointkit::testing
