// SPDX-License-Identifier: BSD-3-Clause
#pragma once
/// @file
/// The result of the response-based key-point detectors (ISS 3D, Harris 3D).

#include <cstddef>
#include <vector>

#include "pointkit/core/point_cloud.hpp"

namespace pointkit {

/// Key points of a cloud: indices into it, ascending, with one position and one response each.
struct KeypointResult {
    Indices indices;  ///< ascending indices of the key points in the input cloud
    /// Key-point positions [m], one per index: the cloud's point, or the refined corner for
    /// Harris 3D with `refine` (which is then in general not a point of the cloud).
    std::vector<Eigen::Vector3f> positions;
    /// The detector's response at each key point (ISS: the smallest scatter eigenvalue [m^2];
    /// Harris 3D: the response of the chosen method).
    std::vector<float> responses;
    std::size_t candidates = 0;  ///< points that passed the thresholds before non-max suppression
};

}  // namespace pointkit
