// SPDX-License-Identifier: BSD-3-Clause
#include "pointkit/core/transforms.hpp"

#include <algorithm>
#include <cmath>

namespace pointkit {

PointCloud transform_cloud(const PointCloud& cloud, const Isometry3f& T_target_source) {
    PointCloud out = cloud;
    const Eigen::Matrix3f R = T_target_source.rotation();
    const Eigen::Vector3f t = T_target_source.translation();
    for (auto& p : out.positions) p = R * p + t;  // NaN stays NaN
    for (auto& n : out.normals) n = R * n;
    out.sensor_origin = R * cloud.sensor_origin + t;
    out.sensor_orientation = Eigen::Quaternionf(R) * cloud.sensor_orientation;
    return out;
}

Mesh transform_mesh(const Mesh& mesh, const Isometry3f& T_target_source) {
    Mesh out = mesh;
    const Eigen::Matrix3f R = T_target_source.rotation();
    const Eigen::Vector3f t = T_target_source.translation();
    for (auto& v : out.vertices) v = R * v + t;
    for (auto& n : out.normals) n = R * n;
    return out;
}

double rotation_angle(const Eigen::Matrix3d& R) {
    // atan2 of |axis part| and the cosine part is accurate near 0 and pi, unlike acos(trace).
    const Eigen::Vector3d s(R(2, 1) - R(1, 2), R(0, 2) - R(2, 0), R(1, 0) - R(0, 1));
    const double c = R.trace() - 1.0;
    return std::atan2(s.norm(), c);
}

PoseDifference pose_difference(const Isometry3d& T_a, const Isometry3d& T_b) {
    const Isometry3d d = T_a.inverse() * T_b;
    return {rotation_angle(d.rotation()), d.translation().norm()};
}

}  // namespace pointkit
