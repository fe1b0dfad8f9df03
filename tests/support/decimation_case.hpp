// SPDX-License-Identifier: BSD-3-Clause
#pragma once
// The quadric decimation case shared by the parity test and the benchmark: Open3D's Poisson
// mesh of the fused Stanford bunny scans at depth 8 (about 297k triangles; the "Poisson bunny"
// of issue 7) decimated to 10% of its triangles, and the conversions between pointkit and
// Open3D meshes (only tests/parity and bench include this).

#include <cstddef>
#include <memory>

#include <open3d/geometry/PointCloud.h>
#include <open3d/geometry/TriangleMesh.h>

#include "pointkit/core/mesh.hpp"
#include "pointkit/core/point_cloud.hpp"

namespace pointkit::testing {

constexpr int kDecimationCaseDepth = 8;
constexpr double kDecimationCaseRatio = 0.1;

inline Mesh from_open3d(const open3d::geometry::TriangleMesh& m) {
    Mesh out;
    for (const auto& v : m.vertices_) out.vertices.push_back(v.cast<float>());
    for (const auto& t : m.triangles_) out.triangles.emplace_back(t.x(), t.y(), t.z());
    return out;
}

inline std::shared_ptr<open3d::geometry::TriangleMesh> to_open3d(const Mesh& m) {
    auto out = std::make_shared<open3d::geometry::TriangleMesh>();
    for (const auto& v : m.vertices) out->vertices_.push_back(v.cast<double>());
    for (const auto& t : m.triangles) out->triangles_.push_back(t);
    return out;
}

/// Open3D's Poisson mesh of `cloud` (positions and normals) at kDecimationCaseDepth.
inline Mesh open3d_poisson_mesh(const PointCloud& cloud, int threads) {
    open3d::geometry::PointCloud o3;
    for (std::size_t i = 0; i < cloud.size(); ++i) {
        o3.points_.push_back(cloud.positions[i].cast<double>());
        o3.normals_.push_back(cloud.normals[i].cast<double>());
    }
    auto [mesh, density] = open3d::geometry::TriangleMesh::CreateFromPointCloudPoisson(
        o3, kDecimationCaseDepth, 0.0f, 1.1f, false, threads);
    return from_open3d(*mesh);
}

/// The target of the case: 10% of the triangles, rounded.
inline std::size_t decimation_case_target(const Mesh& m) {
    return static_cast<std::size_t>(static_cast<double>(m.triangles.size()) * kDecimationCaseRatio +
                                    0.5);
}

}  // namespace pointkit::testing
