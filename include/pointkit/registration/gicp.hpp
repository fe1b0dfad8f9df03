// SPDX-License-Identifier: BSD-3-Clause
#pragma once
/// @file
/// Generalized ICP, plane-to-plane (A. Segal, D. Haehnel, S. Thrun, "Generalized-ICP", RSS 2009),
/// the metric of pcl::GeneralizedIterativeClosestPoint and Open3D's
/// RegistrationGeneralizedICP: every point carries the covariance of its k nearest neighbours
/// with its eigenvalues replaced by (1, 1, epsilon), so a pair (s, t) costs
/// r^T (C_t + R C_s R^T)^-1 r with r = R s + t0 - t. The pose is refined by Gauss-Newton steps
/// on SE(3) (as Open3D; PCL minimises the same cost with BFGS), with ICP's termination criteria.

#include <vector>

#include <Eigen/Core>

#include "pointkit/core/point_cloud.hpp"
#include "pointkit/core/progress.hpp"
#include "pointkit/registration/icp.hpp"
#include "pointkit/search/kdtree.hpp"

namespace pointkit {

/// Generalized-ICP parameters (PCL's defaults where it has them).
struct GicpParams {
    /// Pairs farther apart than this are ignored [m].
    float max_correspondence_distance = 0.05f;
    /// Neighbours of each point's covariance (PCL's setCorrespondenceRandomness, default 20).
    int covariance_neighbours = 20;
    /// The smallest eigenvalue of the regularised covariances, relative to the others (PCL's
    /// gicp_epsilon 0.001): 0.001 makes each point a small disc along its surface.
    double epsilon = 1e-3;
    /// Same meaning as ICP's; max_iterations 50, increments below 1e-6 m / 1e-6 rad, relative
    /// MSE 1e-6.
    IcpCriteria criteria = {};
    int threads = 0;                             ///< 0 = default; results never depend on it
    const ProgressCallback* progress = nullptr;  ///< per iteration; may cancel (throws Cancelled)
    bool record_history = true;
};

/// Regularised covariances of every point of `cloud` from its k nearest neighbours among the
/// cloud's points (knn_graph: the rows KdTree::knn gives): U diag(1, 1, epsilon) U^T with U the
/// eigenvectors of the neighbourhood covariance, largest eigenvalue first. Non-finite points, and
/// points with fewer than 3 neighbours, get a NaN matrix (they take no part).
/// @throws InvalidArgument when k < 3 or epsilon is not in (0, 1].
[[nodiscard]] std::vector<Eigen::Matrix3d> gicp_covariances(const PointCloud& cloud, int k = 20,
                                                            double epsilon = 1e-3, int threads = 0);

/// As above; `tree` (over `cloud`) is only checked: the neighbourhoods are searched from each
/// point's own leaf, which needs no tree built over the cloud beforehand. Kept for callers that
/// have one.
/// @throws InvalidArgument as above, or when the tree is not over cloud.
[[nodiscard]] std::vector<Eigen::Matrix3d> gicp_covariances(const PointCloud& cloud,
                                                            const KdTree& tree, int k = 20,
                                                            double epsilon = 1e-3, int threads = 0);

/// Aligns `source` to `target` from T_init (T_target_source) with the plane-to-plane metric.
/// `target_tree` is over `target`; both clouds' covariances are computed here. The result has ICP's
/// fields: stop reason, iterations, per-iteration history (MSE of the Euclidean correspondence
/// distances), fitness and inlier RMSE at the final pose. Identical for any thread count: sums are
/// added in fixed blocks, in order.
/// @throws InvalidArgument on a bad parameter (named), a tree that does not match the target or
///         a non-finite T_init.
[[nodiscard]] IcpResult gicp(const PointCloud& source, const PointCloud& target,
                             const KdTree& target_tree, const GicpParams& params = {},
                             const Isometry3d& T_init = Isometry3d::Identity());

/// As above with precomputed covariances (e.g. a target registered against many sources).
[[nodiscard]] IcpResult gicp(const PointCloud& source, const PointCloud& target,
                             const KdTree& target_tree,
                             const std::vector<Eigen::Matrix3d>& source_covariances,
                             const std::vector<Eigen::Matrix3d>& target_covariances,
                             const GicpParams& params = {},
                             const Isometry3d& T_init = Isometry3d::Identity());

}  // namespace pointkit
