// SPDX-License-Identifier: BSD-3-Clause
#pragma once
/// @file
/// Shared pieces of the pair-feature histograms (PFH, FPFH): input checks and PCL's binning.

#include <cmath>
#include <cstddef>
#include <numbers>
#include <span>
#include <string>

#include "fast_math.hpp"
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

/// |f3| values further apart than this decide PCL's source-point test
/// acos(|a1|) > acos(|a2|) without evaluating acos: |d acos / dx| >= 1 on [0, 1], so the acos
/// values differ by at least as much, far above acosf's error (about 1e-7 near pi / 2).
constexpr float kAcosMargin = 1e-5f;

/// Distance in bin units from a bin edge below which the polynomial atan2's bin is not trusted:
/// the polynomial (2e-8) and atan2f (about 1 ulp of pi, 2.4e-7) differ by at most 3e-7 rad, i.e.
/// at most 5e-7 bin units for up to 11 bins per 2 pi; this leaves a factor of 20 (more for
/// fewer bins).
constexpr double kAtanEdgeMargin = 1e-5;

/// angle_bin(atan2f(y, x), bins) without calling atan2f unless the angle lies within
/// kAtanEdgeMargin of a bin edge (or on an axis, where signed zeros matter): the same bin, bit
/// for bit, in about a third of the time.
inline int angle_bin_of_atan2(float y, float x, int bins) {
    if (!(x != 0.0f && y != 0.0f && std::isfinite(x) && std::isfinite(y)))
        return angle_bin(std::atan2(y, x), bins);
    const double a = fast_atan2(static_cast<double>(y), static_cast<double>(x));
    const double t = bins * ((a + std::numbers::pi) * static_cast<double>(kInvTwoPi));
    // t >= 0 here (a >= -pi), so truncation is floor.
    const int b = static_cast<int>(t);
    const double frac = t - static_cast<double>(b);
    if (frac < kAtanEdgeMargin || frac > 1.0 - kAtanEdgeMargin || b >= bins)
        return angle_bin(std::atan2(y, x), bins);
    return b;
}

/// Bins of f1, f2, f3 (each in [0, bins)) of the pair feature of (p1, n1) and (p2, n2): bit for
/// bit compute_pair_features() followed by PCL's binning, with the two acos of the source-point
/// test skipped when their order is decided without them. False when the feature is undefined.
/// Shared by PFH (all pairs) and FPFH (SPFH), the hot loops of both.
inline bool pair_bins(const Eigen::Vector3f& p1, const Eigen::Vector3f& n1,
                      const Eigen::Vector3f& p2, const Eigen::Vector3f& n2, int bins_per_angle,
                      int bins[3]) {
    Eigen::Vector3f dp2p1 = p2 - p1;
    const float f4 = std::sqrt(dot4(dp2p1, dp2p1));
    if (f4 == 0.0f) return false;
    Eigen::Vector3f u = n1;
    Eigen::Vector3f n2_copy = n2;
    const float angle1 = dot4(u, dp2p1) / f4;
    const float angle2 = dot4(n2_copy, dp2p1) / f4;
    const float a1 = std::fabs(angle1);
    const float a2 = std::fabs(angle2);
    bool swap = false;
    if (a2 - a1 > kAcosMargin) {
        swap = true;  // acos(a1) > acos(a2) for certain
    } else if (a1 - a2 <= kAcosMargin) {
        swap = std::acos(a1) > std::acos(a2);
    }
    float f3 = angle1;
    if (swap) {
        u = n2;
        n2_copy = n1;
        dp2p1 = -dp2p1;
        f3 = -angle2;
    }
    Eigen::Vector3f v = cross3(dp2p1, u);
    const float v_norm = std::sqrt(dot4(v, v));
    if (v_norm == 0.0f) return false;
    v /= v_norm;
    const Eigen::Vector3f w = cross3(u, v);
    const float f2 = dot4(v, n2_copy);
    bins[0] = angle_bin_of_atan2(dot4(w, n2_copy), dot4(u, n2_copy), bins_per_angle);
    bins[1] = cosine_bin(f2, bins_per_angle);
    bins[2] = cosine_bin(f3, bins_per_angle);
    return true;
}

}  // namespace pointkit::detail
