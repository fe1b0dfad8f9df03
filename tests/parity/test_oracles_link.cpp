// SPDX-License-Identifier: BSD-3-Clause
// The oracles link and agree with pointkit on a trivial computation: the parity suite's own check.
#include <gtest/gtest.h>

#include <pcl/common/centroid.h>
#include <pcl/point_cloud.h>
#include <pcl/point_types.h>
#ifdef POINTKIT_HAVE_OPEN3D
#include <open3d/geometry/PointCloud.h>
#endif

#include "pointkit/core/point_cloud.hpp"

TEST(Oracles, PclAndOpen3dComputeTheSameCentroidAsPointkitBounds) {
    pointkit::PointCloud pk;
    pcl::PointCloud<pcl::PointXYZ> pc;
    for (int i = 0; i < 100; ++i) {
        const Eigen::Vector3f p(static_cast<float>(i), static_cast<float>(2 * i), 1.0f);
        pk.positions.push_back(p);
        pc.push_back(pcl::PointXYZ(p.x(), p.y(), p.z()));
    }
    Eigen::Vector4f c;
    pcl::compute3DCentroid(pc, c);
    const auto b = pointkit::compute_bounds(pk);
    EXPECT_FLOAT_EQ(c.x(), 0.5f * (b.min.x() + b.max.x()));
#ifdef POINTKIT_HAVE_OPEN3D
    open3d::geometry::PointCloud o3;
    for (const auto& p : pk.positions) o3.points_.push_back(p.cast<double>());
    EXPECT_NEAR(o3.GetCenter().y(), static_cast<double>(c.y()), 1e-4);
#endif
}
