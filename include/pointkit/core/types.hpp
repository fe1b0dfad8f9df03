// SPDX-License-Identifier: BSD-3-Clause
#pragma once
/// @file
/// Small shared value types.

#include <cstdint>
#include <vector>

#include <Eigen/Core>
#include <Eigen/Geometry>

namespace pointkit {

/// Point indices into a cloud (int, as PCL's pcl::Indices, so index arrays convert by copy).
using Indices = std::vector<int>;

/// An 8-bit colour with alpha (PCL packs the same four bytes into its `rgb`/`rgba` field).
struct Color {
    uint8_t r = 0;
    uint8_t g = 0;
    uint8_t b = 0;
    uint8_t a = 255;
    friend bool operator==(const Color&, const Color&) = default;
};

/// A match between a query element and a matched element, with their distance (as PCL's
/// pcl::Correspondence: index_query, index_match, distance).
struct Correspondence {
    int query = -1;
    int match = -1;
    float distance = 0.0f;
};
using Correspondences = std::vector<Correspondence>;

/// Rigid transform. Names say the frames: T_target_source maps source coordinates into target.
using Isometry3f = Eigen::Isometry3f;
using Isometry3d = Eigen::Isometry3d;

}  // namespace pointkit
