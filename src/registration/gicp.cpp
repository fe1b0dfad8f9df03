// SPDX-License-Identifier: BSD-3-Clause
#include "pointkit/registration/gicp.hpp"

#include <algorithm>
#include <cmath>
#include <limits>
#include <span>
#include <string>
#include <vector>

#include <Eigen/Cholesky>
#include <Eigen/Eigenvalues>

#include "core/detail/scratch_allocator.hpp"
#include "core/detail/symmetric_eigen3.hpp"
#include "pointkit/core/error.hpp"
#include "pointkit/core/parallel.hpp"
#include "pointkit/core/transforms.hpp"
#include "pointkit/search/knn_graph.hpp"
#include "registration/detail/icp_common.hpp"
#include "registration/detail/se3.hpp"
#include "search/detail/moment_sums.hpp"

namespace pointkit {

namespace {

constexpr int64_t kBlock = 1024;  // points per partial sum (fixed: thread-count independent)
constexpr int kMinCorrespondences = 6;

bool finite_matrix(const Eigen::Matrix3d& m) { return m.allFinite(); }

/// Partial Gauss-Newton sums of one block.
struct Sums {
    detail::Matrix6d H = detail::Matrix6d::Zero();
    detail::Vector6d b = detail::Vector6d::Zero();
    double cost = 0.0;
    double sum_sq = 0.0;
    int count = 0;
};

void validate(const PointCloud& target, const KdTree& tree, const GicpParams& p,
              const Isometry3d& T_init) {
    const auto fail = [](const std::string& what) { throw InvalidArgument("gicp: " + what); };
    if (p.criteria.max_iterations < 1)
        fail("criteria.max_iterations must be >= 1, got " +
             std::to_string(p.criteria.max_iterations));
    if (!(p.max_correspondence_distance > 0.0f) || std::isnan(p.max_correspondence_distance))
        fail("max_correspondence_distance must be > 0, got " +
             std::to_string(p.max_correspondence_distance));
    if (p.covariance_neighbours < 3)
        fail("covariance_neighbours must be >= 3, got " + std::to_string(p.covariance_neighbours));
    if (!(p.epsilon > 0.0 && p.epsilon <= 1.0))
        fail("epsilon must be in (0, 1], got " + std::to_string(p.epsilon));
    if (tree.source_size() != target.size())
        fail("target_tree was built over " + std::to_string(tree.source_size()) +
             " points but target has " + std::to_string(target.size()));
    if (!T_init.matrix().allFinite()) fail("T_init is not finite");
}

}  // namespace

namespace {

/// gicp_covariances() into `out` (any vector of Eigen::Matrix3d: gicp() keeps its own in the
/// scratch cache, core/detail/scratch_allocator.hpp, so repeated calls do not page-fault them in).
template <typename Vector>
void compute_covariances(const PointCloud& cloud, int k, double epsilon, int threads, Vector& out) {
    if (k < 3) throw InvalidArgument("gicp_covariances: k must be >= 3, got " + std::to_string(k));
    if (!(epsilon > 0.0 && epsilon <= 1.0))
        throw InvalidArgument("gicp_covariances: epsilon must be in (0, 1], got " +
                              std::to_string(epsilon));
    const Eigen::Matrix3d nan = Eigen::Matrix3d::Constant(std::numeric_limits<double>::quiet_NaN());
    out.assign(cloud.size(), nan);
    // Every point's k nearest among the cloud's points, searched from the point's own leaf
    // (the rows KdTree::knn gives, nearest first).
    for_each_knn(
        cloud.positions, k,
        [&](int i, std::span<const int> neighbours, std::span<const float>) {
            if (neighbours.size() < 3) return;
            // Moments about the point in double, nearest first (as KdTree::knn_moments).
            detail::MomentSums sums(cloud.positions[static_cast<std::size_t>(i)]);
            for (const int j : neighbours) sums.add(cloud.positions[static_cast<std::size_t>(j)]);
            const NeighborhoodMoments m = sums.moments();
            const Eigen::Matrix3d cov = m.covariance();
            // U diag(epsilon, 1, 1) U^T with U orthonormal, u0 the normal (the eigenvector of
            // the smallest eigenvalue), is I - (1 - epsilon) u0 u0^T: only the normal is needed.
            const detail::SmallestEigen e = detail::smallest_eigen(cov);
            if (e.defined) {
                Eigen::Matrix3d c = Eigen::Matrix3d::Identity();
                c.noalias() -= (1.0 - epsilon) * e.vector * e.vector.transpose();
                out[static_cast<std::size_t>(i)] = c;
                return;
            }
            // Collinear or coincident neighbours: the normal is any direction across the line,
            // as the full decomposition picks it.
            const Eigen::SelfAdjointEigenSolver<Eigen::Matrix3d> es(cov);
            const Eigen::Matrix3d& U = es.eigenvectors();
            const Eigen::Vector3d values(epsilon, 1.0, 1.0);
            out[static_cast<std::size_t>(i)] = U * values.asDiagonal() * U.transpose();
        },
        threads);
}

IcpResult run_gicp(const PointCloud& source, const PointCloud& target, const KdTree& target_tree,
                   std::span<const Eigen::Matrix3d> source_covariances,
                   std::span<const Eigen::Matrix3d> target_covariances, const GicpParams& params,
                   const Isometry3d& T_init);

}  // namespace

std::vector<Eigen::Matrix3d> gicp_covariances(const PointCloud& cloud, int k, double epsilon,
                                              int threads) {
    std::vector<Eigen::Matrix3d> out;
    compute_covariances(cloud, k, epsilon, threads, out);
    return out;
}

std::vector<Eigen::Matrix3d> gicp_covariances(const PointCloud& cloud, const KdTree& tree, int k,
                                              double epsilon, int threads) {
    if (tree.source_size() != cloud.size())
        throw InvalidArgument("gicp_covariances: the tree was built over " +
                              std::to_string(tree.source_size()) + " points but the cloud has " +
                              std::to_string(cloud.size()));
    return gicp_covariances(cloud, k, epsilon, threads);
}

IcpResult gicp(const PointCloud& source, const PointCloud& target, const KdTree& target_tree,
               const GicpParams& params, const Isometry3d& T_init) {
    validate(target, target_tree, params, T_init);
    detail::ScratchVector<Eigen::Matrix3d> cs;
    detail::ScratchVector<Eigen::Matrix3d> ct;
    compute_covariances(source, params.covariance_neighbours, params.epsilon, params.threads, cs);
    compute_covariances(target, params.covariance_neighbours, params.epsilon, params.threads, ct);
    return run_gicp(source, target, target_tree, cs, ct, params, T_init);
}

IcpResult gicp(const PointCloud& source, const PointCloud& target, const KdTree& target_tree,
               const std::vector<Eigen::Matrix3d>& source_covariances,
               const std::vector<Eigen::Matrix3d>& target_covariances, const GicpParams& params,
               const Isometry3d& T_init) {
    return run_gicp(source, target, target_tree, source_covariances, target_covariances, params,
                    T_init);
}

namespace {

IcpResult run_gicp(const PointCloud& source, const PointCloud& target, const KdTree& target_tree,
                   std::span<const Eigen::Matrix3d> source_covariances,
                   std::span<const Eigen::Matrix3d> target_covariances, const GicpParams& params,
                   const Isometry3d& T_init) {
    validate(target, target_tree, params, T_init);
    if (source_covariances.size() != source.size() || target_covariances.size() != target.size())
        throw InvalidArgument("gicp: one covariance per point is needed (source " +
                              std::to_string(source_covariances.size()) + " for " +
                              std::to_string(source.size()) + ", target " +
                              std::to_string(target_covariances.size()) + " for " +
                              std::to_string(target.size()) + ")");
    const IcpCriteria& crit = params.criteria;
    IcpResult result;

    detail::ScratchVector<int> valid;
    valid.reserve(source.size());
    for (std::size_t i = 0; i < source.size(); ++i)
        if (is_finite(source.positions[i]) && finite_matrix(source_covariances[i]))
            valid.push_back(static_cast<int>(i));
    // ICP's warm-started search (the exact nearest point, as a k-d tree radius search would
    // give): each point's search starts at its previous match's leaf, or is skipped while the
    // point's cached match is certified (IcpWorkspace::match_of). slot[k] is valid[k]'s index in
    // the workspace.
    detail::IcpWorkspace ws(source, target_tree, params.max_correspondence_distance);
    ws.prepare(params.threads);
    detail::ScratchVector<int64_t> slot(valid.size());
    for (std::size_t k = 0, v = 0; k < valid.size(); ++k) {
        while (ws.valid()[v] != valid[k]) ++v;
        slot[k] = static_cast<int64_t>(v);
    }
    const auto n = static_cast<int64_t>(valid.size());
    const int64_t blocks = (n + kBlock - 1) / kBlock;
    std::vector<Sums> partial(static_cast<std::size_t>(blocks));

    double previous_mse = std::numeric_limits<double>::max();
    int similar = 0;
    const double cos_rotation = std::cos(crit.rotation_threshold);
    const double translation_sq = crit.translation_threshold * crit.translation_threshold;
    const bool fitness_rule = crit.relative_fitness > 0.0 && crit.relative_rmse > 0.0;
    double previous_fitness = 0.0;
    double previous_rmse = 0.0;
    Isometry3d T = T_init;
    for (int it = 0; it < crit.max_iterations; ++it) {
        const Eigen::Matrix3d R = T.linear();
        const Isometry3f Tf = T.cast<float>();
        parallel_for(
            0, blocks,
            [&](int64_t blk) {
                Sums s;
                const int64_t end = std::min(n, (blk + 1) * kBlock);
                int hint = -1;
                for (int64_t v = blk * kBlock; v < end; ++v) {
                    const auto si = static_cast<std::size_t>(valid[static_cast<std::size_t>(v)]);
                    const Eigen::Vector3f q = Tf * source.positions[si];
                    float d2 = 0.0f;
                    const int match = ws.match_of(slot[static_cast<std::size_t>(v)], q, d2, hint);
                    if (match < 0) continue;
                    const auto ti = static_cast<std::size_t>(match);
                    if (!finite_matrix(target_covariances[ti])) continue;
                    const Eigen::Vector3d p = T * source.positions[si].cast<double>();
                    const Eigen::Vector3d r = p - target.positions[ti].cast<double>();
                    const Eigen::Matrix3d C =
                        target_covariances[ti] + R * source_covariances[si] * R.transpose();
                    const Eigen::Matrix3d M = C.inverse();
                    // Left perturbation exp(xi) T with xi = (w, v): dp = -[p]x w + v.
                    Eigen::Matrix<double, 3, 6> J;
                    J.leftCols<3>() = -detail::hat(p);
                    J.rightCols<3>().setIdentity();
                    const Eigen::Matrix<double, 6, 3> JtM = J.transpose() * M;
                    s.H.noalias() += JtM * J;
                    s.b.noalias() += JtM * r;
                    s.cost += r.dot(M * r);
                    s.sum_sq += r.squaredNorm();
                    ++s.count;
                }
                partial[static_cast<std::size_t>(blk)] = s;
            },
            {.threads = params.threads, .grain = 1});
        Sums total;
        for (const Sums& s : partial) {
            total.H += s.H;
            total.b += s.b;
            total.cost += s.cost;
            total.sum_sq += s.sum_sq;
            total.count += s.count;
        }
        if (total.count < kMinCorrespondences) {
            result.stop = IcpStop::kTooFewCorrespondences;
            break;
        }
        if (fitness_rule) {
            // Open3D's criterion on the correspondences at the current pose.
            const double fitness = static_cast<double>(total.count) / static_cast<double>(n);
            const double rmse = std::sqrt(total.sum_sq / total.count);
            if (it > 0 && std::abs(fitness - previous_fitness) < crit.relative_fitness &&
                std::abs(rmse - previous_rmse) < crit.relative_rmse) {
                result.stop = IcpStop::kFitnessAndRmse;
                break;
            }
            previous_fitness = fitness;
            previous_rmse = rmse;
        }
        const Eigen::LDLT<detail::Matrix6d> ldlt(total.H);
        const detail::Vector6d xi = ldlt.solve(-total.b);
        if (ldlt.info() != Eigen::Success || !xi.allFinite() ||
            ldlt.vectorD().minCoeff() <= 1e-12 * std::max(1.0, ldlt.vectorD().maxCoeff())) {
            result.stop = IcpStop::kDegenerate;
            break;
        }
        const Isometry3d step = detail::se3_exp(xi);
        T = step * T;
        detail::orthonormalize(T);
        ++result.iterations;
        const double mse = total.sum_sq / total.count;
        const Eigen::Matrix3d& dR = step.linear();
        const Eigen::Vector3d& dt = step.translation();
        if (params.record_history)
            result.history.push_back({.correspondences = total.count,
                                      .mse = mse,
                                      .step_translation = dt.norm(),
                                      .step_rotation = rotation_angle(dR)});
        if (params.progress && *params.progress)
            report_progress(*params.progress,
                            static_cast<double>(it + 1) / static_cast<double>(crit.max_iterations),
                            "gicp");
        if (result.iterations >= crit.max_iterations) {
            result.stop = IcpStop::kMaxIterations;
            break;
        }
        // ICP's criteria, in its order.
        bool is_similar = false;
        bool stop = false;
        const auto hold = [&](IcpStop why) {
            if (similar >= crit.max_similar_iterations) {
                result.stop = why;
                stop = true;
            }
            is_similar = true;
        };
        if (0.5 * (dR.trace() - 1.0) >= cos_rotation && dt.squaredNorm() <= translation_sq)
            hold(IcpStop::kAbsoluteTransform);
        if (!stop && crit.relative_transform_threshold > 0.0) {
            const Isometry3d moved = T * T_init.inverse();
            if (dt.norm() <= crit.relative_transform_threshold * moved.translation().norm() &&
                rotation_angle(dR) <=
                    crit.relative_transform_threshold * rotation_angle(moved.linear()))
                hold(IcpStop::kRelativeTransform);
        }
        const double change = std::abs(mse - previous_mse);
        if (!stop && change < crit.absolute_mse) hold(IcpStop::kAbsoluteMse);
        if (!stop && change / previous_mse < crit.relative_mse) hold(IcpStop::kRelativeMse);
        if (stop) break;
        similar = is_similar ? similar + 1 : 0;
        previous_mse = mse;
    }
    result.T_target_source = T;
    result.converged = is_convergence(result.stop);
    const AlignmentQuality q = ws.evaluate(T, params.threads);  // as evaluate_alignment
    result.fitness = q.fitness;
    result.inliers = q.inliers;
    result.inlier_rmse = q.inlier_rmse;
    return result;
}

}  // namespace

}  // namespace pointkit
