// SPDX-License-Identifier: BSD-3-Clause
#pragma once
// Closed-form smallest eigenpair of a symmetric positive semi-definite 3x3 matrix (double).

#include <algorithm>
#include <cmath>
#include <numbers>

#include <Eigen/Core>
#include <Eigen/Geometry>

namespace pointkit::detail {

/// Smallest eigenvalue and a unit eigenvector of it. `defined` is false when the eigenvector is
/// not determined by the matrix (rank <= 1 after removing the smallest eigenvalue: all points on
/// a line or identical); `vector` is then NaN, as PCL's eigen33 gives in that case.
struct SmallestEigen {
    Eigen::Vector3d vector;
    double value = 0.0;
    bool defined = false;
};

/// Eigenvalues by the trigonometric solution of the characteristic cubic (Smith, CACM 1961),
/// on the matrix scaled to unit max entry so the cubic is well scaled; the eigenvector is the
/// longest cross product of two rows of (A - lambda0 I), which spans its null space (the same
/// construction as PCL's eigen33, here in double).
inline SmallestEigen smallest_eigen(const Eigen::Matrix3d& a) {
    SmallestEigen out;
    double scale = a.cwiseAbs().maxCoeff();
    if (!(scale > 0.0) || !std::isfinite(scale)) {
        out.vector.setConstant(std::numeric_limits<double>::quiet_NaN());
        out.value = std::isfinite(scale) ? 0.0 : std::numeric_limits<double>::quiet_NaN();
        return out;
    }
    const Eigen::Matrix3d m = a / scale;
    const double mean = m.trace() / 3.0;
    Eigen::Matrix3d b = m;
    b.diagonal().array() -= mean;
    const double off = m(0, 1) * m(0, 1) + m(0, 2) * m(0, 2) + m(1, 2) * m(1, 2);
    const double p2 = b(0, 0) * b(0, 0) + b(1, 1) * b(1, 1) + b(2, 2) * b(2, 2) + 2.0 * off;
    double lambda0 = mean;
    if (p2 > 0.0) {
        const double p = std::sqrt(p2 / 6.0);
        const double r = std::clamp((b / p).determinant() / 2.0, -1.0, 1.0);
        const double phi = std::acos(r) / 3.0;
        // Eigenvalues mean + 2p cos(phi + 2k pi / 3); k = 1 gives the smallest.
        lambda0 = mean + 2.0 * p * std::cos(phi + 2.0 * std::numbers::pi / 3.0);
    }
    lambda0 = std::max(lambda0, 0.0);  // a covariance is positive semi-definite
    out.value = lambda0 * scale;

    Eigen::Matrix3d s = m;
    s.diagonal().array() -= lambda0;
    const Eigen::Vector3d r0 = s.row(0).transpose();
    const Eigen::Vector3d r1 = s.row(1).transpose();
    const Eigen::Vector3d r2 = s.row(2).transpose();
    const Eigen::Vector3d c[3] = {r0.cross(r1), r0.cross(r2), r1.cross(r2)};
    const double n[3] = {c[0].squaredNorm(), c[1].squaredNorm(), c[2].squaredNorm()};
    int best = 0;
    if (n[1] > n[best]) best = 1;
    if (n[2] > n[best]) best = 2;
    if (!(n[best] > 0.0)) {
        out.vector.setConstant(std::numeric_limits<double>::quiet_NaN());
        return out;
    }
    out.vector = c[best] / std::sqrt(n[best]);
    out.defined = true;
    return out;
}

}  // namespace pointkit::detail
