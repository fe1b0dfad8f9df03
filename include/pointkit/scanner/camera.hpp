// SPDX-License-Identifier: BSD-3-Clause
#pragma once
/// @file
/// The scanner's depth cameras: one interface, frames as point clouds with a timestamp.

#include <cstdint>
#include <optional>
#include <string>

#include "pointkit/core/point_cloud.hpp"
#include "pointkit/render/camera.hpp"

namespace pointkit {

/// One frame of a depth camera.
struct CameraFrame {
    /// The points in the camera frame (x right, y down, z forward): organized (width x height,
    /// NaN where no return) for depth cameras, or unorganized (e.g. a file sequence of scans).
    PointCloud cloud;
    double timestamp = 0.0;  ///< capture time [s] (epoch or sequence-relative; see the camera)
    uint64_t index = 0;      ///< 0, 1, 2, ... in capture order
    std::string source;      ///< file name or device/frame description, for reports
};

/// A source of depth frames.
class Camera {
  public:
    virtual ~Camera() = default;
    /// The next frame, or std::nullopt when a finite sequence is exhausted.
    /// @throws IoError / ParseError when the device or a file fails (naming it).
    [[nodiscard]] virtual std::optional<CameraFrame> next_frame() = 0;
    /// Intrinsics of the depth image when known (organized cameras), else std::nullopt.
    [[nodiscard]] virtual std::optional<PinholeCamera> intrinsics() const { return std::nullopt; }
    /// One line for reports ("files: dir (36 frames)", "virtual turntable: man.off, kinect2").
    [[nodiscard]] virtual std::string description() const = 0;
};

}  // namespace pointkit
