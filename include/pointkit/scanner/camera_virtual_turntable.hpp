// SPDX-License-Identifier: BSD-3-Clause
#pragma once
/// @file
/// A virtual depth camera looking at a mesh that stands on a turntable, for scans without
/// hardware and for ground-truth tests of the scanning pipeline.
///
/// World frame ("table frame"): origin at the centre of the table top, +y up (the rotation
/// axis), the object standing on y = 0 and centred on the axis. A turn by `angle` [rad] rotates
/// the object counter-clockwise seen from above (right-handed about +y), as Turntable counts it.
/// The scene is the object, the table disc (a cylinder whose top is y = 0) and a background
/// wall behind the object, rendered with a sensor model (Kinect v2 by default).

#include <cstdint>
#include <memory>
#include <optional>
#include <string>

#include "pointkit/core/mesh.hpp"
#include "pointkit/render/sensor.hpp"
#include "pointkit/scanner/camera.hpp"
#include "pointkit/scanner/turntable.hpp"

namespace pointkit {

/// Parameters of VirtualTurntableCamera. Lengths in metres.
struct VirtualTurntableParams {
    /// The object's up direction in its own mesh frame (e.g. UnitZ for CGAL's man.off).
    Eigen::Vector3f mesh_up = Eigen::Vector3f::UnitY();
    /// Scale the object uniformly to this height along `mesh_up` (0 = keep its size).
    float object_height = 0.0f;
    /// Table disc radius (0 = 1.25 x the object's largest distance from the axis, at least
    /// 0.1) and thickness.
    float table_radius = 0.0f;
    float table_thickness = 0.03f;
    int table_segments = 96;  ///< polygon sides of the disc
    bool table = true;        ///< draw the table disc
    /// Wall facing the camera, this far behind the axis (0 = no wall).
    float wall_distance = 1.0f;
    /// Camera pose in the table frame (T_table_camera). When unset: the camera looks
    /// horizontally-ish at the object's mid-height from the -z side, from the distance at which
    /// the object, its table and margin `fit_margin` fill the sensor's field of view, from
    /// `camera_elevation` above mid-height.
    std::optional<Eigen::Isometry3f> T_table_camera = std::nullopt;
    float fit_margin = 1.15f;
    float camera_elevation = 0.3f;  ///< [m] above the object's mid-height (default pose only)
    SensorModel sensor = kinect_v2_sensor();
    uint64_t seed = 0;  ///< frame i uses seed + i
    double fps = 30.0;  ///< timestamps: index / fps [s]
    int threads = 0;
};

/// Renders depth frames of a mesh on a (virtual) turntable.
class VirtualTurntableCamera final : public Camera {
  public:
    /// `name` is used in descriptions (e.g. the mesh file name).
    /// @throws InvalidArgument for an empty mesh, bad parameters, or a camera pose (default or
    ///         given) from which nothing of the object lies within the sensor's range.
    VirtualTurntableCamera(const Mesh& object, VirtualTurntableParams params = {},
                           std::string name = "mesh");

    /// The frame at table angle `angle` [rad]; advances the frame index (and the noise seed).
    [[nodiscard]] CameraFrame capture(double angle);
    /// A frame of the empty table (the object taken off), as a rig is calibrated before the
    /// object is put on: calibrate_turntable_axis then sees the whole rim. Frame k of the empty
    /// table uses noise seed seed + 1000000 + k; the index of the object's frames is unchanged.
    [[nodiscard]] CameraFrame capture_empty_table();
    /// capture() at the attached turntable's angle (0 when none is attached).
    [[nodiscard]] std::optional<CameraFrame> next_frame() override;
    /// Reads the angle of `table` in next_frame() (not owned; nullptr detaches).
    void attach(const Turntable* table) { turntable_ = table; }

    [[nodiscard]] std::optional<PinholeCamera> intrinsics() const override {
        return params_.sensor.camera;
    }
    [[nodiscard]] std::string description() const override;

    /// Ground truth. The camera pose in the table frame.
    [[nodiscard]] const Eigen::Isometry3f& T_table_camera() const { return T_table_camera_; }
    /// Where the object is after a turn by `angle`: p_table = T_table_object(angle) * p_object,
    /// with p_object in the (scaled, placed) object frame = the table frame at angle 0.
    [[nodiscard]] static Eigen::Isometry3f T_table_object(double angle);
    /// The object as placed on the table at angle 0 (scaled, standing on y = 0, centred).
    [[nodiscard]] const Mesh& placed_object() const { return object_; }
    /// The static scene (table disc and wall) in the table frame.
    [[nodiscard]] const Mesh& static_scene() const { return scene_; }
    /// The axis in the camera frame: the table-top centre and the unit up direction.
    [[nodiscard]] Eigen::Vector3f axis_origin_camera() const;
    [[nodiscard]] Eigen::Vector3f axis_direction_camera() const;
    [[nodiscard]] float table_radius() const { return table_radius_; }

  private:
    VirtualTurntableParams params_;
    std::string name_;
    Mesh object_;
    Mesh scene_;
    Eigen::Isometry3f T_table_camera_ = Eigen::Isometry3f::Identity();
    float table_radius_ = 0.0f;
    const Turntable* turntable_ = nullptr;
    uint64_t index_ = 0;
    uint64_t empty_index_ = 0;
};

}  // namespace pointkit
