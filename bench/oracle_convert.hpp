// SPDX-License-Identifier: BSD-3-Clause
#pragma once
// Conversions between pointkit and PCL / Open3D types for benchmarks, by plain element copies
// (never sharing Eigen objects across the boundary).

#include <memory>

#include <open3d/geometry/PointCloud.h>
#include <pcl/point_cloud.h>
#include <pcl/point_types.h>

#include "pointkit/core/point_cloud.hpp"

namespace pointkit::bench {

/// PCL PointXYZ cloud with the same points (NaN kept, organized layout kept).
inline pcl::PointCloud<pcl::PointXYZ>::Ptr to_pcl_xyz(const PointCloud& c) {
    auto out = std::make_shared<pcl::PointCloud<pcl::PointXYZ>>();
    out->resize(c.size());
    for (std::size_t i = 0; i < c.size(); ++i) {
        (*out)[i].x = c.positions[i].x();
        (*out)[i].y = c.positions[i].y();
        (*out)[i].z = c.positions[i].z();
    }
    out->width = c.width;
    out->height = c.height;
    out->is_dense = c.is_dense();
    out->sensor_origin_ =
        Eigen::Vector4f(c.sensor_origin.x(), c.sensor_origin.y(), c.sensor_origin.z(), 0.0f);
    out->sensor_orientation_ =
        Eigen::Quaternionf(c.sensor_orientation.w(), c.sensor_orientation.x(),
                           c.sensor_orientation.y(), c.sensor_orientation.z());
    return out;
}

/// PCL PointNormal cloud (normals and curvature copied when present).
inline pcl::PointCloud<pcl::PointNormal>::Ptr to_pcl_point_normal(const PointCloud& c) {
    auto out = std::make_shared<pcl::PointCloud<pcl::PointNormal>>();
    out->resize(c.size());
    for (std::size_t i = 0; i < c.size(); ++i) {
        auto& p = (*out)[i];
        p.x = c.positions[i].x();
        p.y = c.positions[i].y();
        p.z = c.positions[i].z();
        if (c.has_normals()) {
            p.normal_x = c.normals[i].x();
            p.normal_y = c.normals[i].y();
            p.normal_z = c.normals[i].z();
        }
        if (c.has_curvatures()) p.curvature = c.curvatures[i];
    }
    out->width = c.width;
    out->height = c.height;
    out->is_dense = c.is_dense();
    return out;
}

/// Open3D cloud of the finite points (Open3D has no notion of invalid points).
inline std::shared_ptr<open3d::geometry::PointCloud> to_open3d(const PointCloud& c) {
    auto out = std::make_shared<open3d::geometry::PointCloud>();
    out->points_.reserve(c.size());
    for (std::size_t i = 0; i < c.size(); ++i) {
        if (!is_finite(c.positions[i])) continue;
        out->points_.push_back(c.positions[i].cast<double>());
        if (c.has_normals()) out->normals_.push_back(c.normals[i].cast<double>());
    }
    return out;
}

}  // namespace pointkit::bench
