// SPDX-License-Identifier: BSD-3-Clause
#include <cmath>
#include <limits>
#include <random>
#include <vector>

#include <gtest/gtest.h>

#include "pointkit/core/error.hpp"
#include "pointkit/core/transforms.hpp"
#include "pointkit/features/normals.hpp"
#include "pointkit/registration/icp.hpp"
#include "registration_synthetic.hpp"

namespace pointkit {
namespace {

/// A bumpy closed surface (radius 0.1 m with lobes) sampled at random: no symmetry, so ICP has
/// a unique answer.
PointCloud bumpy_blob(int n, uint32_t seed) {
    const PointCloud c = testing::bumpy_blob_points(n, seed);
    return with_normals(c, {.k = 12, .viewpoint = Eigen::Vector3f(0, 0, 0)});
}

Isometry3d offset_pose() {
    Isometry3d T = Isometry3d::Identity();
    T.linear() = Eigen::AngleAxisd(0.1, Eigen::Vector3d(1, 2, -1).normalized()).toRotationMatrix();
    T.translation() = Eigen::Vector3d(0.01, -0.008, 0.005);
    return T;
}

struct Problem {
    PointCloud source, target;
    Isometry3d T_target_source;
};

Problem make_problem(int n = 3000) {
    Problem p;
    p.target = bumpy_blob(n, 1);
    p.T_target_source = offset_pose();
    p.source = transform_cloud(p.target, p.T_target_source.inverse().cast<float>());
    return p;
}

double pose_error(const Isometry3d& a, const Isometry3d& b) {
    const PoseDifference d = pose_difference(a, b);
    return d.angle + d.translation;
}

TEST(Icp, PointToPointAndPointToPlaneRecoverThePose) {
    const Problem p = make_problem();
    const KdTree tree(p.target);
    for (IcpMethod method : {IcpMethod::kPointToPoint, IcpMethod::kPointToPlane}) {
        const IcpResult r = icp(p.source, p.target, tree,
                                {.method = method,
                                 .max_correspondence_distance = 0.05f,
                                 .criteria = {.max_iterations = 100}});
        EXPECT_TRUE(r.converged) << to_string(method) << " " << to_string(r.stop);
        EXPECT_LT(pose_error(r.T_target_source, p.T_target_source), 1e-4) << to_string(method);
        EXPECT_GT(r.fitness, 0.999);
        EXPECT_LT(r.inlier_rmse, 1e-4);
        EXPECT_EQ(static_cast<int>(r.history.size()), r.iterations);
        ASSERT_FALSE(r.history.empty());
        EXPECT_LT(r.history.back().mse, r.history.front().mse);
    }
}

TEST(Icp, PointToPlaneConvergesFasterThanPointToPoint) {
    const Problem p = make_problem();
    const KdTree tree(p.target);
    const IcpCriteria crit{.max_iterations = 200,
                           .translation_threshold = 1e-7,
                           .rotation_threshold = 1e-7,
                           .relative_mse = 0.0};
    const auto a =
        icp(p.source, p.target, tree, {.method = IcpMethod::kPointToPoint, .criteria = crit});
    const auto b =
        icp(p.source, p.target, tree, {.method = IcpMethod::kPointToPlane, .criteria = crit});
    EXPECT_TRUE(a.converged && b.converged);
    EXPECT_LT(b.iterations, a.iterations);
}

TEST(Icp, IdenticalForOneAndTwoThreads) {
    const Problem p = make_problem(5000);
    const KdTree tree(p.target);
    for (IcpMethod method : {IcpMethod::kPointToPoint, IcpMethod::kPointToPlane}) {
        const auto a = icp(p.source, p.target, tree, {.method = method, .threads = 1});
        const auto b = icp(p.source, p.target, tree, {.method = method, .threads = 2});
        EXPECT_EQ(a.T_target_source.matrix(), b.T_target_source.matrix());
        EXPECT_EQ(a.iterations, b.iterations);
        EXPECT_EQ(a.inlier_rmse, b.inlier_rmse);
        const auto c = icp(
            p.source, p.target, tree,
            {.method = method, .rejectors = {RejectTrimmed{.overlap_ratio = 0.9f}}, .threads = 1});
        const auto d = icp(
            p.source, p.target, tree,
            {.method = method, .rejectors = {RejectTrimmed{.overlap_ratio = 0.9f}}, .threads = 2});
        EXPECT_EQ(c.T_target_source.matrix(), d.T_target_source.matrix());
    }
}

/// The warm-started searches (previous match's neighbour list, voxel grid, bounded tree search)
/// find exactly the nearest neighbours a cold search finds: N iterations in one call give the
/// same pose, bit for bit, as N one-iteration calls (each starting cold). The source is an
/// independent sampling with outliers, so every path (list certified or not, grid, tree, no
/// match) is taken.
TEST(Icp, PreparedTargetGivesTheSameResultForManyStarts) {
    // One IcpTarget shared by runs from several starts (as the local pipeline's hypotheses)
    // gives bit for bit what icp() gives with the plain tree; a tree over another cloud is
    // refused.
    const Problem p = make_problem();
    const KdTree tree(p.target);
    const IcpTarget target(p.target, tree);
    for (const IcpMethod method : {IcpMethod::kPointToPoint, IcpMethod::kPointToPlane}) {
        for (int k = 0; k < 4; ++k) {
            Isometry3d start = Isometry3d::Identity();
            start.linear() = Eigen::AngleAxisd(0.03 * k, Eigen::Vector3d(0, 1, 1).normalized())
                                 .toRotationMatrix();
            start.translation() = Eigen::Vector3d(0.004 * k, 0.0, -0.002 * k);
            const IcpParams params{.method = method, .max_correspondence_distance = 0.03f};
            const IcpResult plain = icp(p.source, p.target, tree, params, start);
            const IcpResult shared = icp(p.source, target, params, start);
            EXPECT_TRUE(plain.T_target_source.matrix() == shared.T_target_source.matrix())
                << to_string(method) << " start " << k;
            EXPECT_EQ(plain.iterations, shared.iterations);
            EXPECT_EQ(plain.inliers, shared.inliers);
            EXPECT_EQ(plain.inlier_rmse, shared.inlier_rmse);
        }
    }
    PointCloud few;
    few.positions.assign(p.source.positions.begin(), p.source.positions.begin() + 10);
    few.width = 10;
    const KdTree other(few);
    EXPECT_THROW((void)IcpTarget(p.target, other), InvalidArgument);
}

TEST(Icp, WarmStartedSearchesMatchColdSearches) {
    const PointCloud target = bumpy_blob(4000, 1);
    PointCloud source = transform_cloud(bumpy_blob(3000, 2), offset_pose().inverse().cast<float>());
    std::mt19937 rng(5);
    std::uniform_real_distribution<float> u(-0.2f, 0.2f);
    for (int i = 0; i < 200; ++i) {
        source.positions.emplace_back(u(rng), u(rng), u(rng));
        source.normals.emplace_back(0.0f, 0.0f, 1.0f);
    }
    const KdTree tree(target);
    constexpr int kIterations = 15;
    const IcpCriteria off{.max_iterations = kIterations,
                          .translation_threshold = 0.0,
                          .rotation_threshold = 0.0,
                          .relative_mse = 0.0,
                          .absolute_mse = 0.0};
    for (IcpMethod method : {IcpMethod::kPointToPoint, IcpMethod::kPointToPlane}) {
        for (int threads : {1, 2}) {
            const IcpParams params{.method = method,
                                   .max_correspondence_distance = 0.03f,
                                   .criteria = off,
                                   .threads = threads};
            const IcpResult warm = icp(source, target, tree, params);
            ASSERT_EQ(warm.iterations, kIterations);
            IcpParams one = params;
            one.criteria.max_iterations = 1;
            Isometry3d T = Isometry3d::Identity();
            IcpResult cold;
            for (int k = 0; k < kIterations; ++k) {
                cold = icp(source, target, tree, one, T);
                T = cold.T_target_source;
            }
            EXPECT_EQ(warm.T_target_source.matrix(), T.matrix())
                << to_string(method) << " threads " << threads;
            EXPECT_EQ(warm.inlier_rmse, cold.inlier_rmse);
            EXPECT_EQ(warm.inliers, cold.inliers);
            EXPECT_LT(warm.fitness, 1.0);  // the outliers have no match
        }
    }
}

TEST(Icp, StoppingCriteriaAreReported) {
    const Problem p = make_problem();
    const KdTree tree(p.target);
    const auto one = icp(p.source, p.target, tree, {.criteria = {.max_iterations = 1}});
    EXPECT_EQ(one.stop, IcpStop::kMaxIterations);
    EXPECT_FALSE(one.converged);
    EXPECT_EQ(one.iterations, 1);
    // Started at the answer: the first increment is (numerically) zero.
    const auto at = icp(p.source, p.target, tree,
                        {.criteria = {.translation_threshold = 1e-5, .rotation_threshold = 1e-5}},
                        p.T_target_source);
    EXPECT_EQ(at.stop, IcpStop::kAbsoluteTransform);
    EXPECT_TRUE(at.converged);
    EXPECT_EQ(at.iterations, 1);
    // MSE criteria only, on noisy data (the MSE levels off at the noise).
    PointCloud noisy = p.source;
    std::mt19937 rng(5);
    std::normal_distribution<float> noise(0.0f, 0.001f);
    for (auto& q : noisy.positions) q += Eigen::Vector3f(noise(rng), noise(rng), noise(rng));
    const auto mse = icp(noisy, p.target, tree,
                         {.criteria = {.max_iterations = 500,
                                       .translation_threshold = 0.0,
                                       .rotation_threshold = 0.0,
                                       .relative_mse = 1e-3,
                                       .absolute_mse = 0.0}});
    EXPECT_EQ(mse.stop, IcpStop::kRelativeMse);
    const auto abs_mse = icp(p.source, p.target, tree,
                             {.criteria = {.max_iterations = 500,
                                           .translation_threshold = 0.0,
                                           .rotation_threshold = 0.0,
                                           .relative_mse = 0.0,
                                           .absolute_mse = 1e-8}});
    EXPECT_EQ(abs_mse.stop, IcpStop::kAbsoluteMse);
    // Similar iterations: the same criterion must hold 3 more times.
    const auto similar = icp(noisy, p.target, tree,
                             {.criteria = {.max_iterations = 500,
                                           .translation_threshold = 0.0,
                                           .rotation_threshold = 0.0,
                                           .max_similar_iterations = 3,
                                           .relative_mse = 1e-3,
                                           .absolute_mse = 0.0}});
    EXPECT_EQ(similar.stop, IcpStop::kRelativeMse);
    EXPECT_EQ(similar.iterations, mse.iterations + 3);
    const auto relative = icp(p.source, p.target, tree,
                              {.criteria = {.max_iterations = 500,
                                            .translation_threshold = 0.0,
                                            .rotation_threshold = 0.0,
                                            .relative_transform_threshold = 1e-3,
                                            .relative_mse = 0.0,
                                            .absolute_mse = 0.0}});
    EXPECT_EQ(relative.stop, IcpStop::kRelativeTransform);
    EXPECT_EQ(to_string(IcpStop::kRelativeMse), "relative-mse");
}

/// Open3D's rule: stop before the step once fitness and RMSE of the correspondences changed by
/// less than the thresholds; the same pose as running exactly that many iterations, and the
/// rule did not hold at any earlier iteration (checked on the history).
TEST(Icp, FitnessAndRmseCriterionStopsLikeOpen3d) {
    PointCloud source = make_problem().source;
    const Problem p = make_problem();
    std::mt19937 rng(9);
    std::normal_distribution<float> noise(0.0f, 0.001f);
    for (auto& q : source.positions) q += Eigen::Vector3f(noise(rng), noise(rng), noise(rng));
    const KdTree tree(p.target);
    const double kFitness = 1e-6;
    const double kRmse = 1e-6;
    const IcpCriteria only{.max_iterations = 200,
                           .translation_threshold = 0.0,
                           .rotation_threshold = 0.0,
                           .relative_mse = 0.0,
                           .absolute_mse = 0.0,
                           .relative_fitness = kFitness,
                           .relative_rmse = kRmse};
    for (IcpMethod method : {IcpMethod::kPointToPoint, IcpMethod::kPointToPlane}) {
        const auto r =
            icp(source, p.target, tree,
                {.method = method, .max_correspondence_distance = 0.02f, .criteria = only});
        EXPECT_EQ(r.stop, IcpStop::kFitnessAndRmse) << to_string(method);
        EXPECT_TRUE(r.converged);
        ASSERT_GE(r.iterations, 2);
        ASSERT_EQ(static_cast<int>(r.history.size()), r.iterations);
        const double n = static_cast<double>(source.size());
        for (std::size_t j = 1; j < r.history.size(); ++j) {
            const double df =
                std::abs(r.history[j].correspondences - r.history[j - 1].correspondences) / n;
            const double dr =
                std::abs(std::sqrt(r.history[j].mse) - std::sqrt(r.history[j - 1].mse));
            EXPECT_FALSE(df < kFitness && dr < kRmse) << to_string(method) << " iteration " << j;
        }
        IcpCriteria fixed = only;
        fixed.relative_fitness = 0.0;  // off: runs to max_iterations
        fixed.max_iterations = r.iterations;
        const auto same =
            icp(source, p.target, tree,
                {.method = method, .max_correspondence_distance = 0.02f, .criteria = fixed});
        EXPECT_EQ(same.stop, IcpStop::kMaxIterations);
        EXPECT_EQ(same.T_target_source.matrix(), r.T_target_source.matrix());
        // One more iteration records the correspondences at the final pose: the rule holds.
        fixed.max_iterations = r.iterations + 1;
        const auto more =
            icp(source, p.target, tree,
                {.method = method, .max_correspondence_distance = 0.02f, .criteria = fixed});
        const auto k = static_cast<std::size_t>(r.iterations);
        ASSERT_EQ(more.history.size(), k + 1);
        EXPECT_LT(
            std::abs(more.history[k].correspondences - more.history[k - 1].correspondences) / n,
            kFitness);
        EXPECT_LT(std::abs(std::sqrt(more.history[k].mse) - std::sqrt(more.history[k - 1].mse)),
                  kRmse);
    }
    EXPECT_EQ(to_string(IcpStop::kFitnessAndRmse), "fitness-and-rmse");
}

TEST(Icp, DegenerateAndEmptyInputNeverReturnNaN) {
    const Problem p = make_problem(500);
    const KdTree tree(p.target);
    const PointCloud empty;
    const auto e = icp(empty, p.target, tree);
    EXPECT_EQ(e.stop, IcpStop::kTooFewCorrespondences);
    EXPECT_FALSE(e.converged);
    EXPECT_TRUE(e.T_target_source.matrix().isIdentity());
    EXPECT_EQ(e.fitness, 0.0);
    // Empty target (and its empty tree), both methods: nothing to match.
    const KdTree empty_tree(empty);
    for (IcpMethod method : {IcpMethod::kPointToPoint, IcpMethod::kPointToPlane}) {
        const auto t = icp(p.source, empty, empty_tree, {.method = method});
        EXPECT_EQ(t.stop, IcpStop::kTooFewCorrespondences) << to_string(method);
        EXPECT_FALSE(t.converged);
        EXPECT_TRUE(t.T_target_source.matrix().isIdentity());
        EXPECT_EQ(t.fitness, 0.0);
    }
    // Far away: no correspondence within the distance.
    const auto far =
        icp(p.source, p.target, tree, {}, Isometry3d(Eigen::Translation3d(10.0, 0.0, 0.0)));
    EXPECT_EQ(far.stop, IcpStop::kTooFewCorrespondences);
    EXPECT_TRUE(far.T_target_source.matrix().allFinite());
    // Collinear clouds.
    PointCloud line;
    for (int i = 0; i < 50; ++i)
        line.positions.emplace_back(0.01f * static_cast<float>(i), 0.0f, 0.0f);
    line.width = 50;
    const KdTree line_tree(line);
    const auto l = icp(line, line, line_tree);
    EXPECT_EQ(l.stop, IcpStop::kDegenerate);
    EXPECT_FALSE(l.converged);
    EXPECT_TRUE(l.T_target_source.matrix().allFinite());
    // NaN source points are ignored.
    PointCloud with_nan = p.source;
    with_nan.positions[3] = Eigen::Vector3f::Constant(std::numeric_limits<float>::quiet_NaN());
    const auto n = icp(with_nan, p.target, tree, {.criteria = {.max_iterations = 100}});
    EXPECT_TRUE(n.converged);
    EXPECT_TRUE(n.T_target_source.matrix().allFinite());
}

TEST(Icp, InvalidParametersThrow) {
    const Problem p = make_problem(300);
    const KdTree tree(p.target);
    EXPECT_THROW((void)icp(p.source, p.target, tree, {.max_correspondence_distance = 0.0f}),
                 InvalidArgument);
    EXPECT_THROW((void)icp(p.source, p.target, tree, {.criteria = {.max_iterations = 0}}),
                 InvalidArgument);
    PointCloud no_normals = p.target;
    no_normals.normals.clear();
    const KdTree t2(no_normals);
    EXPECT_THROW((void)icp(p.source, no_normals, t2, {.method = IcpMethod::kPointToPlane}),
                 InvalidArgument);
    const KdTree wrong(p.source);
    PointCloud smaller = p.target;
    smaller.resize(10);
    EXPECT_THROW((void)icp(p.source, smaller, tree), InvalidArgument);
    Isometry3d bad = Isometry3d::Identity();
    bad(0, 3) = std::numeric_limits<double>::quiet_NaN();
    EXPECT_THROW((void)icp(p.source, p.target, tree, {}, bad), InvalidArgument);
}

TEST(Icp, RejectorsReciprocalAndTwoStage) {
    Problem p = make_problem();
    // Outliers in the source.
    std::mt19937 rng(3);
    std::uniform_real_distribution<float> u(-0.2f, 0.2f);
    for (int i = 0; i < 200; ++i) {
        p.source.positions.emplace_back(u(rng), u(rng), u(rng));
        p.source.normals.emplace_back(0.0f, 0.0f, 1.0f);
        p.source.curvatures.push_back(0.0f);
    }
    p.source.width = static_cast<uint32_t>(p.source.size());
    const KdTree tree(p.target);
    const IcpCriteria crit{.max_iterations = 100};
    for (const std::vector<CorrespondenceRejector>& rejectors :
         std::vector<std::vector<CorrespondenceRejector>>{
             {RejectByMedianDistance{.factor = 3.0}},
             {RejectOneToOne{}, RejectTrimmed{.overlap_ratio = 0.9f}},
             {RejectByDistance{.max_distance = 0.03f},
              RejectByNormalCompatibility{.min_cosine = 0.5}},
             {RejectSampleConsensus{.inlier_threshold = 0.02f, .max_iterations = 200}}}) {
        const auto r = icp(p.source, p.target, tree, {.criteria = crit, .rejectors = rejectors});
        EXPECT_LT(pose_error(r.T_target_source, p.T_target_source), 2e-3) << rejectors.size();
    }
    const auto rec = icp(p.source, p.target, tree, {.criteria = crit, .reciprocal = true});
    EXPECT_LT(pose_error(rec.T_target_source, p.T_target_source), 1e-3);
    const auto two =
        icp_two_stage(p.source, p.target, tree,
                      {.coarse = {.max_correspondence_distance = 0.05f, .criteria = crit},
                       .fine = {.max_correspondence_distance = 0.005f, .criteria = crit}});
    EXPECT_LT(pose_error(two.T_target_source, p.T_target_source), 1e-3);
    EXPECT_EQ(static_cast<int>(two.history.size()), two.iterations);
    const auto q = evaluate_alignment(p.source, tree, p.T_target_source, 0.001f);
    EXPECT_NEAR(q.fitness, 3000.0 / 3200.0, 0.01);
}

}  // namespace
}  // namespace pointkit
