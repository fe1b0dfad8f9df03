// SPDX-License-Identifier: BSD-3-Clause
#pragma once
// SE(3) Lie-group helpers for the pose graph (double precision). Tangent vectors are ordered
// (rotation ω, translation v), as Open3D's pose-graph information matrices: ξ = (ω, v).

#include <cmath>

#include <Eigen/Core>
#include <Eigen/Geometry>

namespace pointkit::detail {

using Vector6d = Eigen::Matrix<double, 6, 1>;
using Matrix6d = Eigen::Matrix<double, 6, 6>;

/// The skew-symmetric matrix w^ with w^ x = w × x.
inline Eigen::Matrix3d hat(const Eigen::Vector3d& w) {
    Eigen::Matrix3d m;
    m << 0.0, -w.z(), w.y(), w.z(), 0.0, -w.x(), -w.y(), w.x(), 0.0;
    return m;
}

/// Rotation vector (axis * angle, angle in [0, pi]) of a rotation matrix.
inline Eigen::Vector3d so3_log(const Eigen::Matrix3d& R) {
    // Eigen goes through a quaternion, which stays accurate near 0 and near pi.
    const Eigen::AngleAxisd aa(Eigen::Quaterniond(R).normalized());
    return aa.angle() * aa.axis();
}

/// Rodrigues: exp(w^).
inline Eigen::Matrix3d so3_exp(const Eigen::Vector3d& w) {
    const double theta = w.norm();
    if (theta < 1e-12) return Eigen::Matrix3d::Identity() + hat(w);
    return Eigen::AngleAxisd(theta, w / theta).toRotationMatrix();
}

/// The left Jacobian V(w) of SO(3), which maps v to the translation of exp((w, v)).
inline Eigen::Matrix3d so3_left_jacobian(const Eigen::Vector3d& w) {
    const double theta2 = w.squaredNorm();
    const Eigen::Matrix3d W = hat(w);
    if (theta2 < 1e-10) return Eigen::Matrix3d::Identity() + 0.5 * W + (1.0 / 6.0) * W * W;
    const double theta = std::sqrt(theta2);
    const double a = (1.0 - std::cos(theta)) / theta2;
    const double b = (theta - std::sin(theta)) / (theta2 * theta);
    return Eigen::Matrix3d::Identity() + a * W + b * W * W;
}

/// Inverse of so3_left_jacobian.
inline Eigen::Matrix3d so3_left_jacobian_inverse(const Eigen::Vector3d& w) {
    const double theta2 = w.squaredNorm();
    const Eigen::Matrix3d W = hat(w);
    if (theta2 < 1e-10) return Eigen::Matrix3d::Identity() - 0.5 * W + (1.0 / 12.0) * W * W;
    const double theta = std::sqrt(theta2);
    const double c = (1.0 - theta * std::sin(theta) / (2.0 * (1.0 - std::cos(theta)))) / theta2;
    return Eigen::Matrix3d::Identity() - 0.5 * W + c * W * W;
}

/// Exp: tangent (ω, v) to a rigid transform.
inline Eigen::Isometry3d se3_exp(const Vector6d& xi) {
    const Eigen::Vector3d w = xi.head<3>();
    Eigen::Isometry3d T = Eigen::Isometry3d::Identity();
    T.linear() = so3_exp(w);
    T.translation() = so3_left_jacobian(w) * xi.tail<3>();
    return T;
}

/// Log: rigid transform to tangent (ω, v).
inline Vector6d se3_log(const Eigen::Isometry3d& T) {
    Vector6d xi;
    const Eigen::Vector3d w = so3_log(T.linear());
    xi.head<3>() = w;
    xi.tail<3>() = so3_left_jacobian_inverse(w) * T.translation();
    return xi;
}

/// Adjoint of T for (ω, v) ordering: T exp(ξ) T^-1 = exp(Ad(T) ξ).
inline Matrix6d se3_adjoint(const Eigen::Isometry3d& T) {
    Matrix6d A = Matrix6d::Zero();
    const Eigen::Matrix3d R = T.linear();
    A.topLeftCorner<3, 3>() = R;
    A.bottomRightCorner<3, 3>() = R;
    A.bottomLeftCorner<3, 3>() = hat(T.translation()) * R;
    return A;
}

/// First-order inverse right Jacobian of SE(3): J_r^-1(ξ) ≈ I + ad(ξ) / 2, with
/// ad((ω, v)) = [[ω^, 0], [v^, ω^]]. Exact at ξ = 0, which is where Gauss-Newton ends.
inline Matrix6d se3_right_jacobian_inverse_approx(const Vector6d& xi) {
    Matrix6d ad = Matrix6d::Zero();
    const Eigen::Matrix3d W = hat(xi.head<3>());
    ad.topLeftCorner<3, 3>() = W;
    ad.bottomRightCorner<3, 3>() = W;
    ad.bottomLeftCorner<3, 3>() = hat(xi.tail<3>());
    return Matrix6d::Identity() + 0.5 * ad;
}

/// Makes the rotation block of T exactly orthonormal (after many compositions).
inline void orthonormalize(Eigen::Isometry3d& T) {
    T.linear() = Eigen::Quaterniond(T.linear()).normalized().toRotationMatrix();
}

}  // namespace pointkit::detail
