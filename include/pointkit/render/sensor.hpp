// SPDX-License-Identifier: BSD-3-Clause
#pragma once
/// @file
/// Depth sensor models: intrinsics, working range and a seeded, deterministic noise process
/// applied to a clean rendered depth image.
///
/// Axial noise follows the form of the Kinect v2 model of P. Fankhauser, M. Bloesch,
/// D. Rodriguez, R. Kaestner, M. Hutter, R. Siegwart, "Kinect v2 for Mobile Robot Navigation:
/// Evaluation and Modeling", ICAR 2015 (their indoor fit):
///   sigma_z(z, theta) = a0 + a1 z + a2 z^2 + a3 z^(3/2) theta^2 / (pi/2 - theta)^2
/// with z the depth [m] and theta the angle between the viewing ray and the surface normal.
/// The same form with other coefficients covers structured-light sensors (Nguyen, Izadi,
/// Lovell, "Modeling Kinect Sensor Noise for Improved 3D Reconstruction and Tracking",
/// 3DIMPVT 2012, use a0 + a2 (z - 0.4)^2 for the Kinect v1).

#include <array>
#include <cstddef>
#include <cstdint>
#include <limits>
#include <numbers>
#include <string>

#include "pointkit/core/mesh.hpp"
#include "pointkit/render/camera.hpp"
#include "pointkit/render/rasterizer.hpp"

namespace pointkit {

/// A depth sensor. Every field is a plain parameter, so this struct is also the "generic"
/// sensor; ideal_sensor() and kinect_v2_sensor() fill it for the two built-in models.
struct SensorModel {
    std::string name = "ideal";
    PinholeCamera camera;
    float min_range = 0.0f;  ///< returns nearer than this depth [m] are dropped
    float max_range = std::numeric_limits<float>::infinity();  ///< and farther than this [m]
    /// Axial (depth) noise coefficients a0..a3 of sigma_z(z, theta) above [m, 1, 1/m, 1/sqrt(m)].
    std::array<double, 4> axial_noise = {0.0, 0.0, 0.0, 0.0};
    /// Lateral noise: each pixel takes the clean depth of a neighbour offset by a Gaussian of
    /// this standard deviation [pixels] per axis, rounded (0 = off).
    double lateral_noise = 0.0;
    double depth_resolution = 0.0;  ///< reported depths are multiples of this [m]; 0 = exact
    /// Returns whose incidence angle (ray vs surface normal) exceeds this [rad] are dropped.
    double max_incidence_angle = std::numbers::pi / 2.0;
    /// A pixel is at a depth discontinuity when one of its 4 neighbours in the image has no
    /// return or a
    /// depth differing by more than this fraction of its own depth; 0 disables the test.
    double edge_threshold = 0.0;
    double edge_dropout = 0.0;  ///< probability that a return at a discontinuity is dropped
    double dropout = 0.0;       ///< probability that any other return is dropped

    /// sigma_z(z, theta) [m] for depth z [m] and incidence angle theta [rad] (clamped below
    /// pi/2). Never negative.
    [[nodiscard]] double axial_sigma(double z, double theta) const;

    /// Throws InvalidArgument naming the field when a value is out of its documented range.
    void validate() const;
};

/// A noise-free sensor with this camera and an unlimited range.
[[nodiscard]] SensorModel ideal_sensor(const PinholeCamera& camera);

/// Microsoft Kinect v2 (Kinect for Windows v2) depth camera: 512 x 424 pixels, 70.6 x 60 deg
/// field of view, 0.5-4.5 m range, 1 mm depth steps, Fankhauser et al.'s axial noise
/// (1.5 - 0.5 z + 0.3 z^2 [mm] head-on, 0.1 z^1.5 theta^2/(pi/2 - theta)^2 [mm] more at an
/// angle), returns steeper than 80 deg dropped, and half the pixels next to a depth jump of
/// 5% (or next to no return) dropped, like the flying-pixel filter of the Kinect v2 driver.
[[nodiscard]] SensorModel kinect_v2_sensor();

/// "ideal" (with `camera`) or "kinect2"; throws InvalidArgument for another name.
[[nodiscard]] SensorModel sensor_by_name(const std::string& name, const PinholeCamera& camera);

/// What simulate_sensor() did.
struct SensorResult {
    DepthImage image;              ///< noisy depth; triangles / normals follow the sampled pixel
    std::size_t returns = 0;       ///< pixels with a depth in the result
    std::size_t out_of_range = 0;  ///< returns dropped by min_range / max_range
    std::size_t grazing = 0;       ///< dropped by max_incidence_angle
    std::size_t edge = 0;          ///< dropped at depth discontinuities
    std::size_t random = 0;        ///< dropped by `dropout`
};

/// Applies the sensor's noise process to a clean depth image rendered with its camera.
///
/// Per pixel, in order: lateral offset; the clean depth there; grazing-angle, discontinuity and
/// random dropouts; Gaussian axial noise; quantisation; range check. Every random draw is a hash
/// of (seed, pixel, draw), so the result depends only on the inputs and the seed, never on the
/// thread count.
/// @throws InvalidArgument when the image size differs from the sensor camera's, when the
///         model needs incidence angles (a3 != 0 or max_incidence_angle < pi/2) and the image
///         has no normals, or when the model is invalid.
[[nodiscard]] SensorResult simulate_sensor(const DepthImage& clean, const SensorModel& sensor,
                                           uint64_t seed, int threads = 0);

/// Renders `mesh` with the sensor's camera at T_mesh_camera (with normals, culling as in
/// `raster`) and applies simulate_sensor().
[[nodiscard]] SensorResult capture_depth(const Mesh& mesh, const SensorModel& sensor,
                                         const Eigen::Isometry3f& T_mesh_camera, uint64_t seed,
                                         RasterParams raster = {});

}  // namespace pointkit
