// SPDX-License-Identifier: BSD-3-Clause
#pragma once
/// @file
/// Shared pieces of the pair-feature histograms (PFH, FPFH): input checks and PCL's binning.

#include <cmath>
#include <cstddef>
#include <numbers>
#include <span>
#include <string>

#include "pointkit/core/error.hpp"
#include "pointkit/core/point_cloud.hpp"
#include "pointkit/search/kdtree.hpp"

namespace pointkit::detail {

/// Throws InvalidArgument unless radius > 0 and finite, the cloud has normals, the tree is
/// over the cloud and every query index is in range.
inline void validate_descriptor_input(const char* function, const PointCloud& cloud,
                                      const KdTree& tree, float radius,
                                      std::span<const int> queries) {
    const std::string name(function);
    if (!(radius > 0.0f && std::isfinite(radius))) {
        throw InvalidArgument(name + ": radius must be finite and > 0, got " +
                              std::to_string(radius));
    }
    if (!cloud.has_normals()) throw InvalidArgument(name + ": the cloud has no normals");
    if (tree.source_size() != cloud.size()) {
        throw InvalidArgument(name + ": the k-d tree is over " +
                              std::to_string(tree.source_size()) + " points, the cloud has " +
                              std::to_string(cloud.size()));
    }
    for (const int q : queries) {
        if (q < 0 || static_cast<std::size_t>(q) >= cloud.size()) {
            throw InvalidArgument(name + ": query index " + std::to_string(q) +
                                  " out of range for " + std::to_string(cloud.size()) + " points");
        }
    }
}

/// True when point i has a finite position and a finite normal.
inline bool is_oriented(const PointCloud& cloud, std::size_t i) {
    return is_finite(cloud.positions[i]) && is_finite(cloud.normals[i]);
}

/// PCL's float constant 1 / (2 pi) (d_pi_), kept in float so bin edges match PCL's.
constexpr float kInvTwoPi = 1.0f / (2.0f * static_cast<float>(std::numbers::pi));

inline int clamp_bin(double x, int bins) {
    const int b = static_cast<int>(std::floor(x));
    return b < 0 ? 0 : (b >= bins ? bins - 1 : b);
}

/// Bin of an angle in [-pi, pi] (f1), computed in double exactly as PCL.
inline int angle_bin(float f, int bins) {
    return clamp_bin(
        bins * ((static_cast<double>(f) + std::numbers::pi) * static_cast<double>(kInvTwoPi)),
        bins);
}

/// Bin of a cosine in [-1, 1] (f2, f3), computed in double exactly as PCL.
inline int cosine_bin(float f, int bins) {
    return clamp_bin(bins * ((static_cast<double>(f) + 1.0) * 0.5), bins);
}

}  // namespace pointkit::detail
