// SPDX-License-Identifier: BSD-3-Clause
#pragma once
/// @file
/// Box crops: PCL's CropBox (min/max in a box frame given by a transform, a translation and
/// roll-pitch-yaw angles) and an oriented box given by its centre, size and rotation (the
/// scanner's crop cube). Matches pcl::CropBox (pcl/filters/crop_box.h).

#include "pointkit/core/point_cloud.hpp"

namespace pointkit {

/// Parameters of crop_box(), with pcl::CropBox's meaning and defaults. A point p is inside when
/// q = R(rotation)^-1 * (transform * p - translation) satisfies min <= q <= max on every axis
/// (bounds inclusive).
struct CropBoxParams {
    Eigen::Vector3f min = Eigen::Vector3f::Constant(-1.0f);  ///< box minimum in its frame [m]
    Eigen::Vector3f max = Eigen::Vector3f::Constant(1.0f);   ///< box maximum in its frame [m]
    Eigen::Vector3f translation = Eigen::Vector3f::Zero();   ///< box origin [m] (setTranslation)
    /// Box rotation as roll, pitch, yaw [rad] (setRotation): R = Rz(yaw) * Ry(pitch) * Rx(roll).
    Eigen::Vector3f rotation = Eigen::Vector3f::Zero();
    /// Applied to the points before the box test (setTransform).
    Eigen::Affine3f transform = Eigen::Affine3f::Identity();
    bool negative = false;  ///< keep the points outside the box instead
};

/// Indices (ascending) of the finite points inside the box (outside with `negative`; non-finite
/// points are never kept). Throws InvalidArgument when min > max on an axis or a parameter is
/// not finite.
[[nodiscard]] Indices crop_box(const PointCloud& cloud, const CropBoxParams& params);

/// An oriented box: centre, edge lengths and orientation R_cloud_box (box axes in cloud
/// coordinates). A point p is inside when |R^T (p - center)| <= size / 2 on every axis.
struct OrientedBoxParams {
    Eigen::Vector3f center = Eigen::Vector3f::Zero();              ///< box centre [m]
    Eigen::Vector3f size = Eigen::Vector3f::Ones();                ///< edge lengths [m], > 0
    Eigen::Quaternionf rotation = Eigen::Quaternionf::Identity();  ///< R_cloud_box
    bool negative = false;  ///< keep the points outside the box instead
};

/// Indices (ascending) of the finite points inside the oriented box (outside with `negative`).
/// Throws InvalidArgument when a size is <= 0 or a parameter is not finite.
[[nodiscard]] Indices crop_oriented_box(const PointCloud& cloud, const OrientedBoxParams& params);

/// R = Rz(yaw) * Ry(pitch) * Rx(roll), PCL's getTransformation convention (angles in radians).
[[nodiscard]] Eigen::Quaternionf rotation_from_rpy(const Eigen::Vector3f& roll_pitch_yaw);

}  // namespace pointkit
