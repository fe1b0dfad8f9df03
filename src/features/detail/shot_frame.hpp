// SPDX-License-Identifier: BSD-3-Clause
#pragma once
/// @file
/// The SHOT local reference frame of one neighbourhood (Tombari, Salti, Di Stefano, ECCV 2010,
/// section 4), computed as pcl::SHOTLocalReferenceFrameEstimation::getLocalRF. Shared by the LRF
/// function and the SHOT descriptors, which reuse the descriptor's neighbourhood for it.

#include <algorithm>
#include <cmath>
#include <cstddef>
#include <numeric>
#include <span>
#include <vector>

#include <Eigen/Core>
#include <Eigen/Eigenvalues>

#include "pointkit/search/kdtree.hpp"

namespace pointkit::detail {

/// Fewer valid neighbours (the centre itself and its duplicates excluded) give no frame.
inline constexpr int kShotLrfMinNeighbors = 5;

/// Scratch space reused across calls on one thread.
struct ShotFrameScratch {
    std::vector<Eigen::Vector3d> offsets;  ///< neighbour - centre, valid neighbours only
    std::vector<float> sq_distances;       ///< their squared distances
    std::vector<int> indices;              ///< their cloud indices (tie-break order)
    std::vector<int> order;
};

/// Counts of neighbours on the positive side of `axis` decide its sign (ECCV 2010, eq. (6)); when
/// the counts tie, the 5 neighbours around the median distance vote (PCL's rule), which needs the
/// neighbours sorted by distance: they are sorted here only in that rare case (by squared
/// distance, then index, as the k-d tree's sorted search).
inline bool shot_axis_is_flipped(const Eigen::Vector3d& axis, ShotFrameScratch& s) {
    const int n = static_cast<int>(s.offsets.size());
    int positive = 0;
    for (const auto& v : s.offsets) positive += v.dot(axis) >= 0.0 ? 1 : 0;
    const int balance = 2 * positive - n;
    if (balance != 0) return balance < 0;
    s.order.resize(static_cast<std::size_t>(n));
    std::iota(s.order.begin(), s.order.end(), 0);
    std::sort(s.order.begin(), s.order.end(), [&](int a, int b) {
        const auto ua = static_cast<std::size_t>(a);
        const auto ub = static_cast<std::size_t>(b);
        if (s.sq_distances[ua] != s.sq_distances[ub])
            return s.sq_distances[ua] < s.sq_distances[ub];
        return s.indices[ua] < s.indices[ub];
    });
    constexpr int kVoters = 5;
    const int median = n / 2;
    int votes = 0;
    for (int i = -kVoters / 2; i <= kVoters / 2; ++i)
        votes +=
            s.offsets[static_cast<std::size_t>(s.order[static_cast<std::size_t>(median - i)])].dot(
                axis) > 0.0
                ? 1
                : 0;
    return votes < kVoters / 2 + 1;
}

/// Rows of `axes` are the x, y, z axes; returns false (axes NaN) when fewer than
/// kShotLrfMinNeighbors neighbours differ from the centre or the eigen solution is not finite.
/// The neighbourhood is `indices` (any order) with squared distances `sq_distances`.
inline bool shot_frame(const Eigen::Vector3f& centre, std::span<const Eigen::Vector3f> positions,
                       std::span<const int> indices, std::span<const float> sq_distances,
                       double radius, Eigen::Matrix3f& axes, ShotFrameScratch& s) {
    s.offsets.clear();
    s.sq_distances.clear();
    s.indices.clear();
    // Weighted covariance M = sum_i (R - d_i) (p_i - p)(p_i - p)^T / sum_i (R - d_i)   (eq. (5))
    Eigen::Matrix3d cov = Eigen::Matrix3d::Zero();
    double weight_sum = 0.0;
    for (std::size_t k = 0; k < indices.size(); ++k) {
        const Eigen::Vector3f& q = positions[static_cast<std::size_t>(indices[k])];
        if (q == centre) continue;  // PCL skips the centre and exact duplicates of it
        const Eigen::Vector3d v = (q - centre).cast<double>();
        const double w = radius - std::sqrt(static_cast<double>(sq_distances[k]));
        cov += w * (v * v.transpose());
        weight_sum += w;
        s.offsets.push_back(v);
        s.sq_distances.push_back(sq_distances[k]);
        s.indices.push_back(indices[k]);
    }
    if (static_cast<int>(s.offsets.size()) < kShotLrfMinNeighbors) {
        axes.setConstant(std::numeric_limits<float>::quiet_NaN());
        return false;
    }
    cov /= weight_sum;
    const Eigen::SelfAdjointEigenSolver<Eigen::Matrix3d> solver(cov);
    const Eigen::Vector3d& values = solver.eigenvalues();
    if (!std::isfinite(values[0]) || !std::isfinite(values[1]) || !std::isfinite(values[2])) {
        axes.setConstant(std::numeric_limits<float>::quiet_NaN());
        return false;
    }
    // x: largest eigenvalue's vector, z: smallest's, each oriented towards the majority of the
    // neighbours; y = z x x.
    Eigen::Vector3d x = solver.eigenvectors().col(2);
    Eigen::Vector3d z = solver.eigenvectors().col(0);
    if (shot_axis_is_flipped(x, s)) x = -x;
    if (shot_axis_is_flipped(z, s)) z = -z;
    const Eigen::Vector3f xf = x.cast<float>();
    const Eigen::Vector3f zf = z.cast<float>();
    axes.row(0) = xf.transpose();
    axes.row(2) = zf.transpose();
    axes.row(1) = zf.cross(xf).transpose();
    return true;
}

/// Per-thread buffers of shot_support: the descriptor's neighbourhood and, when the frame has its
/// own radius, the frame's.
struct ShotSupportScratch {
    ShotFrameScratch frame;
    Indices indices;                  ///< the descriptor's neighbours (unsorted)
    std::vector<float> sq_distances;  ///< their squared distances
    Indices lrf_indices;              ///< the frame's neighbours when lrf_radius != radius
    std::vector<float> lrf_sq_distances;
};

/// The support of a SHOT-framed descriptor (SHOT, USC) at `centre`: its neighbours within
/// `radius` (into s.indices / s.sq_distances) and its frame `axes` (rows x, y, z), which is
/// `given` when not null, else the SHOT frame of the same neighbourhood when lrf_radius ==
/// radius, else of a second search within lrf_radius. Writes the frame row-major into `frame_out`
/// (9 values) when it is finite and returns false, leaving `frame_out` untouched, when it is not.
inline bool shot_support(const KdTree& tree, std::span<const Eigen::Vector3f> positions,
                         const Eigen::Vector3f& centre, float radius, float lrf_radius,
                         const Eigen::Matrix3f* given, Eigen::Matrix3f& axes,
                         std::span<float> frame_out, ShotSupportScratch& s) {
    tree.radius(centre, radius, s.indices, s.sq_distances, {.sorted = false});
    if (given != nullptr) {
        axes = *given;
    } else if (lrf_radius == radius) {
        shot_frame(centre, positions, s.indices, s.sq_distances, static_cast<double>(lrf_radius),
                   axes, s.frame);
    } else {
        tree.radius(centre, lrf_radius, s.lrf_indices, s.lrf_sq_distances, {.sorted = false});
        shot_frame(centre, positions, s.lrf_indices, s.lrf_sq_distances,
                   static_cast<double>(lrf_radius), axes, s.frame);
    }
    if (!std::isfinite(axes(0, 0)) || !std::isfinite(axes(1, 0)) || !std::isfinite(axes(2, 0)))
        return false;
    for (int a = 0; a < 3; ++a)
        for (int c = 0; c < 3; ++c) frame_out[static_cast<std::size_t>(a * 3 + c)] = axes(a, c);
    return true;
}

}  // namespace pointkit::detail
