// SPDX-License-Identifier: BSD-3-Clause
#pragma once
/// @file
/// Rigid transforms of clouds and meshes, and small pose utilities.

#include "pointkit/core/mesh.hpp"
#include "pointkit/core/point_cloud.hpp"

namespace pointkit {

/// Returns T_target_source applied to every point (normals rotated, sensor pose moved along);
/// NaN points stay NaN.
[[nodiscard]] PointCloud transform_cloud(const PointCloud& cloud,
                                         const Isometry3f& T_target_source);

/// Returns T_target_source applied to every vertex (normals rotated).
[[nodiscard]] Mesh transform_mesh(const Mesh& mesh, const Isometry3f& T_target_source);

/// Rotation angle of R in radians, in [0, pi] (robust near 0 and pi).
[[nodiscard]] double rotation_angle(const Eigen::Matrix3d& R);

/// Angle [rad] and translation distance between two poses: of T_a^-1 * T_b.
struct PoseDifference {
    double angle = 0.0;
    double translation = 0.0;
};
[[nodiscard]] PoseDifference pose_difference(const Isometry3d& T_a, const Isometry3d& T_b);

}  // namespace pointkit
