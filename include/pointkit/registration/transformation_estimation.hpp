// SPDX-License-Identifier: BSD-3-Clause
#pragma once
/// @file
/// Rigid transformation estimation from correspondences, in closed form:
/// - SVD of the cross-covariance (Umeyama, "Least-squares estimation of transformation parameters
///   between two point patterns", TPAMI 1991), as pcl::registration::TransformationEstimationSVD;
/// - Horn's unit quaternion ("Closed-form solution of absolute orientation using unit
///   quaternions", JOSA A 1987);
/// - point-to-plane linear least squares (Chen, Medioni, IVC 1992; the small-angle linearisation of
///   Low, TR04-004, UNC 2004), as pcl::registration::TransformationEstimationPointToPlaneLLS;
/// each with optional per-correspondence weights (PCL's *Weighted variants).
/// All sums are accumulated in double. Degenerate input never yields a NaN pose: the result says
/// why it is not valid and carries the identity.

#include <cstdint>
#include <span>
#include <string_view>

#include "pointkit/core/types.hpp"

namespace pointkit {

/// Why an estimate is not valid.
enum class EstimationStatus : uint8_t {
    kOk,                     ///< a unique least-squares transform
    kTooFewCorrespondences,  ///< fewer than 3 usable pairs (finite points, weight > 0)
    kDegenerate,             ///< the points do not fix the rotation (all coincident or collinear),
                             ///< or the point-to-plane system is singular (e.g. one plane)
};
[[nodiscard]] std::string_view to_string(EstimationStatus status);

/// A rigid transform estimate.
struct RigidEstimate {
    Isometry3d T_target_source = Isometry3d::Identity();  ///< identity unless status == kOk
    EstimationStatus status = EstimationStatus::kTooFewCorrespondences;
    int used = 0;  ///< pairs used (finite points, positive weight, finite normal where needed)
    [[nodiscard]] bool valid() const { return status == EstimationStatus::kOk; }
};

/// Options shared by the estimators.
struct EstimationOptions {
    /// Per-correspondence weights (>= 0, finite; empty = all 1). Same length as the
    /// correspondences (or as the point spans for the index-aligned overloads).
    std::span<const float> weights = {};
    /// The input is degenerate when the second largest singular value of the cross-covariance
    /// (SVD/Horn) is below this fraction of the largest (about (width / length)^2 of the point
    /// set: coincident or collinear points), or for point-to-plane when the smallest singular
    /// value of the linear system (square root of the normal matrix's eigenvalue) is below this
    /// fraction of the largest (a plane or a cylinder slides).
    double degeneracy_threshold = 1e-6;
};

/// Least-squares R, t minimising sum w_i |R s_i + t - t_i|^2 over the correspondences
/// (query indexes `source`, match indexes `target`) by SVD of the weighted cross-covariance, with
/// the reflection fix of Umeyama (det < 0 flips the smallest singular direction), as
/// pcl::registration::TransformationEstimationSVD (which calls Eigen::umeyama).
/// Pairs with a non-finite point or zero weight are skipped.
/// @throws InvalidArgument when an index is out of range or a weight is negative or not finite.
[[nodiscard]] RigidEstimate estimate_rigid_svd(std::span<const Eigen::Vector3f> source,
                                               std::span<const Eigen::Vector3f> target,
                                               const Correspondences& correspondences,
                                               const EstimationOptions& options = {});
/// Index-aligned overload: pair i is (source[i], target[i]); the spans must have equal sizes.
[[nodiscard]] RigidEstimate estimate_rigid_svd(std::span<const Eigen::Vector3f> source,
                                               std::span<const Eigen::Vector3f> target,
                                               const EstimationOptions& options = {});

/// The same least-squares problem solved with Horn's unit quaternion: the rotation is the
/// eigenvector of the largest eigenvalue of Horn's symmetric 4x4 matrix N built from the
/// cross-covariance (eq. 4.10 of the paper). Agrees with estimate_rigid_svd to rounding on
/// non-degenerate input.
[[nodiscard]] RigidEstimate estimate_rigid_horn(std::span<const Eigen::Vector3f> source,
                                                std::span<const Eigen::Vector3f> target,
                                                const Correspondences& correspondences,
                                                const EstimationOptions& options = {});
[[nodiscard]] RigidEstimate estimate_rigid_horn(std::span<const Eigen::Vector3f> source,
                                                std::span<const Eigen::Vector3f> target,
                                                const EstimationOptions& options = {});

/// Point-to-plane: minimises sum w_i ((R s_i + t - t_i) . n_i)^2, with n_i the target normal,
/// linearised for small rotations (R ~ I + [a]x) and solved as a 6x6 normal system, then R is
/// rebuilt exactly as Rz(gamma) Ry(beta) Rx(alpha) from the solved angles (alpha, beta, gamma),
/// as pcl::registration::TransformationEstimationPointToPlaneLLS. Accurate for small motions
/// (ICP iterates it). Pairs with a non-finite normal are skipped.
[[nodiscard]] RigidEstimate estimate_point_to_plane(std::span<const Eigen::Vector3f> source,
                                                    std::span<const Eigen::Vector3f> target,
                                                    std::span<const Eigen::Vector3f> target_normals,
                                                    const Correspondences& correspondences,
                                                    const EstimationOptions& options = {});

/// Rz(gamma) * Ry(beta) * Rx(alpha) with translation t (PCL's constructTransformationMatrix).
[[nodiscard]] Isometry3d pose_from_euler_xyz(double alpha, double beta, double gamma,
                                             const Eigen::Vector3d& t);

/// Accumulated sums of the SVD/Horn estimators (weighted centroids and cross-covariance about
/// them). Exposed so callers that compute the sums in parallel blocks (ICP) share the solver.
struct CrossCovarianceSums {
    double weight = 0.0;                                      ///< sum of weights
    Eigen::Vector3d source_sum = Eigen::Vector3d::Zero();     ///< sum w s (about origin_source)
    Eigen::Vector3d target_sum = Eigen::Vector3d::Zero();     ///< sum w t (about origin_target)
    Eigen::Matrix3d cross = Eigen::Matrix3d::Zero();          ///< sum w s t^T (about the origins)
    Eigen::Vector3d origin_source = Eigen::Vector3d::Zero();  ///< shift applied before summing
    Eigen::Vector3d origin_target = Eigen::Vector3d::Zero();
    int count = 0;
};
/// Solves the SVD (use_horn = false) or Horn problem from accumulated sums.
[[nodiscard]] RigidEstimate solve_rigid(const CrossCovarianceSums& sums, bool use_horn,
                                        double degeneracy_threshold = 1e-6);

/// Accumulated normal equations of the point-to-plane problem: ata x = atb, x = (alpha, beta,
/// gamma, tx, ty, tz), about a shift of origin `origin` (sums taken on s - origin, t - origin).
struct PointToPlaneSums {
    Eigen::Matrix<double, 6, 6> ata = Eigen::Matrix<double, 6, 6>::Zero();
    Eigen::Matrix<double, 6, 1> atb = Eigen::Matrix<double, 6, 1>::Zero();
    Eigen::Vector3d origin = Eigen::Vector3d::Zero();
    int count = 0;
};
[[nodiscard]] RigidEstimate solve_point_to_plane(const PointToPlaneSums& sums,
                                                 double degeneracy_threshold = 1e-6);

}  // namespace pointkit
