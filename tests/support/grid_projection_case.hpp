// SPDX-License-Identifier: BSD-3-Clause
#pragma once
// The grid projection case shared by the parity test and the benchmark: the fused Stanford
// bunny scans at 3 mm voxels (about 9k points), 3 mm cells, padding 3 (PCL's default), and
// pcl::GridProjection run on it (the oracle; only tests/parity and bench include this).

#include <vector>

#include <pcl/point_types.h>
#include <pcl/surface/grid_projection.h>

#include "pointkit/core/point_cloud.hpp"

namespace pointkit::testing {

constexpr float kGridCaseVoxel = 0.003f;       ///< [m]
constexpr double kGridCaseResolution = 0.003;  ///< [m]
constexpr int kGridCasePadding = 3;
constexpr int kGridCaseMaxBinarySearchLevel = 10;

/// pcl::GridProjection's output: four points per quad.
struct PclGridMesh {
    std::vector<Eigen::Vector3f> points;
    std::size_t quads = 0;
};

inline PclGridMesh pcl_grid_projection(const PointCloud& cloud,
                                       double resolution = kGridCaseResolution,
                                       int padding = kGridCasePadding) {
    pcl::PointCloud<pcl::PointNormal>::Ptr in(new pcl::PointCloud<pcl::PointNormal>);
    for (std::size_t i = 0; i < cloud.size(); ++i) {
        pcl::PointNormal q;
        q.x = cloud.positions[i].x();
        q.y = cloud.positions[i].y();
        q.z = cloud.positions[i].z();
        q.normal_x = cloud.normals[i].x();
        q.normal_y = cloud.normals[i].y();
        q.normal_z = cloud.normals[i].z();
        q.curvature = 0.0f;
        in->push_back(q);
    }
    pcl::GridProjection<pcl::PointNormal> gp;
    gp.setResolution(resolution);
    gp.setPaddingSize(padding);
    gp.setNearestNeighborNum(50);
    gp.setMaxBinarySearchLevel(kGridCaseMaxBinarySearchLevel);
    gp.setInputCloud(in);
    pcl::PointCloud<pcl::PointNormal> points;
    std::vector<pcl::Vertices> polygons;
    gp.reconstruct(points, polygons);
    PclGridMesh m;
    m.quads = polygons.size();
    for (const auto& p : points) m.points.emplace_back(p.x, p.y, p.z);
    return m;
}

}  // namespace pointkit::testing
