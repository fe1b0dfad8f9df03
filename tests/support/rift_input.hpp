// SPDX-License-Identifier: BSD-3-Clause
#pragma once
// The RIFT / intensity-gradient case shared by the parity test and the benchmark: a coloured
// cloud read by pointkit, normals by pointkit (given to both libraries), the PCL copy as
// PointXYZI through pcl::PointCloudXYZRGBtoXYZI (PCL's RGB -> intensity) and every k-th finite
// point a key point. Only tests/parity and bench/ include it (it needs PCL).

#include <filesystem>
#include <memory>
#include <vector>

#include <pcl/point_cloud.h>
#include <pcl/point_types.h>
#include <pcl/point_types_conversion.h>

#include "pointkit/core/point_cloud.hpp"
#include "pointkit/features/normals.hpp"
#include "pointkit/io/point_cloud_io.hpp"

namespace pointkit::testing {

struct RiftInput {
    PointCloud cloud;  ///< positions, colours, normals
    std::vector<int> keys;
    pcl::PointCloud<pcl::PointXYZI>::Ptr xyzi{new pcl::PointCloud<pcl::PointXYZI>};
    pcl::PointCloud<pcl::Normal>::Ptr normals{new pcl::PointCloud<pcl::Normal>};
};

/// Reads `path` (which needs colours), estimates normals with `normal_radius` [m] and takes every
/// `key_stride`-th finite point as a key point.
inline RiftInput make_rift_input(const std::filesystem::path& path, float normal_radius,
                                 int key_stride) {
    RiftInput in;
    in.cloud = with_normals(read_point_cloud(path), {.radius = normal_radius});
    pcl::PointCloud<pcl::PointXYZRGB> rgb;
    rgb.resize(in.cloud.size());
    in.normals->resize(in.cloud.size());
    bool dense = true;
    for (std::size_t i = 0; i < in.cloud.size(); ++i) {
        const auto& p = in.cloud.positions[i];
        auto& q = rgb[i];
        q.x = p.x();
        q.y = p.y();
        q.z = p.z();
        q.r = in.cloud.colors[i].r;
        q.g = in.cloud.colors[i].g;
        q.b = in.cloud.colors[i].b;
        (*in.normals)[i].normal_x = in.cloud.normals[i].x();
        (*in.normals)[i].normal_y = in.cloud.normals[i].y();
        (*in.normals)[i].normal_z = in.cloud.normals[i].z();
        dense = dense && is_finite(p);
    }
    rgb.width = static_cast<std::uint32_t>(rgb.size());
    rgb.height = 1;
    pcl::PointCloudXYZRGBtoXYZI(rgb, *in.xyzi);
    in.xyzi->is_dense = dense;
    int finite = 0;
    for (std::size_t i = 0; i < in.cloud.size(); ++i)
        if (is_finite(in.cloud.positions[i]) && finite++ % key_stride == 0)
            in.keys.push_back(static_cast<int>(i));
    return in;
}

}  // namespace pointkit::testing
