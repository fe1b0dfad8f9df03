// SPDX-License-Identifier: BSD-3-Clause
#include "pointkit/registration/pose_graph.hpp"

#include <algorithm>
#include <cmath>
#include <string>
#include <vector>

#include <Eigen/SparseCholesky>
#include <Eigen/SparseCore>

#include "pointkit/core/error.hpp"
#include "pointkit/core/point_cloud.hpp"
#include "registration/detail/se3.hpp"

namespace pointkit {

namespace {

using detail::Vector6d;

bool finite_pose(const Isometry3d& T) { return T.matrix().allFinite(); }

void validate(const PoseGraph& graph, const PoseGraphParams& params) {
    const auto fail = [](const std::string& what) { throw InvalidArgument("pose graph: " + what); };
    if (params.max_iterations < 1)
        fail("max_iterations must be >= 1, got " + std::to_string(params.max_iterations));
    if (!(params.step_tolerance >= 0.0))
        fail("step_tolerance must be >= 0, got " + std::to_string(params.step_tolerance));
    if (!(params.relative_cost_tolerance >= 0.0))
        fail("relative_cost_tolerance must be >= 0, got " +
             std::to_string(params.relative_cost_tolerance));
    if (!(params.initial_lambda > 0.0) || !std::isfinite(params.initial_lambda))
        fail("initial_lambda must be finite and > 0, got " + std::to_string(params.initial_lambda));
    if (!(params.preference_loop_closure > 0.0) || !std::isfinite(params.preference_loop_closure))
        fail("preference_loop_closure must be finite and > 0, got " +
             std::to_string(params.preference_loop_closure));
    if (!(params.max_correspondence_distance > 0.0) ||
        !std::isfinite(params.max_correspondence_distance))
        fail("max_correspondence_distance must be finite and > 0, got " +
             std::to_string(params.max_correspondence_distance));
    if (!(params.edge_prune_threshold >= 0.0 && params.edge_prune_threshold <= 1.0))
        fail("edge_prune_threshold must be in [0, 1], got " +
             std::to_string(params.edge_prune_threshold));
    const int n = static_cast<int>(graph.poses.size());
    if (!graph.poses.empty() && (params.fixed_node < 0 || params.fixed_node >= n))
        fail("fixed_node " + std::to_string(params.fixed_node) + " is not a node (0.." +
             std::to_string(n - 1) + ")");
    for (std::size_t i = 0; i < graph.poses.size(); ++i)
        if (!finite_pose(graph.poses[i])) fail("pose " + std::to_string(i) + " is not finite");
    for (std::size_t k = 0; k < graph.edges.size(); ++k) {
        const PoseGraphEdge& e = graph.edges[k];
        const std::string name = "edge " + std::to_string(k);
        if (e.target < 0 || e.target >= n || e.source < 0 || e.source >= n)
            fail(name + " joins nodes " + std::to_string(e.target) + " and " +
                 std::to_string(e.source) + ", but there are " + std::to_string(n) + " nodes");
        if (e.target == e.source)
            fail(name + " joins node " + std::to_string(e.target) + " to itself");
        if (!finite_pose(e.T_target_source)) fail(name + " has a non-finite T_target_source");
        if (!e.information.allFinite()) fail(name + " has a non-finite information matrix");
        const double scale = std::max(1.0, e.information.cwiseAbs().maxCoeff());
        if ((e.information - e.information.transpose()).cwiseAbs().maxCoeff() > 1e-9 * scale)
            fail(name + " has a non-symmetric information matrix");
    }
}

/// Residual of an edge at the given poses, e = Log(Z^-1 T_t^-1 T_s).
Vector6d edge_residual(const PoseGraphEdge& e, const std::vector<Isometry3d>& poses) {
    const Isometry3d E = e.T_target_source.inverse() *
                         poses[static_cast<std::size_t>(e.target)].inverse() *
                         poses[static_cast<std::size_t>(e.source)];
    return detail::se3_log(E);
}

/// The Geman-McClure cost of the line process, min over l of l s + mu (sqrt(l) - 1)^2.
double robust_cost(double s, double mu) { return mu * s / (mu + s); }
double line_weight(double s, double mu) {
    const double r = mu / (mu + s);
    return r * r;
}

struct Problem {
    const PoseGraph* graph = nullptr;
    std::vector<char> active;  ///< per edge
    double mu = 1.0;
    int fixed = 0;
    std::vector<int> column;  ///< per node: first unknown, or -1 for the fixed node
    int unknowns = 0;

    [[nodiscard]] double cost(const std::vector<Isometry3d>& poses) const {
        double c = 0.0;
        for (std::size_t k = 0; k < graph->edges.size(); ++k) {
            if (!active[k]) continue;
            const PoseGraphEdge& e = graph->edges[k];
            const Vector6d r = edge_residual(e, poses);
            const double s = r.dot(e.information * r);
            c += e.uncertain ? robust_cost(s, mu) : s;
        }
        return c;
    }
};

struct PassOutcome {
    PoseGraphStop stop = PoseGraphStop::kMaxIterations;
    int iterations = 0;
};

/// One Levenberg-Marquardt run over the active edges.
PassOutcome run_pass(const Problem& problem, std::vector<Isometry3d>& poses,
                     const PoseGraphParams& params, int iteration_offset, int total_iterations) {
    const PoseGraph& graph = *problem.graph;
    const int m = problem.unknowns;
    PassOutcome out;
    double lambda = -1.0;  // set relative to H on the first iteration
    double cost = problem.cost(poses);
    Eigen::SimplicialLDLT<Eigen::SparseMatrix<double>> solver;
    std::vector<Eigen::Triplet<double>> triplets;
    for (int it = 0; it < params.max_iterations; ++it) {
        if (params.progress != nullptr && *params.progress)
            report_progress(*params.progress,
                            static_cast<double>(iteration_offset + it) /
                                static_cast<double>(std::max(1, total_iterations)),
                            "pose graph");
        ++out.iterations;
        // Normal equations J^T W J δ = -J^T W e, with IRLS weights l for uncertain edges.
        triplets.clear();
        Eigen::VectorXd b = Eigen::VectorXd::Zero(m);
        Eigen::VectorXd diag = Eigen::VectorXd::Zero(m);
        for (std::size_t k = 0; k < graph.edges.size(); ++k) {
            if (!problem.active[k]) continue;
            const PoseGraphEdge& e = graph.edges[k];
            const Isometry3d& Tt = poses[static_cast<std::size_t>(e.target)];
            const Isometry3d& Ts = poses[static_cast<std::size_t>(e.source)];
            const Vector6d r = edge_residual(e, poses);
            double w = 1.0;
            if (e.uncertain) w = line_weight(r.dot(e.information * r), problem.mu);
            const Matrix6d Jr_inv = detail::se3_right_jacobian_inverse_approx(r);
            // d e / d δ_source = J_r^-1(e); d e / d δ_target = -J_r^-1(e) Ad(T_s^-1 T_t).
            const Matrix6d Js = Jr_inv;
            const Matrix6d Jt = -Jr_inv * detail::se3_adjoint(Ts.inverse() * Tt);
            const Matrix6d Omega = w * e.information;
            const int cols[2] = {problem.column[static_cast<std::size_t>(e.target)],
                                 problem.column[static_cast<std::size_t>(e.source)]};
            const Matrix6d* J[2] = {&Jt, &Js};
            for (int a = 0; a < 2; ++a) {
                if (cols[a] < 0) continue;
                const Eigen::Matrix<double, 6, 6> JtO = J[a]->transpose() * Omega;
                b.segment<6>(cols[a]) += JtO * r;
                for (int c = 0; c < 2; ++c) {
                    if (cols[c] < 0) continue;
                    const Matrix6d block = JtO * *J[c];
                    for (int i = 0; i < 6; ++i)
                        for (int j = 0; j < 6; ++j)
                            if (block(i, j) != 0.0)
                                triplets.emplace_back(cols[a] + i, cols[c] + j, block(i, j));
                    if (a == c) diag.segment<6>(cols[a]) += block.diagonal();
                }
            }
        }
        const double mean_diag = m > 0 ? std::max(diag.mean(), 1e-300) : 1.0;
        if (lambda < 0.0) lambda = params.initial_lambda * mean_diag;
        Eigen::SparseMatrix<double> H(m, m);
        H.setFromTriplets(triplets.begin(), triplets.end());
        // Try increasing damping until the cost decreases.
        bool accepted = false;
        bool tiny_step = false;
        for (int attempt = 0; attempt < 30; ++attempt) {
            Eigen::SparseMatrix<double> A = H;
            for (int i = 0; i < m; ++i) A.coeffRef(i, i) += lambda;
            solver.compute(A);
            if (solver.info() != Eigen::Success) {
                lambda *= 10.0;
                continue;
            }
            const Eigen::VectorXd delta = -solver.solve(b);
            if (!delta.allFinite()) {
                lambda *= 10.0;
                continue;
            }
            std::vector<Isometry3d> trial = poses;
            for (std::size_t i = 0; i < poses.size(); ++i) {
                const int c = problem.column[i];
                if (c < 0) continue;
                trial[i] = poses[i] * detail::se3_exp(delta.segment<6>(c));
                detail::orthonormalize(trial[i]);
            }
            const double trial_cost = problem.cost(trial);
            const double max_step = m > 0 ? delta.cwiseAbs().maxCoeff() : 0.0;
            if (trial_cost <= cost) {
                const double decrease = cost - trial_cost;
                poses = std::move(trial);
                tiny_step = max_step < params.step_tolerance ||
                            decrease <= params.relative_cost_tolerance * cost || trial_cost == 0.0;
                cost = trial_cost;
                lambda = std::max(lambda / 10.0, 1e-12 * mean_diag);
                accepted = true;
                break;
            }
            if (max_step < params.step_tolerance) {
                tiny_step = true;  // at a minimum to working precision
                break;
            }
            lambda *= 10.0;
        }
        if (tiny_step) {
            out.stop = PoseGraphStop::kConverged;
            return out;
        }
        if (!accepted) {
            out.stop = PoseGraphStop::kDampingExhausted;
            return out;
        }
    }
    out.stop = PoseGraphStop::kMaxIterations;
    return out;
}

}  // namespace

std::string_view to_string(PoseGraphStop stop) {
    switch (stop) {
        case PoseGraphStop::kConverged:
            return "converged";
        case PoseGraphStop::kMaxIterations:
            return "max-iterations";
        case PoseGraphStop::kNoEdges:
            return "no-edges";
        case PoseGraphStop::kDampingExhausted:
            return "damping-exhausted";
    }
    return "unknown";
}

PoseGraphResult optimize_pose_graph(const PoseGraph& graph, const PoseGraphParams& params) {
    validate(graph, params);
    PoseGraphResult result;
    result.poses = graph.poses;
    result.edge_weights.assign(graph.edges.size(), 1.0);
    for (auto& T : result.poses) detail::orthonormalize(T);
    if (graph.poses.size() < 2 || graph.edges.empty()) {
        result.stop = PoseGraphStop::kNoEdges;
        result.converged = true;
        return result;
    }

    Problem problem;
    problem.graph = &graph;
    problem.active.assign(graph.edges.size(), 1);
    problem.fixed = params.fixed_node;
    problem.column.assign(graph.poses.size(), -1);
    for (std::size_t i = 0; i < graph.poses.size(); ++i) {
        if (static_cast<int>(i) == params.fixed_node) continue;
        problem.column[i] = problem.unknowns;
        problem.unknowns += 6;
    }
    // Choi et al. §5 / Open3D: mu = preference * d_max^2 * mean number of correspondences.
    double mean_count = 0.0;
    for (const auto& e : graph.edges) mean_count += e.information(5, 5);
    mean_count /= static_cast<double>(graph.edges.size());
    problem.mu = params.preference_loop_closure * params.max_correspondence_distance *
                 params.max_correspondence_distance * std::max(mean_count, 1e-12);

    for (const auto& e : graph.edges) {
        const Vector6d r = edge_residual(e, result.poses);
        result.initial_cost += r.dot(e.information * r);
    }

    const int total = 2 * params.max_iterations;
    PassOutcome first = run_pass(problem, result.poses, params, 0, total);
    result.iterations = first.iterations;
    result.stop = first.stop;

    // Prune the uncertain edges the line process rejected, then optimise again without them.
    bool pruned = false;
    for (std::size_t k = 0; k < graph.edges.size(); ++k) {
        const PoseGraphEdge& e = graph.edges[k];
        if (!e.uncertain) continue;
        const Vector6d r = edge_residual(e, result.poses);
        const double l = line_weight(r.dot(e.information * r), problem.mu);
        if (l < params.edge_prune_threshold) {
            problem.active[k] = 0;
            ++result.pruned_edges;
            pruned = true;
        }
    }
    if (pruned) {
        PassOutcome second = run_pass(problem, result.poses, params, params.max_iterations, total);
        result.iterations += second.iterations;
        result.stop = second.stop;
    }
    for (std::size_t k = 0; k < graph.edges.size(); ++k) {
        const PoseGraphEdge& e = graph.edges[k];
        if (!problem.active[k]) {
            result.edge_weights[k] = 0.0;
        } else if (e.uncertain) {
            const Vector6d r = edge_residual(e, result.poses);
            result.edge_weights[k] = line_weight(r.dot(e.information * r), problem.mu);
        }
    }
    result.final_cost = problem.cost(result.poses);
    result.converged = result.stop == PoseGraphStop::kConverged;
    if (params.progress != nullptr && *params.progress)
        report_progress(*params.progress, 1.0, "pose graph");
    return result;
}

Matrix6d information_from_points(std::span<const Eigen::Vector3f> source_points) {
    Matrix6d info = Matrix6d::Zero();
    for (const Eigen::Vector3f& pf : source_points) {
        if (!is_finite(pf)) continue;
        const Eigen::Vector3d p = pf.cast<double>();
        // G = [-p^ | I]: GᵀG = [[p^ᵀp^, -p^ᵀ], [-p^, I]] with p^ᵀ = -p^.
        const Eigen::Matrix3d P = detail::hat(p);
        info.topLeftCorner<3, 3>() += P.transpose() * P;
        info.topRightCorner<3, 3>() += P;  // (-p^)ᵀ · I = p^
        info.bottomLeftCorner<3, 3>() += P.transpose();
        info.bottomRightCorner<3, 3>() += Eigen::Matrix3d::Identity();
    }
    return info;
}

}  // namespace pointkit
