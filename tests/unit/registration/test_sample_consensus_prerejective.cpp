// SPDX-License-Identifier: BSD-3-Clause
#include <cmath>
#include <random>

#include <gtest/gtest.h>

#include "pointkit/core/error.hpp"
#include "pointkit/core/transforms.hpp"
#include "pointkit/registration/feature_matching.hpp"
#include "pointkit/registration/sample_consensus_prerejective.hpp"
#include "registration_synthetic.hpp"

namespace pointkit {
namespace {

using testing::bumpy_surface;
using testing::normals_and_fpfh;
using testing::random_motion;

/// Target: the bumpy surface. Source: a moved, shuffled copy (optionally cropped) with its own
/// normals and features, so matching the features is the whole problem.
struct Scene {
    PointCloud target;
    Descriptors target_features;
    PointCloud source;
    Descriptors source_features;
    Isometry3f T_target_source;
};

Scene make_scene(uint32_t seed, float crop_x = -1.0f) {
    Scene s;
    s.target = bumpy_surface();
    const Eigen::Vector3f view(0.0f, 0.0f, 1.0f);
    s.target_features = normals_and_fpfh(s.target, view);
    const Isometry3f T_source_target = random_motion(seed);
    s.T_target_source = T_source_target.inverse();
    PointCloud base = bumpy_surface();
    Indices keep;
    for (std::size_t i = 0; i < base.size(); ++i)
        if (base.positions[i].x() >= crop_x) keep.push_back(static_cast<int>(i));
    std::mt19937 rng(seed);
    std::shuffle(keep.begin(), keep.end(), rng);
    s.source = transform_cloud(select(base, keep), T_source_target);
    s.source_features = normals_and_fpfh(s.source, T_source_target * view);
    return s;
}

PrerejectiveParams default_params() {
    return {
        .max_correspondence_distance = 0.001f, .max_iterations = 1000, .inlier_fraction = 0.25f};
}

TEST(SampleConsensusPrerejective, RecoversARandomRigidMotion) {
    for (uint32_t seed : {1U, 2U, 3U}) {
        const Scene s = make_scene(seed);
        const KdTree tree(s.target);
        const PrerejectiveResult r = sample_consensus_prerejective(
            s.source, s.source_features, s.target, s.target_features, tree, default_params());
        ASSERT_TRUE(r.converged) << "seed " << seed;
        const PoseDifference d =
            pose_difference(r.T_target_source.cast<double>(), s.T_target_source.cast<double>());
        EXPECT_LT(d.angle, 1e-4) << "seed " << seed;
        EXPECT_LT(d.translation, 1e-5) << "seed " << seed;
        EXPECT_GT(r.fitness, 0.99f);
        EXPECT_LT(r.inlier_mse, 1e-10f);
        EXPECT_EQ(r.candidates, s.source.size());
        EXPECT_EQ(r.inliers.size(),
                  static_cast<std::size_t>(std::lround(r.fitness * r.candidates)));
        EXPECT_TRUE(std::is_sorted(r.inliers.begin(), r.inliers.end()));
        EXPECT_EQ(r.iterations, 1000);
        EXPECT_GT(r.prerejected, 0);
        ASSERT_EQ(r.sample.size(), 3U);
        ASSERT_EQ(r.sample_matches.size(), 3U);
    }
}

TEST(SampleConsensusPrerejective, PartialOverlap) {
    const Scene s = make_scene(5, 0.0f);  // the source is half of the target
    const KdTree tree(s.target);
    const PrerejectiveResult r = sample_consensus_prerejective(
        s.source, s.source_features, s.target, s.target_features, tree, default_params());
    ASSERT_TRUE(r.converged);
    const PoseDifference d =
        pose_difference(r.T_target_source.cast<double>(), s.T_target_source.cast<double>());
    EXPECT_LT(d.angle, 1e-4);
    EXPECT_LT(d.translation, 1e-5);
}

TEST(SampleConsensusPrerejective, SameForAnyThreadCountAndDeterministic) {
    const Scene s = make_scene(4);
    const KdTree tree(s.target);
    PrerejectiveParams p = default_params();
    p.max_iterations = 500;
    p.threads = 1;
    const PrerejectiveResult a = sample_consensus_prerejective(
        s.source, s.source_features, s.target, s.target_features, tree, p);
    p.threads = 2;
    const PrerejectiveResult b = sample_consensus_prerejective(
        s.source, s.source_features, s.target, s.target_features, tree, p);
    const PrerejectiveResult c = sample_consensus_prerejective(
        s.source, s.source_features, s.target, s.target_features, tree, p);
    for (const PrerejectiveResult* r : {&b, &c}) {
        EXPECT_EQ(a.converged, r->converged);
        EXPECT_TRUE(a.T_target_source.matrix() == r->T_target_source.matrix());
        EXPECT_EQ(a.inliers, r->inliers);
        EXPECT_EQ(a.sample, r->sample);
        EXPECT_EQ(a.prerejected, r->prerejected);
        EXPECT_EQ(a.inlier_mse, r->inlier_mse);
    }
    // Another seed draws other samples but finds the same pose.
    p.seed = 99;
    const PrerejectiveResult d = sample_consensus_prerejective(
        s.source, s.source_features, s.target, s.target_features, tree, p);
    ASSERT_TRUE(d.converged);
    EXPECT_NE(d.sample, a.sample);
    EXPECT_LT(
        pose_difference(d.T_target_source.cast<double>(), a.T_target_source.cast<double>()).angle,
        1e-4);
}

TEST(SampleConsensusPrerejective, NanPointsAndInvalidFeaturesAreNeverUsed) {
    Scene s = make_scene(6);
    // Poison a third of the source: NaN positions and NaN feature rows.
    std::size_t poisoned = 0;
    for (std::size_t i = 0; i < s.source.size(); i += 3) {
        if (i % 2 == 0) {
            s.source.positions[i] = Eigen::Vector3f::Constant(NAN);
        } else {
            s.source_features.set_invalid(i);
        }
        ++poisoned;
    }
    for (std::size_t i = 1; i < s.target.size(); i += 7) s.target_features.set_invalid(i);
    const KdTree tree(s.target);
    const PrerejectiveResult r = sample_consensus_prerejective(
        s.source, s.source_features, s.target, s.target_features, tree, default_params());
    ASSERT_TRUE(r.converged);
    EXPECT_EQ(r.candidates, s.source.size() - poisoned);
    EXPECT_LT(
        pose_difference(r.T_target_source.cast<double>(), s.T_target_source.cast<double>()).angle,
        1e-4);
    for (const int i : r.inliers) {
        EXPECT_TRUE(is_finite(s.source.positions[static_cast<std::size_t>(i)]));
        EXPECT_TRUE(s.source_features.is_valid(static_cast<std::size_t>(i)));
    }
    for (const int j : r.sample_matches)
        EXPECT_TRUE(s.target_features.is_valid(static_cast<std::size_t>(j)));
}

TEST(SampleConsensusPrerejective, UnreachableInlierFractionDoesNotConverge) {
    const Scene s = make_scene(7, 0.05f);  // a quarter of the target
    const KdTree tree(s.target);
    PrerejectiveParams p = default_params();
    p.max_iterations = 300;
    // The source covers only part of the target, but all source points can be inliers: ask for
    // more than the best possible fraction by crossing roles (target onto source).
    const KdTree source_tree(s.source);
    p.inlier_fraction = 0.9f;
    const PrerejectiveResult r = sample_consensus_prerejective(
        s.target, s.target_features, s.source, s.source_features, source_tree, p);
    EXPECT_FALSE(r.converged);
    EXPECT_TRUE(r.T_target_source.matrix().isIdentity());
    EXPECT_TRUE(r.inliers.empty());
}

TEST(SampleConsensusPrerejective, TooFewPointsAndEmptyClouds) {
    const Scene s = make_scene(8);
    const KdTree tree(s.target);
    PointCloud two = select(s.source, {0, 1});
    Descriptors two_f("fpfh", s.source_features.dim, 2);
    std::copy_n(s.source_features.data.begin(), 2 * s.source_features.dim, two_f.data.begin());
    const PrerejectiveResult r = sample_consensus_prerejective(
        two, two_f, s.target, s.target_features, tree, default_params());
    EXPECT_FALSE(r.converged);
    EXPECT_EQ(r.candidates, 2U);
    const PointCloud empty;
    const KdTree empty_tree(empty);
    const Descriptors none("fpfh", s.source_features.dim, 0);
    EXPECT_FALSE(sample_consensus_prerejective(empty, none, s.target, s.target_features, tree,
                                               default_params())
                     .converged);
    EXPECT_FALSE(sample_consensus_prerejective(s.source, s.source_features, empty, none, empty_tree,
                                               default_params())
                     .converged);
}

TEST(SampleConsensusPrerejective, RejectsBadParameters) {
    const Scene s = make_scene(9);
    const KdTree tree(s.target);
    const auto run = [&](PrerejectiveParams p) {
        return sample_consensus_prerejective(s.source, s.source_features, s.target,
                                             s.target_features, tree, p);
    };
    EXPECT_THROW((void)run({.max_correspondence_distance = 0.0f}), InvalidArgument);
    EXPECT_THROW((void)run({.max_correspondence_distance = NAN}), InvalidArgument);
    EXPECT_THROW((void)run({.max_iterations = 0}), InvalidArgument);
    EXPECT_THROW((void)run({.correspondence_randomness = 0}), InvalidArgument);
    EXPECT_THROW((void)run({.similarity_threshold = 1.0f}), InvalidArgument);
    EXPECT_THROW((void)run({.inlier_fraction = 1.5f}), InvalidArgument);
    EXPECT_THROW((void)run({.samples = 2}), InvalidArgument);
    const Descriptors wrong_rows("fpfh", 33, 5);
    EXPECT_THROW((void)sample_consensus_prerejective(s.source, wrong_rows, s.target,
                                                     s.target_features, tree, default_params()),
                 InvalidArgument);
    const KdTree small_tree(select(s.target, {0, 1, 2}));  // not over the target
    EXPECT_THROW((void)sample_consensus_prerejective(s.source, s.source_features, s.target,
                                                     s.target_features, small_tree),
                 InvalidArgument);
}

TEST(FeatureMatching, MatchesBruteForce) {
    std::mt19937 rng(3);
    std::uniform_real_distribution<float> u(0.0f, 1.0f);
    Descriptors ref("test", 9, 700);
    Descriptors qry("test", 9, 120);
    for (auto& v : ref.data) v = std::round(u(rng) * 8.0f);  // many exact ties
    for (auto& v : qry.data) v = std::round(u(rng) * 8.0f);
    ref.set_invalid(5);
    qry.set_invalid(7);
    for (int threads : {1, 2}) {
        const FeatureMatches m = match_features(qry, ref, 4, threads);
        ASSERT_EQ(m.num_queries(), 120U);
        for (std::size_t q = 0; q < qry.rows(); ++q) {
            if (!qry.is_valid(q)) {
                for (int j : m.neighbors(q)) EXPECT_EQ(j, -1);
                continue;
            }
            std::vector<std::pair<float, int>> all;
            for (std::size_t r = 0; r < ref.rows(); ++r) {
                if (!ref.is_valid(r)) continue;
                float d = 0.0f;
                for (int c = 0; c < 9; ++c) {
                    const float diff = qry.row(q)[static_cast<std::size_t>(c)] -
                                       ref.row(r)[static_cast<std::size_t>(c)];
                    d += diff * diff;
                }
                all.emplace_back(d, static_cast<int>(r));
            }
            std::sort(all.begin(), all.end());
            for (int j = 0; j < 4; ++j) {
                EXPECT_EQ(m.neighbors(q)[static_cast<std::size_t>(j)],
                          all[static_cast<std::size_t>(j)].second)
                    << "query " << q << " rank " << j;
                EXPECT_EQ(m.distances(q)[static_cast<std::size_t>(j)],
                          all[static_cast<std::size_t>(j)].first);
            }
        }
    }
    // More neighbours asked than there are valid rows.
    Descriptors small("test", 9, 2);
    small.set_invalid(1);
    const FeatureMatches m = match_features(qry, small, 3);
    EXPECT_EQ(m.neighbors(0)[0], 0);
    EXPECT_EQ(m.neighbors(0)[1], -1);
    EXPECT_TRUE(std::isinf(m.distances(0)[2]));
    EXPECT_THROW((void)match_features(qry, ref, 0), InvalidArgument);
    EXPECT_THROW((void)match_features(qry, Descriptors("x", 3, 4)), InvalidArgument);
}

}  // namespace
}  // namespace pointkit
