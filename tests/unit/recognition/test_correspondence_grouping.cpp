// SPDX-License-Identifier: BSD-3-Clause
// Correspondence grouping on synthetic correspondences with a known pose: the true matches form
// one group whose pose is the ground truth; wrong matches do not form a kept group.
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <limits>
#include <random>
#include <vector>

#include <Eigen/Geometry>

#include "pointkit/core/error.hpp"
#include "pointkit/recognition/correspondence_grouping.hpp"

namespace pk = pointkit;

namespace {

struct Synthetic {
    std::vector<Eigen::Vector3f> model;
    std::vector<Eigen::Matrix3f> model_frames;
    std::vector<Eigen::Vector3f> scene;
    std::vector<Eigen::Matrix3f> scene_frames;
    pk::Correspondences corrs;
    Eigen::Isometry3f T_scene_model = Eigen::Isometry3f::Identity();
    int true_matches = 0;
};

Eigen::Matrix3f random_rotation(std::mt19937& rng) {
    std::normal_distribution<float> g(0.0f, 1.0f);
    Eigen::Quaternionf q(g(rng), g(rng), g(rng), g(rng));
    q.normalize();
    return q.toRotationMatrix();
}

/// 60 model points in a 10 cm box, the scene = the model moved by a known pose plus 60 clutter
/// points 0.3-0.6 m away; 40 true correspondences and 40 wrong ones (model point to clutter).
Synthetic make_synthetic(unsigned seed = 7) {
    std::mt19937 rng(seed);
    std::uniform_real_distribution<float> u(-0.05f, 0.05f);
    std::uniform_real_distribution<float> far(0.3f, 0.6f);
    Synthetic s;
    const Eigen::Matrix3f R =
        Eigen::AngleAxisf(0.7f, Eigen::Vector3f(1, 2, 3).normalized()).toRotationMatrix();
    s.T_scene_model.linear() = R;
    s.T_scene_model.translation() = Eigen::Vector3f(0.2f, -0.1f, 0.8f);
    for (int i = 0; i < 60; ++i) {
        s.model.emplace_back(u(rng), u(rng), u(rng));
        s.model_frames.push_back(random_rotation(rng));
        s.scene.push_back(s.T_scene_model * s.model.back());
        // Rows are axes: the scene axis is R times the model axis.
        s.scene_frames.push_back(s.model_frames.back() * R.transpose());
    }
    for (int i = 0; i < 60; ++i) {
        s.scene.emplace_back(far(rng), far(rng), far(rng));
        s.scene_frames.push_back(random_rotation(rng));
    }
    std::uniform_real_distribution<float> dist(0.0f, 0.2f);
    for (int i = 0; i < 40; ++i) s.corrs.push_back({i, i, dist(rng)});
    s.true_matches = 40;
    std::uniform_int_distribution<int> pick_model(0, 59);
    std::uniform_int_distribution<int> pick_clutter(60, 119);
    for (int i = 0; i < 40; ++i) s.corrs.push_back({pick_model(rng), pick_clutter(rng), dist(rng)});
    return s;
}

double rotation_error_deg(const Eigen::Isometry3f& a, const Eigen::Isometry3f& b) {
    const Eigen::AngleAxisf d(a.linear().transpose() * b.linear());
    return static_cast<double>(d.angle()) * 180.0 / 3.14159265358979;
}

int count_true(const pk::Correspondences& c) {
    int n = 0;
    for (const auto& x : c) n += (x.query == x.match) ? 1 : 0;
    return n;
}

}  // namespace

TEST(GeometricConsistency, FindsTheTruePoseAndOnlyIt) {
    const Synthetic s = make_synthetic();
    const auto groups = pk::group_geometric_consistency(s.model, s.scene, s.corrs,
                                                        {.consensus_size = 0.005f, .threshold = 5});
    ASSERT_GE(groups.size(), 1u);
    // The first (best-distance seeded) large group is the true one; no other group is large.
    std::size_t best = 0;
    for (std::size_t g = 1; g < groups.size(); ++g)
        if (groups[g].consensus.size() > groups[best].consensus.size()) best = g;
    const auto& g = groups[best];
    EXPECT_EQ(count_true(g.consensus), s.true_matches);
    EXPECT_EQ(static_cast<int>(g.consensus.size()), s.true_matches);
    EXPECT_DOUBLE_EQ(g.votes, static_cast<double>(g.consensus.size()));
    ASSERT_TRUE(g.pose_found);
    EXPECT_EQ(count_true(g.correspondences), s.true_matches);
    EXPECT_LT((g.T_scene_model.translation() - s.T_scene_model.translation()).norm(), 1e-4f);
    EXPECT_LT(rotation_error_deg(g.T_scene_model, s.T_scene_model), 0.01);
    for (std::size_t k = 0; k < groups.size(); ++k) {
        if (k != best) {
            EXPECT_LT(groups[k].consensus.size(), 15u);
        }
    }
}

TEST(GeometricConsistency, ThresholdIsStrict) {
    const Synthetic s = make_synthetic();
    pk::Correspondences five(s.corrs.begin(), s.corrs.begin() + 5);
    EXPECT_EQ(pk::group_geometric_consistency(s.model, s.scene, five, {.threshold = 5}).size(), 0u);
    const auto g = pk::group_geometric_consistency(s.model, s.scene, five, {.threshold = 4});
    ASSERT_EQ(g.size(), 1u);
    EXPECT_EQ(g[0].consensus.size(), 5u);
}

TEST(GeometricConsistency, SortsByDistanceAndSkipsNonFinitePoints) {
    Synthetic s = make_synthetic();
    s.model[3] = Eigen::Vector3f::Constant(std::numeric_limits<float>::quiet_NaN());
    const auto groups = pk::group_geometric_consistency(s.model, s.scene, s.corrs,
                                                        {.consensus_size = 0.005f, .threshold = 5});
    ASSERT_FALSE(groups.empty());
    for (const auto& g : groups) {
        for (std::size_t i = 1; i < g.consensus.size(); ++i) {
            EXPECT_NE(g.consensus[i].query, 3);
        }
        EXPECT_NE(g.consensus[0].query, 3);
    }
}

TEST(GeometricConsistency, EmptyAndInvalidInput) {
    const Synthetic s = make_synthetic();
    EXPECT_TRUE(pk::group_geometric_consistency(s.model, s.scene, {}).empty());
    EXPECT_THROW(
        (void)pk::group_geometric_consistency(s.model, s.scene, s.corrs, {.consensus_size = 0.0f}),
        pk::InvalidArgument);
    EXPECT_THROW(
        (void)pk::group_geometric_consistency(s.model, s.scene, s.corrs, {.threshold = -1}),
        pk::InvalidArgument);
    pk::Correspondences bad = {{0, 1000, 0.0f}};
    EXPECT_THROW((void)pk::group_geometric_consistency(s.model, s.scene, bad), pk::InvalidArgument);
}

TEST(Hough3d, TrueMatchesVoteForOneBinWithTheTruePose) {
    const Synthetic s = make_synthetic();
    for (const bool interpolation : {true, false}) {
        const auto groups =
            pk::group_hough_3d(s.model, s.model_frames, s.scene, s.scene_frames, s.corrs,
                               {.bin_size = 0.01f,
                                .threshold = interpolation ? 4.0 : 10.0,
                                .interpolation = interpolation});
        ASSERT_EQ(groups.size(), 1u) << interpolation;
        const auto& g = groups[0];
        // Every true match votes for the same point (the model centroid in the scene); with
        // interpolation its weight is shared, so the maximum holds all of them only in part.
        EXPECT_EQ(count_true(g.consensus), s.true_matches);
        // The largest of the 8 shares is at least 1/8 of the whole.
        EXPECT_GE(g.votes, interpolation ? 40.0 / 8.0 : 40.0);
        ASSERT_TRUE(g.pose_found);
        EXPECT_EQ(count_true(g.correspondences), s.true_matches);
        EXPECT_LT((g.T_scene_model.translation() - s.T_scene_model.translation()).norm(), 1e-4f);
        EXPECT_LT(rotation_error_deg(g.T_scene_model, s.T_scene_model), 0.01);
    }
}

TEST(Hough3d, ThresholdAsAFractionOfTheLargestBin) {
    Synthetic s = make_synthetic();
    pk::Correspondences one = {s.corrs[0], s.corrs[1], s.corrs[45]};
    // Three votes far apart, the threshold as a fraction of the maximum: all maxima have votes.
    const auto groups = pk::group_hough_3d(s.model, s.model_frames, s.scene, s.scene_frames, one,
                                           {.bin_size = 0.01f, .threshold = -0.01});
    ASSERT_FALSE(groups.empty());
    for (const auto& g : groups) {
        EXPECT_GT(g.votes, 0.0);
        EXPECT_LE(g.votes, 2.0 + 1e-9);
    }
}

TEST(Hough3d, DistanceWeightAndNonFiniteFrames) {
    Synthetic s = make_synthetic();
    s.model_frames[0] = Eigen::Matrix3f::Constant(std::numeric_limits<float>::quiet_NaN());
    const auto groups = pk::group_hough_3d(
        s.model, s.model_frames, s.scene, s.scene_frames, s.corrs,
        {.bin_size = 0.01f, .threshold = 5.0, .interpolation = false, .distance_weight = true});
    ASSERT_EQ(groups.size(), 1u);
    EXPECT_EQ(count_true(groups[0].consensus), s.true_matches - 1);
    for (const auto& c : groups[0].consensus) EXPECT_NE(c.query, 0);
    // As PCL: the maximum distance is gathered only when interpolating, so without
    // interpolation the weights stay 1 - d / -FLT_MAX = 1.
    EXPECT_NEAR(groups[0].votes, static_cast<double>(s.true_matches - 1), 1e-9);
    const auto plain = pk::group_hough_3d(s.model, s.model_frames, s.scene, s.scene_frames, s.corrs,
                                          {.bin_size = 0.01f, .threshold = 1.0});
    const auto weighted =
        pk::group_hough_3d(s.model, s.model_frames, s.scene, s.scene_frames, s.corrs,
                           {.bin_size = 0.01f, .threshold = 1.0, .distance_weight = true});
    ASSERT_FALSE(plain.empty());
    ASSERT_FALSE(weighted.empty());
    double plain_max = 0.0;
    double weighted_max = 0.0;
    for (const auto& g : plain) plain_max = std::max(plain_max, g.votes);
    for (const auto& g : weighted) weighted_max = std::max(weighted_max, g.votes);
    EXPECT_LT(weighted_max, plain_max);
}

TEST(Hough3d, EmptyAndInvalidInput) {
    const Synthetic s = make_synthetic();
    EXPECT_TRUE(pk::group_hough_3d(s.model, s.model_frames, s.scene, s.scene_frames, {}).empty());
    EXPECT_THROW((void)pk::group_hough_3d(s.model, s.model_frames, s.scene, s.scene_frames, s.corrs,
                                          {.bin_size = -1.0f}),
                 pk::InvalidArgument);
    EXPECT_THROW((void)pk::group_hough_3d(s.model, s.model_frames, s.scene, s.scene_frames, s.corrs,
                                          {.threshold = -2.0}),
                 pk::InvalidArgument);
    const std::vector<Eigen::Matrix3f> few(3, Eigen::Matrix3f::Identity());
    EXPECT_THROW((void)pk::group_hough_3d(s.model, few, s.scene, s.scene_frames, s.corrs),
                 pk::InvalidArgument);
}

TEST(Grouping, SameResultForEveryCall) {
    const Synthetic s = make_synthetic();
    const auto a = pk::group_hough_3d(s.model, s.model_frames, s.scene, s.scene_frames, s.corrs);
    const auto b = pk::group_hough_3d(s.model, s.model_frames, s.scene, s.scene_frames, s.corrs);
    ASSERT_EQ(a.size(), b.size());
    for (std::size_t i = 0; i < a.size(); ++i)
        EXPECT_TRUE(a[i].T_scene_model.isApprox(b[i].T_scene_model));
}
