// SPDX-License-Identifier: BSD-3-Clause
#pragma once
// A compact point-to-plane ICP for the multi-view pipeline (pairwise refinement and loop-closure
// edges): nearest neighbour within a maximum distance, Gauss-Newton on the point-to-plane
// residual with the exact rotation update, stops on a small transformation change.

#include <cmath>
#include <vector>

#include <Eigen/Cholesky>
#include <Eigen/Core>
#include <Eigen/Geometry>

#include "pointkit/core/parallel.hpp"
#include "pointkit/core/point_cloud.hpp"
#include "pointkit/search/kdtree.hpp"
#include "registration/detail/se3.hpp"

namespace pointkit::detail {

struct IcpOutcome {
    Eigen::Isometry3d T_target_source = Eigen::Isometry3d::Identity();
    double fitness = 0.0;  ///< fraction of finite source points with a match within max distance
    double rmse = 0.0;     ///< point-to-point RMSE of those matches [m]
    int iterations = 0;
    bool valid = false;               ///< the normal system was solvable every iteration
    std::vector<int> matched_source;  ///< source indices with a match at the final pose
};

/// Matches at pose T: per source point the nearest target index within max_distance, or -1.
inline void icp_match(std::span<const Eigen::Vector3f> source, const KdTree& tree,
                      const Eigen::Isometry3d& T, float max_distance, std::vector<int>& match,
                      std::vector<float>& sq_dist, int threads) {
    const Eigen::Matrix3f R = T.linear().cast<float>();
    const Eigen::Vector3f t = T.translation().cast<float>();
    const float max_sq = max_distance * max_distance;
    match.assign(source.size(), -1);
    sq_dist.assign(source.size(), 0.0f);
    parallel_for(0, static_cast<int64_t>(source.size()),
                 [&](int64_t i) {
                     const Eigen::Vector3f& p = source[static_cast<std::size_t>(i)];
                     if (!is_finite(p)) return;
                     thread_local Indices idx;
                     thread_local std::vector<float> d2;
                     if (tree.knn(R * p + t, 1, idx, d2) == 1 && d2[0] < max_sq) {
                         match[static_cast<std::size_t>(i)] = idx[0];
                         sq_dist[static_cast<std::size_t>(i)] = d2[0];
                     }
                 },
                 {.threads = threads, .grain = 512});
}

/// Point-to-plane ICP of `source` onto `target` (which must have normals; `tree` over it).
inline IcpOutcome point_to_plane_icp(std::span<const Eigen::Vector3f> source,
                                     const PointCloud& target, const KdTree& tree,
                                     const Eigen::Isometry3d& guess, float max_distance,
                                     int max_iterations, int threads,
                                     double transformation_epsilon = 1e-6) {
    IcpOutcome out;
    out.T_target_source = guess;
    std::vector<int> match;
    std::vector<float> sq;
    std::size_t finite = 0;
    for (const auto& p : source) finite += is_finite(p) ? 1 : 0;
    constexpr int kBlock = 1024;  // fixed blocks: sums independent of the thread count
    const auto n = static_cast<int64_t>(source.size());
    const int64_t blocks = (n + kBlock - 1) / kBlock;
    using Mat6 = Eigen::Matrix<double, 6, 6>;
    using Vec6 = Eigen::Matrix<double, 6, 1>;
    std::vector<Mat6> block_A(static_cast<std::size_t>(blocks));
    std::vector<Vec6> block_b(static_cast<std::size_t>(blocks));
    out.valid = true;
    for (int it = 0; it < max_iterations; ++it) {
        ++out.iterations;
        icp_match(source, tree, out.T_target_source, max_distance, match, sq, threads);
        const Eigen::Matrix3d R = out.T_target_source.linear();
        const Eigen::Vector3d t = out.T_target_source.translation();
        // Linearise about the current pose with a left perturbation: q = Exp(δ) (R p + t).
        parallel_for(0, blocks,
                     [&](int64_t blk) {
                         Mat6 A = Mat6::Zero();
                         Vec6 b = Vec6::Zero();
                         const int64_t end = std::min(n, (blk + 1) * kBlock);
                         for (int64_t i = blk * kBlock; i < end; ++i) {
                             const int m = match[static_cast<std::size_t>(i)];
                             if (m < 0) continue;
                             const Eigen::Vector3d nrm =
                                 target.normals[static_cast<std::size_t>(m)].cast<double>();
                             if (!nrm.allFinite()) continue;
                             const Eigen::Vector3d q =
                                 R * source[static_cast<std::size_t>(i)].cast<double>() + t;
                             const Eigen::Vector3d y =
                                 target.positions[static_cast<std::size_t>(m)].cast<double>();
                             Vec6 J;
                             J.head<3>() = q.cross(nrm);  // d/dω of nᵀ(ω × q)
                             J.tail<3>() = nrm;
                             const double r = nrm.dot(q - y);
                             A += J * J.transpose();
                             b += J * r;
                         }
                         block_A[static_cast<std::size_t>(blk)] = A;
                         block_b[static_cast<std::size_t>(blk)] = b;
                     },
                     {.threads = threads, .grain = 1});
        Mat6 A = Mat6::Zero();
        Vec6 b = Vec6::Zero();
        for (int64_t blk = 0; blk < blocks; ++blk) {
            A += block_A[static_cast<std::size_t>(blk)];
            b += block_b[static_cast<std::size_t>(blk)];
        }
        const Eigen::LDLT<Mat6> ldlt(A);
        if (ldlt.info() != Eigen::Success || !(A.trace() > 0.0)) {
            out.valid = false;
            break;
        }
        const Vec6 delta = -ldlt.solve(b);
        if (!delta.allFinite()) {
            out.valid = false;
            break;
        }
        out.T_target_source = se3_exp(delta) * out.T_target_source;
        orthonormalize(out.T_target_source);
        if (delta.head<3>().norm() < transformation_epsilon &&
            delta.tail<3>().norm() < transformation_epsilon)
            break;
    }
    icp_match(source, tree, out.T_target_source, max_distance, match, sq, threads);
    double sum = 0.0;
    for (std::size_t i = 0; i < match.size(); ++i) {
        if (match[i] < 0) continue;
        out.matched_source.push_back(static_cast<int>(i));
        sum += sq[i];
    }
    const auto matched = out.matched_source.size();
    out.fitness = finite > 0 ? static_cast<double>(matched) / static_cast<double>(finite) : 0.0;
    out.rmse = matched > 0 ? std::sqrt(sum / static_cast<double>(matched)) : 0.0;
    return out;
}

}  // namespace pointkit::detail
