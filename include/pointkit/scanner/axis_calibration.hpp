// SPDX-License-Identifier: BSD-3-Clause
#pragma once
/// @file
/// Calibration of the turntable's rotation axis in the camera frame from depth frames of the table
/// (empty or loaded): the table top's plane gives the axis direction, a circle fitted to the rim
/// of the disc gives the centre.

#include <span>

#include <Eigen/Core>

#include "pointkit/core/point_cloud.hpp"

namespace pointkit {

/// Parameters of calibrate_turntable_axis. Lengths in metres, in the camera frame.
struct AxisCalibrationParams {
    /// Roughly "up" in the camera frame; the table top is the highest plane within
    /// `max_tilt_degrees` of it (the floor is lower, walls are steep). Camera y points down.
    Eigen::Vector3f up_hint{0.0f, -1.0f, 0.0f};
    float max_tilt_degrees = 45.0f;
    float plane_threshold = 0.004f;   ///< RANSAC inlier distance for the table plane
    float cluster_tolerance = 0.01f;  ///< the disc is the largest connected part of the plane
    int min_plane_points = 500;       ///< fewer inliers: not a table
    int rim_bins = 180;               ///< angular bins around the centre for rim samples
    /// Pass/fail thresholds (the quality figures below must not exceed them).
    float max_plane_rms = 0.003f;
    float max_rim_rms = 0.003f;
    float min_rim_coverage = 0.4f;  ///< fraction of the rim's bins seen (occlusion by a load)
    uint64_t seed = 0;
    int threads = 0;
};

/// The calibrated axis and how good it is.
struct AxisCalibration {
    Eigen::Vector3f origin = Eigen::Vector3f::Zero();      ///< centre of the table top [m]
    Eigen::Vector3f direction = Eigen::Vector3f::UnitY();  ///< unit, pointing up (toward up_hint)
    float table_radius = 0.0f;                             ///< radius of the rim circle [m]
    float plane_rms = 0.0f;        ///< RMS distance of the table points to their plane [m]
    float rim_rms = 0.0f;          ///< RMS distance of the rim samples to the circle [m]
    float rim_coverage = 0.0f;     ///< fraction of rim bins with a sample on the circle
    std::size_t table_points = 0;  ///< points of the table top used
    bool passed = false;           ///< every quality figure within its threshold
    std::string summary;           ///< one line: the figures and, when failed, which one
};

/// Calibrates the axis from frames of a static camera looking at the turntable (the frames are
/// merged; the table may turn between them). A turn of the table about the returned axis by the
/// table's angle maps a point of the object to where the camera sees it after that turn.
/// @throws InvalidArgument for bad parameters or when no table plane is found (with the reason).
[[nodiscard]] AxisCalibration calibrate_turntable_axis(std::span<const PointCloud> frames,
                                                       const AxisCalibrationParams& params = {});

/// The pose change of the object after the table turned by `radians` about `axis`
/// (counter-clockwise seen from the axis' tip): rotation about the axis line.
[[nodiscard]] Eigen::Isometry3f turntable_motion(const AxisCalibration& axis, double radians);

}  // namespace pointkit
