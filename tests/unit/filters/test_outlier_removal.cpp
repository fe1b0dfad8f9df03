// SPDX-License-Identifier: BSD-3-Clause
// Statistical and radius outlier removal on a plane with planted outliers.

#include <algorithm>
#include <cmath>
#include <limits>
#include <random>

#include <gtest/gtest.h>

#include "pointkit/core/error.hpp"
#include "pointkit/filters/radius_outlier_removal.hpp"
#include "pointkit/filters/statistical_outlier_removal.hpp"

namespace pointkit {
namespace {

constexpr float kNaN = std::numeric_limits<float>::quiet_NaN();
constexpr int kGrid = 60;  // 60 x 60 plane points, 1 cm apart
constexpr float kSpacing = 0.01f;

// A jittered plane z = 0 plus `outliers` points 20-40 cm above it, and two NaN points.
PointCloud plane_with_outliers(int outliers, Indices& planted) {
    std::mt19937 rng(11);
    std::uniform_real_distribution<float> jitter(-0.001f, 0.001f);
    std::uniform_real_distribution<float> xy(0.0f, kGrid * kSpacing);
    std::uniform_real_distribution<float> z(0.2f, 0.4f);
    PointCloud c;
    for (int i = 0; i < kGrid; ++i)
        for (int j = 0; j < kGrid; ++j)
            c.positions.emplace_back(i * kSpacing + jitter(rng), j * kSpacing + jitter(rng),
                                     jitter(rng));
    c.positions.push_back(Eigen::Vector3f::Constant(kNaN));
    for (int k = 0; k < outliers; ++k) {
        planted.push_back(static_cast<int>(c.size()));
        c.positions.emplace_back(xy(rng), xy(rng), z(rng));
    }
    c.positions.push_back(Eigen::Vector3f::Constant(kNaN));
    c.width = static_cast<uint32_t>(c.size());
    return c;
}

TEST(StatisticalOutlierRemoval, RemovesPlantedOutliers) {
    Indices planted;
    const PointCloud c = plane_with_outliers(20, planted);
    const OutlierResult r = statistical_outlier_removal(c, {.k = 20, .stddev_mul = 1.0});
    EXPECT_EQ(r.invalid, 2u);
    EXPECT_EQ(r.kept.size() + r.removed.size(), c.size() - 2);
    for (int p : planted)
        EXPECT_TRUE(std::binary_search(r.removed.begin(), r.removed.end(), p)) << p;
    // Only outliers: plane points all have mean distance ~1.3 cm, far below the threshold.
    EXPECT_EQ(r.removed, planted);
    EXPECT_GT(r.threshold, r.mean_distance);
    EXPECT_TRUE(std::is_sorted(r.kept.begin(), r.kept.end()));
    // Negative mode swaps the lists.
    const OutlierResult n =
        statistical_outlier_removal(c, {.k = 20, .stddev_mul = 1.0, .negative = true});
    EXPECT_EQ(n.kept, r.removed);
    EXPECT_EQ(n.removed, r.kept);
}

TEST(StatisticalOutlierRemoval, MatchesDefinitionByBruteForce) {
    Indices planted;
    const PointCloud c = plane_with_outliers(5, planted);
    const int k = 8;
    const KdTree tree(c);
    const OutlierResult r = statistical_outlier_removal(c, tree, {.k = k, .stddev_mul = 0.5});
    // Brute-force mean distances to the k nearest others.
    std::vector<double> d;
    std::vector<int> ids;
    for (std::size_t i = 0; i < c.size(); ++i) {
        if (!is_finite(c.positions[i])) continue;
        std::vector<double> all;
        for (std::size_t j = 0; j < c.size(); ++j)
            if (j != i && is_finite(c.positions[j]))
                all.push_back((c.positions[i] - c.positions[j]).cast<double>().norm());
        std::partial_sort(all.begin(), all.begin() + k, all.end());
        double s = 0;
        for (int m = 0; m < k; ++m) s += all[static_cast<std::size_t>(m)];
        d.push_back(s / k);
        ids.push_back(static_cast<int>(i));
    }
    double mean = 0;
    for (double v : d) mean += v;
    mean /= static_cast<double>(d.size());
    double var = 0;
    for (double v : d) var += (v - mean) * (v - mean);
    var /= static_cast<double>(d.size() - 1);
    const double thr = mean + 0.5 * std::sqrt(var);
    EXPECT_NEAR(r.threshold, thr, 1e-6);
    Indices kept;
    for (std::size_t m = 0; m < d.size(); ++m)
        if (d[m] <= thr) kept.push_back(ids[m]);
    EXPECT_EQ(r.kept, kept);
}

TEST(StatisticalOutlierRemoval, IdenticalForOneAndTwoThreads) {
    Indices planted;
    const PointCloud c = plane_with_outliers(50, planted);
    const KdTree tree(c);
    const auto a = statistical_outlier_removal(c, tree, {.k = 30, .threads = 1});
    const auto b = statistical_outlier_removal(c, tree, {.k = 30, .threads = 2});
    EXPECT_EQ(a.kept, b.kept);
    EXPECT_EQ(a.threshold, b.threshold);
}

TEST(StatisticalOutlierRemoval, Errors) {
    Indices planted;
    const PointCloud c = plane_with_outliers(1, planted);
    EXPECT_THROW((void)statistical_outlier_removal(c, {.k = 0}), InvalidArgument);
    EXPECT_THROW((void)statistical_outlier_removal(PointCloud{}, {}), InvalidArgument);
    PointCloud nan;
    nan.positions.assign(10, Eigen::Vector3f::Constant(kNaN));
    nan.width = 10;
    EXPECT_THROW((void)statistical_outlier_removal(nan, {.k = 1}), InvalidArgument);
    const PointCloud other = plane_with_outliers(3, planted);
    const KdTree tree(other);
    EXPECT_THROW((void)statistical_outlier_removal(c, tree, {}), InvalidArgument);
}

TEST(RadiusOutlierRemoval, CountsOthersWithinRadius) {
    // Points at x = 0, 0.1, 0.2 and a lone point at x = 5.
    PointCloud c;
    c.positions = {
        {0, 0, 0}, {0.1f, 0, 0}, {0.2f, 0, 0}, {5, 0, 0}, Eigen::Vector3f::Constant(kNaN)};
    c.width = 5;
    // Radius 0.15: the middle point has 2 others, the ends 1, the lone point 0.
    auto r = radius_outlier_removal(c, {.radius = 0.15f, .min_neighbors = 2});
    EXPECT_EQ(r.kept, (Indices{1}));
    EXPECT_EQ(r.removed, (Indices{0, 2, 3}));
    EXPECT_EQ(r.invalid, 1u);
    r = radius_outlier_removal(c, {.radius = 0.15f, .min_neighbors = 1});
    EXPECT_EQ(r.kept, (Indices{0, 1, 2}));
    r = radius_outlier_removal(c, {.radius = 0.15f, .min_neighbors = 0});
    EXPECT_EQ(r.kept.size(), 4u);
    r = radius_outlier_removal(c, {.radius = 0.15f, .min_neighbors = 1, .negative = true});
    EXPECT_EQ(r.kept, (Indices{3}));
    EXPECT_THROW((void)radius_outlier_removal(c, {.radius = 0.0f}), InvalidArgument);
    EXPECT_THROW((void)radius_outlier_removal(c, {.min_neighbors = -1}), InvalidArgument);
    EXPECT_TRUE(radius_outlier_removal(PointCloud{}, {}).kept.empty());
}

TEST(RadiusOutlierRemoval, PlantedOutliersAndThreads) {
    Indices planted;
    const PointCloud c = plane_with_outliers(20, planted);
    const KdTree tree(c);
    const auto a =
        radius_outlier_removal(c, tree, {.radius = 0.03f, .min_neighbors = 5, .threads = 1});
    const auto b =
        radius_outlier_removal(c, tree, {.radius = 0.03f, .min_neighbors = 5, .threads = 2});
    EXPECT_EQ(a.kept, b.kept);
    EXPECT_EQ(a.removed, planted);
}

}  // namespace
}  // namespace pointkit
