// SPDX-License-Identifier: BSD-3-Clause
#pragma once
/// @file
/// The Darboux-frame pair feature of two oriented points (R. B. Rusu, N. Blodow, Z. C. Marton,
/// M. Beetz, "Aligning Point Cloud Views using Persistent Feature Histograms", IROS 2008,
/// section IV). Matches pcl::computePairFeatures.

#include <optional>

#include <Eigen/Core>

namespace pointkit {

/// The four pair features of (p1, n1) and (p2, n2).
struct PairFeatures {
    float f1 = 0.0f;  ///< angle of n2 in the (u, w) plane, atan2(w.n2, u.n2), in [-pi, pi]
    float f2 = 0.0f;  ///< v.n2, in [-1, 1]
    float f3 = 0.0f;  ///< u.(p2 - p1) / |p2 - p1|, in [-1, 1]
    float f4 = 0.0f;  ///< |p2 - p1| [m]
};

/// Pair feature of two oriented points, exactly as pcl::computePairFeatures: the source point
/// (u = its normal) is the one whose normal makes the smaller angle with the line through both
/// points; v = (p2 - p1) x u normalised, w = u x v.
/// Returns std::nullopt when the points coincide or the line is parallel to u (PCL returns false
/// and sets all four features to 0). Non-finite inputs give non-finite features, as PCL.
[[nodiscard]] std::optional<PairFeatures> compute_pair_features(const Eigen::Vector3f& p1,
                                                                const Eigen::Vector3f& n1,
                                                                const Eigen::Vector3f& p2,
                                                                const Eigen::Vector3f& n2);

}  // namespace pointkit
