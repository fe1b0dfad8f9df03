// SPDX-License-Identifier: BSD-3-Clause
#pragma once
// A small dense Levenberg-Marquardt (Marquardt, SIAM J. Appl. Math. 1963) for the refinement of
// the sphere and cylinder models, in double. PCL uses Eigen's unsupported LevenbergMarquardt with
// a numeric Jacobian for the same purpose.

#include <algorithm>
#include <cmath>
#include <functional>
#include <utility>

#include <Eigen/Cholesky>
#include <Eigen/Core>

namespace pointkit::detail {

/// residuals(x, r, J): fills r (m) and the Jacobian J (m x n) at x.
using ResidualFunction =
    std::function<void(const Eigen::VectorXd& x, Eigen::VectorXd& r, Eigen::MatrixXd& jacobian)>;

constexpr int kLmMaxIterations = 100;
constexpr double kLmRelativeTolerance = 1e-12;

/// Minimises |r(x)|^2 from `x`; returns true when the cost decreased. Diagonal (Marquardt)
/// damping copes with over-parameterised models (the cylinder's axis point and direction scale).
inline bool levenberg_marquardt(Eigen::VectorXd& x, const ResidualFunction& residuals) {
    Eigen::VectorXd r;
    Eigen::MatrixXd jac;
    residuals(x, r, jac);
    double cost = r.squaredNorm();
    const double initial_cost = cost;
    double lambda = 1e-3;
    for (int it = 0; it < kLmMaxIterations; ++it) {
        const Eigen::MatrixXd jtj = jac.transpose() * jac;
        const Eigen::VectorXd jtr = jac.transpose() * r;
        bool improved = false;
        for (int tries = 0; tries < 10 && !improved; ++tries) {
            Eigen::MatrixXd a = jtj;
            for (Eigen::Index i = 0; i < a.rows(); ++i) a(i, i) += lambda * (jtj(i, i) + 1e-12);
            const Eigen::VectorXd step = a.ldlt().solve(-jtr);
            if (!step.allFinite()) {
                lambda *= 10.0;
                continue;
            }
            const Eigen::VectorXd x_new = x + step;
            Eigen::VectorXd r_new;
            Eigen::MatrixXd jac_new;
            residuals(x_new, r_new, jac_new);
            const double cost_new = r_new.squaredNorm();
            if (std::isfinite(cost_new) && cost_new < cost) {
                const double gain = cost - cost_new;
                x = x_new;
                r = std::move(r_new);
                jac = std::move(jac_new);
                cost = cost_new;
                lambda = std::max(lambda * 0.1, 1e-12);
                improved = true;
                if (gain <= kLmRelativeTolerance * cost) return true;
            } else {
                lambda *= 10.0;
            }
        }
        if (!improved) break;
    }
    return cost < initial_cost;
}

}  // namespace pointkit::detail
