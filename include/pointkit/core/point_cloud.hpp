// SPDX-License-Identifier: BSD-3-Clause
#pragma once
/// @file
/// PointCloud: pointkit's one concrete cloud type, a structure of arrays.

#include <cmath>
#include <cstddef>
#include <cstdint>
#include <limits>
#include <string>
#include <vector>

#include "pointkit/core/types.hpp"

namespace pointkit {

/// Storage type of a field, as in PCD's TYPE/SIZE pairs (and PLY's property types).
enum class ScalarType : uint8_t {
    kInt8,
    kUint8,
    kInt16,
    kUint16,
    kInt32,
    kUint32,
    kInt64,
    kUint64,
    kFloat32,
    kFloat64
};

/// Size in bytes of one value of `type`.
[[nodiscard]] std::size_t scalar_size(ScalarType type);

/// A field pointkit has no named attribute for (e.g. PCD `_` padding is dropped, but `range`,
/// `confidence` or a 33-count `fpfh` are kept here). `values` holds size() * count numbers,
/// point-major; doubles represent every 8-32-bit type and float exactly, so files round-trip.
struct ExtraField {
    std::string name;
    ScalarType type = ScalarType::kFloat32;
    int count = 1;
    std::vector<double> values;
};

/// A point cloud as a structure of arrays.
///
/// Invariants (checked by validate()): every non-empty attribute has size() entries; when the
/// cloud is organized (height > 1) width * height == size() and points are row-major, with NaN
/// positions where the sensor had no return. An unorganized cloud has height == 1 and
/// width == size(), as in PCL. Positions may be NaN in any cloud; algorithms skip such points
/// and document what they do with them.
struct PointCloud {
    std::vector<Eigen::Vector3f> positions;  ///< [m]
    std::vector<Eigen::Vector3f> normals;    ///< unit vectors, or NaN where undefined
    std::vector<Color> colors;
    std::vector<float> intensities;
    std::vector<float> curvatures;  ///< surface variation λ0 / (λ0 + λ1 + λ2)
    std::vector<uint32_t> labels;
    std::vector<ExtraField> extra_fields;

    uint32_t width = 0;   ///< columns when organized, else size()
    uint32_t height = 1;  ///< rows when organized, else 1

    /// Sensor pose in the cloud's frame (PCD VIEWPOINT): T_cloud_sensor.
    Eigen::Vector3f sensor_origin = Eigen::Vector3f::Zero();
    Eigen::Quaternionf sensor_orientation = Eigen::Quaternionf::Identity();

    [[nodiscard]] std::size_t size() const { return positions.size(); }
    [[nodiscard]] bool empty() const { return positions.empty(); }
    [[nodiscard]] bool is_organized() const { return height > 1; }
    [[nodiscard]] bool has_normals() const { return !normals.empty(); }
    [[nodiscard]] bool has_colors() const { return !colors.empty(); }
    [[nodiscard]] bool has_intensities() const { return !intensities.empty(); }
    [[nodiscard]] bool has_curvatures() const { return !curvatures.empty(); }
    [[nodiscard]] bool has_labels() const { return !labels.empty(); }

    /// Point at (row, col) of an organized cloud.
    [[nodiscard]] const Eigen::Vector3f& at(uint32_t row, uint32_t col) const {
        return positions[static_cast<std::size_t>(row) * width + col];
    }

    /// Resizes positions and every present attribute to n points and makes the cloud
    /// unorganized (width = n, height = 1). New positions are NaN.
    void resize(std::size_t n);

    /// Makes the cloud organized with the given image size; throws InvalidArgument unless
    /// width * height == size().
    void set_organized(uint32_t image_width, uint32_t image_height);

    /// Number of points whose position has a NaN or infinite coordinate.
    [[nodiscard]] std::size_t count_invalid() const;

    /// True when every position is finite (PCL's is_dense).
    [[nodiscard]] bool is_dense() const { return count_invalid() == 0; }

    /// The extra field named `name`, or nullptr.
    [[nodiscard]] const ExtraField* find_extra(const std::string& name) const;

    /// Throws InvalidArgument (naming the attribute) when an invariant above is broken.
    void validate() const;
};

/// True when all three coordinates are finite.
[[nodiscard]] inline bool is_finite(const Eigen::Vector3f& p) {
    return std::isfinite(p.x()) && std::isfinite(p.y()) && std::isfinite(p.z());
}

/// The points at `indices` (all attributes, extra fields included), as an unorganized cloud.
[[nodiscard]] PointCloud select(const PointCloud& cloud, const Indices& indices);

/// Indices of the points with finite positions, in order.
[[nodiscard]] Indices finite_indices(const PointCloud& cloud);

/// Axis-aligned bounds of the finite points; min > max (both NaN-free) when there are none.
struct Bounds {
    Eigen::Vector3f min = Eigen::Vector3f::Constant(std::numeric_limits<float>::infinity());
    Eigen::Vector3f max = Eigen::Vector3f::Constant(-std::numeric_limits<float>::infinity());
    [[nodiscard]] bool empty() const { return (min.array() > max.array()).any(); }
};
[[nodiscard]] Bounds compute_bounds(const PointCloud& cloud);

}  // namespace pointkit
