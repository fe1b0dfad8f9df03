// SPDX-License-Identifier: BSD-3-Clause
#pragma once
// Least-squares rigid transform of a small index-aligned point sample (Umeyama's SVD with the
// reflection fix), with a degeneracy test, for the RANSAC loops of the global aligners.

#include <optional>
#include <span>

#include <Eigen/Core>
#include <Eigen/Geometry>
#include <Eigen/SVD>

namespace pointkit::detail {

/// T with T * source[i] ≈ target[i], or nothing when the points do not fix the rotation: the
/// second singular value of the centred cross-covariance is below `degeneracy` times the first
/// (coincident or collinear points, on either side).
inline std::optional<Eigen::Isometry3d> rigid_from_sample(std::span<const Eigen::Vector3d> source,
                                                          std::span<const Eigen::Vector3d> target,
                                                          double degeneracy = 1e-6) {
    const std::size_t n = source.size();
    if (n < 3 || target.size() != n) return std::nullopt;
    Eigen::Vector3d cs = Eigen::Vector3d::Zero();
    Eigen::Vector3d ct = Eigen::Vector3d::Zero();
    for (std::size_t i = 0; i < n; ++i) {
        cs += source[i];
        ct += target[i];
    }
    cs /= static_cast<double>(n);
    ct /= static_cast<double>(n);
    Eigen::Matrix3d H = Eigen::Matrix3d::Zero();  // Σ (t - ct)(s - cs)^T
    for (std::size_t i = 0; i < n; ++i) H += (target[i] - ct) * (source[i] - cs).transpose();
    const Eigen::JacobiSVD<Eigen::Matrix3d> svd(H, Eigen::ComputeFullU | Eigen::ComputeFullV);
    const Eigen::Vector3d sv = svd.singularValues();
    if (!(sv(0) > 0.0) || sv(1) < degeneracy * sv(0)) return std::nullopt;
    Eigen::Matrix3d S = Eigen::Matrix3d::Identity();
    if (svd.matrixU().determinant() * svd.matrixV().determinant() < 0.0) S(2, 2) = -1.0;
    Eigen::Isometry3d T = Eigen::Isometry3d::Identity();
    T.linear() = svd.matrixU() * S * svd.matrixV().transpose();
    T.translation() = ct - T.linear() * cs;
    if (!T.matrix().allFinite()) return std::nullopt;
    return T;
}

}  // namespace pointkit::detail
