// SPDX-License-Identifier: BSD-3-Clause
#pragma once
// Closed-form smallest eigenpair of a symmetric positive semi-definite 3x3 matrix (double).

#include <algorithm>
#include <cmath>
#include <limits>
#include <numbers>

#include <Eigen/Core>
#include <Eigen/Eigenvalues>
#include <Eigen/Geometry>

namespace pointkit::detail {

/// Smallest eigenvalue and a unit eigenvector of it. `defined` is false when the eigenvector is
/// not determined by the matrix (l1 <= kLineTolerance * max|A|: all points on a line or
/// identical, to within rounding); `vector` is then NaN, as PCL's eigen33 gives for a line.
struct SmallestEigen {
    Eigen::Vector3d vector;
    double value = 0.0;
    bool defined = false;
};

/// Below this scaled eigen-gap (l1 - l0) / max|A| the trigonometric eigenvalues lose precision
/// (acos near +-1 amplifies rounding to sqrt(eps)), so the iterative solver takes over.
inline constexpr double kTrigMinGap = 1e-3;
/// Scaled l1 at or below which the points lie on a line to within double rounding: the plane,
/// hence the normal, is undefined.
inline constexpr double kLineTolerance = 1e-12;

/// Eigenvalues by the trigonometric solution of the characteristic cubic (Smith, CACM 1961) on
/// the matrix scaled to unit max entry; the eigenvector is the longest cross product of two rows
/// of (A - l0 I), which spans its null space (the construction of PCL's eigen33, in double).
/// When l0 and l1 are close (thin, line-like neighbourhoods) both are recomputed with Eigen's
/// iterative QL solver, whose error stays at eps * max|A| where the closed form's does not.
inline SmallestEigen smallest_eigen(const Eigen::Matrix3d& a) {
    SmallestEigen out;
    constexpr double kNaN = std::numeric_limits<double>::quiet_NaN();
    const double scale = a.cwiseAbs().maxCoeff();
    if (!(scale > 0.0) || !std::isfinite(scale)) {
        out.vector.setConstant(kNaN);
        out.value = std::isfinite(scale) ? 0.0 : kNaN;
        return out;
    }
    const Eigen::Matrix3d m = a / scale;
    const double mean = m.trace() / 3.0;
    Eigen::Matrix3d b = m;
    b.diagonal().array() -= mean;
    const double off = m(0, 1) * m(0, 1) + m(0, 2) * m(0, 2) + m(1, 2) * m(1, 2);
    const double p2 = b(0, 0) * b(0, 0) + b(1, 1) * b(1, 1) + b(2, 2) * b(2, 2) + 2.0 * off;
    double lambda0 = mean;
    double lambda1 = mean;
    if (p2 > 0.0) {
        const double p = std::sqrt(p2 / 6.0);
        const double r = std::clamp((b / p).determinant() / 2.0, -1.0, 1.0);
        const double phi = std::acos(r) / 3.0;
        // Eigenvalues mean + 2p cos(phi + 2k pi / 3): k = 0 largest, k = 1 smallest.
        const double lambda2 = mean + 2.0 * p * std::cos(phi);
        lambda0 = mean + 2.0 * p * std::cos(phi + 2.0 * std::numbers::pi / 3.0);
        lambda1 = 3.0 * mean - lambda0 - lambda2;
    }
    if (lambda1 - lambda0 < kTrigMinGap) {
        const Eigen::SelfAdjointEigenSolver<Eigen::Matrix3d> solver(m);
        const Eigen::Vector3d l = solver.eigenvalues();
        out.value = std::max(l(0), 0.0) * scale;
        if (!(l(1) > kLineTolerance)) {
            out.vector.setConstant(kNaN);
            return out;
        }
        out.vector = solver.eigenvectors().col(0).normalized();
        out.defined = true;
        return out;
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
    out.vector = c[best] / std::sqrt(n[best]);
    out.defined = true;
    return out;
}

}  // namespace pointkit::detail
