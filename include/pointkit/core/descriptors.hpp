// SPDX-License-Identifier: BSD-3-Clause
#pragma once
/// @file
/// Descriptors: an n x d row-major float matrix plus the descriptor's name.

#include <cmath>
#include <span>
#include <string>
#include <vector>

#include <Eigen/Core>

namespace pointkit {

/// Row i describes key point i. Invalid rows (too few neighbours, degenerate frame) are all NaN,
/// as in PCL. `name` says which descriptor it is (`fpfh`, `shot`, `shot_color`, `3dsc`, ...); the
/// PCD writer maps it to PCL's layout (see pointkit::descriptor_layouts() in
/// io/point_cloud_io.hpp).
struct Descriptors {
    /// Values per local reference frame: x axis, y axis, z axis (as PCL's `rf[9]`).
    static constexpr int kFrameValues = 9;

    std::string name;
    int dim = 0;
    std::vector<float> data;  ///< rows() * dim values, row-major
    /// Optional local reference frame of each row: empty, or rows() * kFrameValues values (row i's
    /// x, y and z axes, each a unit vector in the cloud's frame; NaN when the frame is undefined).
    std::vector<float> frames;

    Descriptors() = default;
    Descriptors(std::string descriptor_name, int dimension, std::size_t rows)
        : name(std::move(descriptor_name)),
          dim(dimension),
          data(rows * static_cast<std::size_t>(dimension), 0.0f) {}

    [[nodiscard]] std::size_t rows() const {
        return dim > 0 ? data.size() / static_cast<std::size_t>(dim) : 0;
    }
    [[nodiscard]] std::span<float> row(std::size_t i) {
        return {data.data() + i * static_cast<std::size_t>(dim), static_cast<std::size_t>(dim)};
    }
    [[nodiscard]] std::span<const float> row(std::size_t i) const {
        return {data.data() + i * static_cast<std::size_t>(dim), static_cast<std::size_t>(dim)};
    }
    /// The matrix as an Eigen view (rows() x dim, row-major), no copy.
    [[nodiscard]] Eigen::Map<
        const Eigen::Matrix<float, Eigen::Dynamic, Eigen::Dynamic, Eigen::RowMajor>>
    matrix() const {
        return {data.data(), static_cast<Eigen::Index>(rows()), dim};
    }
    /// True when frames holds one frame per row.
    [[nodiscard]] bool has_frames() const {
        return !frames.empty() && frames.size() == rows() * static_cast<std::size_t>(kFrameValues);
    }
    /// Frame of row i (only when has_frames()).
    [[nodiscard]] std::span<float> frame(std::size_t i) {
        return {frames.data() + i * kFrameValues, static_cast<std::size_t>(kFrameValues)};
    }
    [[nodiscard]] std::span<const float> frame(std::size_t i) const {
        return {frames.data() + i * kFrameValues, static_cast<std::size_t>(kFrameValues)};
    }
    /// True when row i holds numbers (not the NaN marker of an invalid row).
    [[nodiscard]] bool is_valid(std::size_t i) const {
        return dim > 0 && std::isfinite(data[i * static_cast<std::size_t>(dim)]);
    }
    /// Marks row i invalid (all NaN).
    void set_invalid(std::size_t i);
    /// Number of invalid rows.
    [[nodiscard]] std::size_t count_invalid() const;
};

}  // namespace pointkit
