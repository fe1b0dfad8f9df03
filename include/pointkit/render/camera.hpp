// SPDX-License-Identifier: BSD-3-Clause
#pragma once
/// @file
/// Pinhole camera model of the depth rasteriser and the virtual sensors.
///
/// Camera frame: x right, y down, z forward along the optical axis (PCL's and OpenCV's
/// convention). Image coordinates: pixel (u, v) (column, row) has its centre at (u, v), so the
/// image covers [-0.5, width - 0.5] x [-0.5, height - 0.5]; a point (x, y, z) projects to
/// (fx x / z + cx, fy y / z + cy).

#include <cstdint>

#include <Eigen/Core>
#include <Eigen/Geometry>

namespace pointkit {

/// Intrinsics of an undistorted pinhole camera.
struct PinholeCamera {
    uint32_t width = 0;   ///< image columns
    uint32_t height = 0;  ///< image rows
    double fx = 0.0;      ///< focal length [pixels], horizontal
    double fy = 0.0;      ///< focal length [pixels], vertical
    double cx = 0.0;      ///< principal point, column [pixels]
    double cy = 0.0;      ///< principal point, row [pixels]

    /// Camera whose image spans the full horizontal and vertical fields of view [rad] edge to
    /// edge: fx = width / (2 tan(h/2)), fy = height / (2 tan(v/2)), principal point at the
    /// image centre ((width - 1) / 2, (height - 1) / 2).
    /// @throws InvalidArgument for a zero size or a field of view outside (0, pi).
    [[nodiscard]] static PinholeCamera from_fov(uint32_t width, uint32_t height,
                                                double horizontal_fov, double vertical_fov);

    /// Square pixels (fx == fy) with the given vertical field of view [rad], as VTK's and
    /// PCL's view angle.
    [[nodiscard]] static PinholeCamera from_vertical_fov(uint32_t width, uint32_t height,
                                                         double vertical_fov);

    /// Horizontal and vertical fields of view [rad], edge to edge.
    [[nodiscard]] double horizontal_fov() const;
    [[nodiscard]] double vertical_fov() const;

    /// Image position of a camera-frame point (z must be > 0).
    [[nodiscard]] Eigen::Vector2d project(const Eigen::Vector3d& p_camera) const {
        return {fx * p_camera.x() / p_camera.z() + cx, fy * p_camera.y() / p_camera.z() + cy};
    }

    /// Ray through image position (u, v), scaled so that its z is 1.
    [[nodiscard]] Eigen::Vector3d ray(double u, double v) const {
        return {(u - cx) / fx, (v - cy) / fy, 1.0};
    }

    /// Throws InvalidArgument (naming the field and value) unless width, height > 0 and
    /// fx, fy > 0 and all four are finite.
    void validate() const;
};

/// Pose of a camera at `eye` looking at `target` [m], in the frame of both points
/// (T_frame_camera). The image's "up" (camera -y) is the projection of `up` on the image
/// plane; when `up` is parallel to the viewing direction, eye x UnitX is used instead (as PCL's
/// RenderViewsTesselatedSphere). @throws InvalidArgument when eye == target.
[[nodiscard]] Eigen::Isometry3f look_at(const Eigen::Vector3f& eye, const Eigen::Vector3f& target,
                                        const Eigen::Vector3f& up = Eigen::Vector3f::UnitY());

}  // namespace pointkit
