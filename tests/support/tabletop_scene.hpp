// SPDX-License-Identifier: BSD-3-Clause
#pragma once
// Rendered tabletop scenes with ground truth for the global recognition pipeline (tests and
// bench share it): real meshes (Debian libcgal-demo) scaled to object size, placed upright on a
// 1 m x 1 m table at known positions and yaw angles, seen by a Kinect v2 (render module's noise
// model) from about 1 m above and in front of the table. The scene frame is the camera's
// (sensor at the origin), like a Kinect frame.

#include <algorithm>
#include <cstdint>
#include <filesystem>
#include <string>
#include <vector>

#include <Eigen/Geometry>

#include "pointkit/core/mesh.hpp"
#include "pointkit/core/point_cloud.hpp"
#include "pointkit/io/point_cloud_io.hpp"
#include "pointkit/render/camera.hpp"
#include "pointkit/render/rasterizer.hpp"
#include "pointkit/render/sensor.hpp"

namespace pointkit::testing {

/// `mesh` centred on its bounding-box centre and scaled so that its largest extent is `size` [m].
inline Mesh normalized_mesh(Mesh mesh, float size) {
    Eigen::Vector3f lo = Eigen::Vector3f::Constant(1e30f), hi = -lo;
    for (const auto& v : mesh.vertices) {
        lo = lo.cwiseMin(v);
        hi = hi.cwiseMax(v);
    }
    const Eigen::Vector3f c = 0.5f * (lo + hi);
    const float s = size / (hi - lo).maxCoeff();
    for (auto& v : mesh.vertices) v = (v - c) * s;
    mesh.normals.clear();
    return mesh;
}

/// Reads a mesh file and normalises it (normalized_mesh).
inline Mesh load_object_mesh(const std::filesystem::path& path, float size = 0.2f) {
    return normalized_mesh(read_mesh(path), size);
}

/// Where an object stands on the table: table frame x right, y away from the camera, z up.
struct TablePlacement {
    float x = 0.0f;    ///< [m]
    float y = 0.0f;    ///< [m]
    float yaw = 0.0f;  ///< about the table's z [rad]
};

/// An object of a rendered scene and its ground-truth pose.
struct PlacedObject {
    int model = 0;  ///< index into the meshes given
    Eigen::Isometry3f T_scene_model = Eigen::Isometry3f::Identity();
};

struct TabletopScene {
    PointCloud cloud;  ///< organized Kinect v2 frame, camera frame, sensor at the origin
    std::vector<PlacedObject> objects;
    Eigen::Isometry3f T_table_camera = Eigen::Isometry3f::Identity();
};

/// The model-to-table pose of a placement: the mesh's +y turned to the table's +z (upright),
/// rotated by yaw, lowered onto the table (lowest vertex at z = 0) and moved to (x, y).
inline Eigen::Isometry3f table_pose(const Mesh& mesh, const TablePlacement& p) {
    const Eigen::Isometry3f up(
        Eigen::AngleAxisf(static_cast<float>(M_PI / 2), Eigen::Vector3f::UnitX()));
    const Eigen::Isometry3f yaw(Eigen::AngleAxisf(p.yaw, Eigen::Vector3f::UnitZ()));
    const Eigen::Isometry3f R = yaw * up;
    float zmin = 1e30f;
    for (const auto& v : mesh.vertices) zmin = std::min(zmin, (R * v).z());
    return Eigen::Translation3f(p.x, p.y, -zmin) * R;
}

/// Renders `meshes[model]` at each placement on a 1 m table with a Kinect v2 at `distance` [m]
/// from the table centre, `elevation` [rad] above the table plane, with sensor noise (seeded) or
/// without (`noise` false).
inline TabletopScene render_tabletop_scene(
    const std::vector<Mesh>& meshes, const std::vector<std::pair<int, TablePlacement>>& objects,
    uint64_t seed = 1, bool noise = true, float distance = 1.0f, float elevation = 0.8f) {
    Mesh world;
    const auto append = [&](const Mesh& m, const Eigen::Isometry3f& T) {
        const int base = static_cast<int>(world.vertices.size());
        for (const auto& v : m.vertices) world.vertices.push_back(T * v);
        for (const auto& t : m.triangles)
            world.triangles.emplace_back(t + Eigen::Vector3i::Constant(base));
    };
    Mesh table;
    table.vertices = {
        {-0.5f, -0.5f, 0.0f}, {0.5f, -0.5f, 0.0f}, {0.5f, 0.5f, 0.0f}, {-0.5f, 0.5f, 0.0f}};
    table.triangles = {{0, 1, 2}, {0, 2, 3}};
    append(table, Eigen::Isometry3f::Identity());
    TabletopScene scene;
    std::vector<Eigen::Isometry3f> T_table_model;
    for (const auto& [model, placement] : objects) {
        const Mesh& m = meshes[static_cast<std::size_t>(model)];
        T_table_model.push_back(table_pose(m, placement));
        append(m, T_table_model.back());
    }
    const Eigen::Vector3f eye(0.0f, -distance * std::cos(elevation),
                              distance * std::sin(elevation));
    scene.T_table_camera =
        look_at(eye, Eigen::Vector3f(0.0f, 0.0f, 0.05f), Eigen::Vector3f::UnitZ());
    SensorModel kinect = kinect_v2_sensor();
    if (!noise) {
        kinect.axial_noise = {0, 0, 0, 0};
        kinect.lateral_noise = 0.0;
        kinect.depth_resolution = 0.0;
        kinect.edge_dropout = 0.0;
        kinect.dropout = 0.0;
    }
    const SensorResult shot = capture_depth(world, kinect, scene.T_table_camera, seed);
    scene.cloud = depth_to_cloud(shot.image, kinect.camera, {.organized = true, .normals = false});
    for (std::size_t i = 0; i < objects.size(); ++i)
        scene.objects.push_back(
            {objects[i].first, scene.T_table_camera.inverse() * T_table_model[i]});
    return scene;
}

}  // namespace pointkit::testing
