// SPDX-License-Identifier: BSD-3-Clause
#include "pointkit/registration/icp.hpp"

#include <algorithm>
#include <cmath>
#include <limits>
#include <memory>
#include <string>
#include <vector>

#include "pointkit/core/error.hpp"
#include "pointkit/core/parallel.hpp"
#include "pointkit/core/transforms.hpp"
#include "pointkit/registration/transformation_estimation.hpp"
#include "registration/detail/icp_common.hpp"

namespace pointkit {

std::string_view to_string(IcpMethod method) {
    switch (method) {
        case IcpMethod::kPointToPoint:
            return "point-to-point";
        case IcpMethod::kPointToPlane:
            return "point-to-plane";
    }
    return "unknown";
}

std::string_view to_string(IcpStop stop) {
    switch (stop) {
        case IcpStop::kMaxIterations:
            return "max-iterations";
        case IcpStop::kAbsoluteTransform:
            return "absolute-transform";
        case IcpStop::kRelativeTransform:
            return "relative-transform";
        case IcpStop::kAbsoluteMse:
            return "absolute-mse";
        case IcpStop::kRelativeMse:
            return "relative-mse";
        case IcpStop::kTooFewCorrespondences:
            return "too-few-correspondences";
        case IcpStop::kDegenerate:
            return "degenerate";
        case IcpStop::kFitnessAndRmse:
            return "fitness-and-rmse";
    }
    return "unknown";
}

bool is_convergence(IcpStop stop) {
    return stop == IcpStop::kAbsoluteTransform || stop == IcpStop::kRelativeTransform ||
           stop == IcpStop::kAbsoluteMse || stop == IcpStop::kRelativeMse ||
           stop == IcpStop::kFitnessAndRmse;
}

namespace {

constexpr int kMinCorrespondences = 3;  // PCL's min_number_correspondences_

void validate(const PointCloud& source, const PointCloud& target, const KdTree& tree,
              const IcpParams& p, const Isometry3d& T_init) {
    const auto fail = [](const std::string& what) { throw InvalidArgument("icp: " + what); };
    const IcpCriteria& c = p.criteria;
    if (c.max_iterations < 1)
        fail("criteria.max_iterations must be >= 1, got " + std::to_string(c.max_iterations));
    if (!(p.max_correspondence_distance > 0.0f) || std::isnan(p.max_correspondence_distance))
        fail("max_correspondence_distance must be > 0, got " +
             std::to_string(p.max_correspondence_distance));
    const auto check = [&](double v, const char* name) {
        if (std::isnan(v) || v == std::numeric_limits<double>::infinity())
            fail(std::string("criteria.") + name + " must be finite, got " + std::to_string(v));
    };
    check(c.translation_threshold, "translation_threshold");
    check(c.rotation_threshold, "rotation_threshold");
    check(c.relative_transform_threshold, "relative_transform_threshold");
    check(c.relative_mse, "relative_mse");
    check(c.absolute_mse, "absolute_mse");
    check(c.relative_fitness, "relative_fitness");
    check(c.relative_rmse, "relative_rmse");
    if (c.max_similar_iterations < 0)
        fail("criteria.max_similar_iterations must be >= 0, got " +
             std::to_string(c.max_similar_iterations));
    if (tree.source_size() != target.size())
        fail("target_tree was built over " + std::to_string(tree.source_size()) +
             " points but target has " + std::to_string(target.size()));
    if (p.method == IcpMethod::kPointToPlane && target.normals.size() != target.size())
        fail("point-to-plane needs target normals");
    for (const auto& r : p.rejectors) {
        if (std::holds_alternative<RejectByNormalCompatibility>(r) &&
            (source.normals.size() != source.size() || target.normals.size() != target.size()))
            fail("the normal compatibility rejector needs source and target normals");
    }
    if (!T_init.matrix().allFinite()) fail("T_init is not finite");
}

}  // namespace

AlignmentQuality evaluate_alignment(const PointCloud& source, const KdTree& target_tree,
                                    const Isometry3d& T_target_source, float max_distance,
                                    int threads) {
    if (!(max_distance >= 0.0f)) {
        throw InvalidArgument("evaluate_alignment: max_distance must be >= 0, got " +
                              std::to_string(max_distance));
    }
    detail::IcpWorkspace ws(source, target_tree, max_distance);
    return ws.evaluate(T_target_source, threads);
}

namespace {

/// icp() with an optional prepared search structure over target_tree.
IcpResult run_icp(const PointCloud& source, const PointCloud& target, const KdTree& target_tree,
                  const IcpParams& params, const Isometry3d& T_init,
                  const detail::LeafStartTree* shared_search) {
    validate(source, target, target_tree, params, T_init);
    const IcpCriteria& crit = params.criteria;
    IcpResult result;
    result.T_target_source = T_init;

    detail::IcpWorkspace ws(source, target_tree, params.max_correspondence_distance, shared_search);
    std::optional<KdTree> source_tree;
    if (params.reciprocal) source_tree.emplace(source);
    ws.reciprocal_tree = source_tree ? &*source_tree : nullptr;
    ws.target = &target;
    ws.method = params.method;
    ws.rejectors = params.rejectors;

    // PCL's DefaultConvergenceCriteria state.
    double previous_mse = std::numeric_limits<double>::max();
    int similar = 0;
    const double cos_rotation = std::cos(crit.rotation_threshold);
    const double translation_sq = crit.translation_threshold * crit.translation_threshold;
    bool stopped = false;
    // Open3D's criterion: the previous iteration's fitness and RMSE.
    const bool fitness_rule = crit.relative_fitness > 0.0 && crit.relative_rmse > 0.0;
    double previous_fitness = 0.0;
    double previous_rmse = 0.0;
    Isometry3d T = T_init;
    for (int it = 0; it < crit.max_iterations && !stopped; ++it) {
        const detail::IterationSums sums = ws.iterate(T, params.threads);
        if (sums.count < kMinCorrespondences) {
            result.stop = IcpStop::kTooFewCorrespondences;
            stopped = true;
            break;
        }
        if (fitness_rule) {
            const double fitness =
                static_cast<double>(sums.count) / static_cast<double>(ws.valid_count());
            const double rmse = std::sqrt(sums.sum_sq_distance / static_cast<double>(sums.count));
            if (it > 0 && std::abs(fitness - previous_fitness) < crit.relative_fitness &&
                std::abs(rmse - previous_rmse) < crit.relative_rmse) {
                result.stop = IcpStop::kFitnessAndRmse;
                stopped = true;
                break;
            }
            previous_fitness = fitness;
            previous_rmse = rmse;
        }
        const RigidEstimate step = params.method == IcpMethod::kPointToPlane
                                       ? solve_point_to_plane(sums.plane)
                                       : solve_rigid(sums.cross, false);
        if (!step.valid()) {
            result.stop = step.status == EstimationStatus::kDegenerate
                              ? IcpStop::kDegenerate
                              : IcpStop::kTooFewCorrespondences;
            stopped = true;
            break;
        }
        T = step.T_target_source * T;
        ++result.iterations;
        const double mse = sums.sum_sq_distance / static_cast<double>(sums.count);
        const Eigen::Matrix3d& R = step.T_target_source.linear();
        const Eigen::Vector3d& t = step.T_target_source.translation();
        if (params.record_history) {
            result.history.push_back({.correspondences = sums.count,
                                      .mse = mse,
                                      .step_translation = t.norm(),
                                      .step_rotation = rotation_angle(R)});
        }
        if (params.progress && *params.progress) {
            report_progress(*params.progress,
                            static_cast<double>(it + 1) / static_cast<double>(crit.max_iterations),
                            "icp");
        }
        // DefaultConvergenceCriteria::hasConverged, in PCL's order.
        if (result.iterations >= crit.max_iterations) {
            result.stop = IcpStop::kMaxIterations;
            break;
        }
        bool is_similar = false;
        const double cos_angle = 0.5 * (R.trace() - 1.0);
        if (cos_angle >= cos_rotation && t.squaredNorm() <= translation_sq) {
            if (similar >= crit.max_similar_iterations) {
                result.stop = IcpStop::kAbsoluteTransform;
                stopped = true;
                break;
            }
            is_similar = true;
        }
        if (crit.relative_transform_threshold > 0.0) {
            const Isometry3d total = T * T_init.inverse();
            const double total_t = total.translation().norm();
            const double total_r = rotation_angle(total.linear());
            if (t.norm() <= crit.relative_transform_threshold * total_t &&
                rotation_angle(R) <= crit.relative_transform_threshold * total_r) {
                if (similar >= crit.max_similar_iterations) {
                    result.stop = IcpStop::kRelativeTransform;
                    stopped = true;
                    break;
                }
                is_similar = true;
            }
        }
        const double change = std::abs(mse - previous_mse);
        if (change < crit.absolute_mse) {
            if (similar >= crit.max_similar_iterations) {
                result.stop = IcpStop::kAbsoluteMse;
                stopped = true;
                break;
            }
            is_similar = true;
        }
        if (change / previous_mse < crit.relative_mse) {
            if (similar >= crit.max_similar_iterations) {
                result.stop = IcpStop::kRelativeMse;
                stopped = true;
                break;
            }
            is_similar = true;
        }
        similar = is_similar ? similar + 1 : 0;
        previous_mse = mse;
    }
    result.T_target_source = T;
    result.converged = is_convergence(result.stop);
    const AlignmentQuality q = ws.evaluate(T, params.threads);
    result.fitness = q.fitness;
    result.inliers = q.inliers;
    result.inlier_rmse = q.inlier_rmse;
    return result;
}

}  // namespace

IcpResult icp(const PointCloud& source, const PointCloud& target, const KdTree& target_tree,
              const IcpParams& params, const Isometry3d& T_init) {
    return run_icp(source, target, target_tree, params, T_init, nullptr);
}

IcpTarget::IcpTarget(const PointCloud& target, const KdTree& target_tree)
    : cloud_(&target), tree_(&target_tree) {
    if (target_tree.source_size() != target.size()) {
        throw InvalidArgument("IcpTarget: target_tree was built over " +
                              std::to_string(target_tree.source_size()) +
                              " points but target has " + std::to_string(target.size()));
    }
    search_ = std::make_unique<const Search>(target_tree);
}

IcpTarget::~IcpTarget() = default;
IcpTarget::IcpTarget(IcpTarget&&) noexcept = default;
IcpTarget& IcpTarget::operator=(IcpTarget&&) noexcept = default;

IcpResult icp(const PointCloud& source, const IcpTarget& target, const IcpParams& params,
              const Isometry3d& T_init) {
    return run_icp(source, target.cloud(), target.tree(), params, T_init, &target.search().tree);
}

namespace {

/// The fine pass's result with the coarse pass's iterations and history in front.
IcpResult join_passes(IcpResult coarse, IcpResult fine) {
    fine.iterations += coarse.iterations;
    coarse.history.insert(coarse.history.end(), fine.history.begin(), fine.history.end());
    fine.history = std::move(coarse.history);
    return fine;
}

}  // namespace

IcpResult icp_two_stage(const PointCloud& source, const PointCloud& target,
                        const KdTree& target_tree, const TwoStageIcpParams& params,
                        const Isometry3d& T_init) {
    IcpResult coarse = icp(source, target, target_tree, params.coarse, T_init);
    IcpResult fine = icp(source, target, target_tree, params.fine, coarse.T_target_source);
    return join_passes(std::move(coarse), std::move(fine));
}

IcpResult icp_two_stage(const PointCloud& source, const IcpTarget& target,
                        const TwoStageIcpParams& params, const Isometry3d& T_init) {
    IcpResult coarse = icp(source, target, params.coarse, T_init);
    IcpResult fine = icp(source, target, params.fine, coarse.T_target_source);
    return join_passes(std::move(coarse), std::move(fine));
}

}  // namespace pointkit
