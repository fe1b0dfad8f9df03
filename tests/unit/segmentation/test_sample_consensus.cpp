// SPDX-License-Identifier: BSD-3-Clause
#include <algorithm>
#include <cmath>
#include <limits>
#include <numbers>
#include <numeric>
#include <random>

#include <gtest/gtest.h>

#include "pointkit/core/error.hpp"
#include "pointkit/segmentation/sac_cylinder.hpp"
#include "pointkit/segmentation/sac_line.hpp"
#include "pointkit/segmentation/sac_plane.hpp"
#include "pointkit/segmentation/sac_sphere.hpp"
#include "synthetic.hpp"

namespace pointkit {
namespace {

using testing::add_cylinder;
using testing::add_line;
using testing::add_plane;
using testing::add_sphere;
using testing::add_uniform_outliers;
using testing::finish;

float angle_deg(const Eigen::Vector3f& a, const Eigen::Vector3f& b) {
    const float c = std::clamp(std::abs(a.normalized().dot(b.normalized())), 0.0f, 1.0f);
    return std::acos(c) * 180.0f / std::numbers::pi_v<float>;
}

PointCloud noisy_plane_scene(std::mt19937& rng, const Eigen::Vector3f& n, float d) {
    PointCloud cloud;
    add_plane(cloud, n, d, 3000, 1.0f, 0.002f, rng);
    add_uniform_outliers(cloud, 1000, 1.0f, rng);
    finish(cloud, rng);
    return cloud;
}

TEST(SampleConsensus, PlaneWithOutliers) {
    std::mt19937 rng(1);
    const Eigen::Vector3f n = Eigen::Vector3f(1.0f, 2.0f, 3.0f).normalized();
    const float d = -0.25f;
    const PointCloud cloud = noisy_plane_scene(rng, n, d);
    for (const auto est : {SacEstimator::kRansac, SacEstimator::kMsac}) {
        const SacResult r = fit_plane(cloud, {.distance_threshold = 0.01f, .estimator = est});
        ASSERT_TRUE(r.success);
        ASSERT_EQ(r.coefficients.size(), 4);
        const Eigen::Vector3f fn = r.coefficients.head<3>();
        EXPECT_NEAR(fn.norm(), 1.0f, 1e-5f);
        EXPECT_LT(angle_deg(fn, n), 0.1f);
        const float sign = fn.dot(n) > 0 ? 1.0f : -1.0f;
        EXPECT_NEAR(sign * r.coefficients[3], d, 1e-3f);
        // 3000 plane points (noise 2 mm, all within 1 cm) plus outliers that happen to be near.
        EXPECT_GE(r.inliers.size(), 3000u);
        EXPECT_LT(r.inliers.size(), 3060u);
        EXPECT_TRUE(std::is_sorted(r.inliers.begin(), r.inliers.end()));
        EXPECT_EQ(r.stop, SacStop::kProbability);
        EXPECT_LT(r.iterations, 100);
        EXPECT_TRUE(r.refined);
    }
}

TEST(SampleConsensus, SeedReproducibleAndThreadIndependent) {
    std::mt19937 rng(2);
    const PointCloud cloud = noisy_plane_scene(rng, Eigen::Vector3f::UnitZ(), 0.1f);
    for (const auto est : {SacEstimator::kRansac, SacEstimator::kMsac}) {
        SacParams p{.distance_threshold = 0.01f, .estimator = est, .seed = 42, .threads = 1};
        const SacResult a = fit_plane(cloud, p);
        p.threads = 2;
        const SacResult b = fit_plane(cloud, p);
        const SacResult c = fit_plane(cloud, p);
        ASSERT_TRUE(a.success);
        EXPECT_EQ(a.inliers, b.inliers);
        EXPECT_EQ(a.sample, b.sample);
        EXPECT_EQ(a.iterations, b.iterations);
        EXPECT_EQ(a.score, b.score);
        EXPECT_EQ(a.coefficients, b.coefficients);
        EXPECT_EQ(b.coefficients, c.coefficients);
        p.seed = 43;
        const SacResult other = fit_plane(cloud, p);
        EXPECT_NE(other.sample, a.sample);
    }
}

TEST(SampleConsensus, RefinementImprovesPlane) {
    std::mt19937 rng(3);
    PointCloud cloud;
    add_plane(cloud, Eigen::Vector3f::UnitZ(), 0.0f, 5000, 1.0f, 0.003f, rng);
    finish(cloud, rng);
    const SacResult raw = fit_plane(cloud, {.distance_threshold = 0.01f, .refine = false});
    const SacResult ref = fit_plane(cloud, {.distance_threshold = 0.01f, .refine = true});
    ASSERT_TRUE(raw.success && ref.success);
    EXPECT_FALSE(raw.refined);
    EXPECT_LE(angle_deg(ref.coefficients.head<3>(), Eigen::Vector3f::UnitZ()),
              angle_deg(raw.coefficients.head<3>(), Eigen::Vector3f::UnitZ()) + 1e-3f);
    EXPECT_LT(angle_deg(ref.coefficients.head<3>(), Eigen::Vector3f::UnitZ()), 0.05f);
    // Refined normal keeps the hypothesis' orientation.
    EXPECT_GT(ref.coefficients.head<3>().dot(ref.unrefined_coefficients.head<3>()), 0.0f);
}

TEST(SampleConsensus, Sphere) {
    std::mt19937 rng(4);
    PointCloud cloud;
    const Eigen::Vector3f c(0.3f, -0.2f, 1.5f);
    add_sphere(cloud, c, 0.25f, 2000, 0.001f, rng);
    add_uniform_outliers(cloud, 1000, 2.0f, rng);
    finish(cloud, rng);
    const SacResult r = fit_sphere(cloud, {.distance_threshold = 0.005f, .max_iterations = 5000});
    ASSERT_TRUE(r.success);
    ASSERT_EQ(r.coefficients.size(), 4);
    EXPECT_LT((r.coefficients.head<3>() - c).norm(), 1e-3f);
    EXPECT_NEAR(r.coefficients[3], 0.25f, 1e-3f);
    EXPECT_GE(r.inliers.size(), 1980u);
    // Radius limits exclude it.
    const SacResult small = fit_sphere(
        cloud, {.distance_threshold = 0.005f, .max_iterations = 300, .radius_max = 0.1f});
    if (small.success) {
        EXPECT_LE(small.coefficients[3], 0.1f + 1e-4f);
    }
}

TEST(SampleConsensus, CylinderWithNormals) {
    std::mt19937 rng(5);
    PointCloud cloud;
    const Eigen::Vector3f p(0.1f, 0.2f, 0.3f);
    const Eigen::Vector3f u = Eigen::Vector3f(0.2f, 1.0f, 0.1f).normalized();
    add_cylinder(cloud, p, u, 0.05f, 0.2f, 2000, 0.0005f, rng);
    add_uniform_outliers(cloud, 500, 0.5f, rng);
    finish(cloud, rng);
    const SacResult r = fit_cylinder(
        cloud, {.distance_threshold = 0.01f, .max_iterations = 5000, .radius_max = 0.2f});
    ASSERT_TRUE(r.success);
    ASSERT_EQ(r.coefficients.size(), 7);
    const Eigen::Vector3f axis = r.coefficients.segment<3>(3);
    EXPECT_NEAR(axis.norm(), 1.0f, 1e-5f);
    EXPECT_LT(angle_deg(axis, u), 0.5f);
    EXPECT_NEAR(r.coefficients[6], 0.05f, 1e-3f);
    // The axis point lies on the true axis.
    const Eigen::Vector3f q = r.coefficients.head<3>();
    EXPECT_LT((q - p).cross(u).norm(), 1e-3f);
    EXPECT_GE(r.inliers.size(), 1950u);
}

TEST(SampleConsensus, CylinderNeedsNormals) {
    std::mt19937 rng(6);
    PointCloud cloud;
    add_uniform_outliers(cloud, 10, 1.0f, rng);
    finish(cloud, rng);
    EXPECT_THROW((void)fit_cylinder(cloud), InvalidArgument);
}

TEST(SampleConsensus, Line) {
    std::mt19937 rng(7);
    PointCloud cloud;
    const Eigen::Vector3f p(1.0f, 0.0f, -1.0f);
    const Eigen::Vector3f u = Eigen::Vector3f(1.0f, -1.0f, 0.5f).normalized();
    add_line(cloud, p, u, 1.0f, 1000, 0.001f, rng);
    add_uniform_outliers(cloud, 1000, 1.5f, rng);
    finish(cloud, rng);
    const SacResult r = fit_line(cloud, {.distance_threshold = 0.005f});
    ASSERT_TRUE(r.success);
    ASSERT_EQ(r.coefficients.size(), 6);
    EXPECT_LT(angle_deg(r.coefficients.segment<3>(3), u), 0.2f);
    EXPECT_LT((r.coefficients.head<3>() - p).cross(u).norm(), 1e-3f);
    EXPECT_GE(r.inliers.size(), 995u);
}

TEST(SampleConsensus, DegenerateInputs) {
    PointCloud empty;
    EXPECT_THROW((void)fit_plane(empty), InvalidArgument);

    PointCloud nan_only;
    nan_only.positions.assign(5,
                              Eigen::Vector3f::Constant(std::numeric_limits<float>::quiet_NaN()));
    EXPECT_THROW((void)fit_plane(nan_only), InvalidArgument);

    PointCloud two;
    two.positions = {Eigen::Vector3f(0, 0, 0), Eigen::Vector3f(1, 0, 0)};
    const SacResult few = fit_plane(two);
    EXPECT_FALSE(few.success);
    EXPECT_EQ(few.stop, SacStop::kTooFewPoints);

    PointCloud collinear;
    for (int i = 0; i < 50; ++i) collinear.positions.emplace_back(0.01f * i, 0.02f * i, 0.0f);
    const SacResult col = fit_plane(collinear);
    EXPECT_FALSE(col.success);
    EXPECT_EQ(col.stop, SacStop::kNoGoodSample);
    EXPECT_TRUE(col.inliers.empty());

    PointCloud flat;  // coplanar: no sphere
    for (int i = 0; i < 10; ++i)
        for (int j = 0; j < 10; ++j) flat.positions.emplace_back(0.1f * i, 0.1f * j, 0.0f);
    EXPECT_FALSE(fit_sphere(flat).success);

    PointCloud same;  // coincident: no line
    same.positions.assign(10, Eigen::Vector3f(1, 2, 3));
    EXPECT_FALSE(fit_line(same).success);

    // NaN points are skipped, not fatal.
    std::mt19937 rng(8);
    PointCloud with_nan;
    add_plane(with_nan, Eigen::Vector3f::UnitZ(), 0.0f, 500, 1.0f, 0.0f, rng);
    with_nan.positions[10] = Eigen::Vector3f::Constant(std::numeric_limits<float>::quiet_NaN());
    const SacResult ok = fit_plane(with_nan);
    ASSERT_TRUE(ok.success);
    EXPECT_EQ(ok.candidates, 499u);
    EXPECT_EQ(ok.inliers.size(), 499u);
}

TEST(SampleConsensus, BadParametersNamed) {
    std::mt19937 rng(9);
    const PointCloud cloud = noisy_plane_scene(rng, Eigen::Vector3f::UnitZ(), 0.0f);
    try {
        (void)fit_plane(cloud, {.distance_threshold = -1.0f});
        FAIL();
    } catch (const InvalidArgument& e) {
        EXPECT_NE(std::string(e.what()).find("distance_threshold"), std::string::npos);
    }
    EXPECT_THROW((void)fit_plane(cloud, {.max_iterations = 0}), InvalidArgument);
    EXPECT_THROW((void)fit_plane(cloud, {.probability = 1.0}), InvalidArgument);
    const std::vector<int> bad{0, 1, static_cast<int>(cloud.size())};
    EXPECT_THROW((void)fit_plane(cloud, {}, bad), InvalidArgument);
}

TEST(SampleConsensus, IndicesRestrictTheFit) {
    std::mt19937 rng(10);
    PointCloud cloud;
    add_plane(cloud, Eigen::Vector3f::UnitZ(), 0.0f, 2000, 1.0f, 0.001f, rng);  // 0..1999
    add_plane(cloud, Eigen::Vector3f::UnitX(), 0.0f, 1000, 1.0f, 0.001f, rng);  // 2000..2999
    finish(cloud, rng);
    std::vector<int> second(1000);
    std::iota(second.begin(), second.end(), 2000);
    const SacResult r = fit_plane(cloud, {}, second);
    ASSERT_TRUE(r.success);
    EXPECT_LT(angle_deg(r.coefficients.head<3>(), Eigen::Vector3f::UnitX()), 0.2f);
    for (const int i : r.inliers) EXPECT_GE(i, 2000);
    const std::vector<float> d = sac_distances(cloud, SacModel::kPlane, r.coefficients);
    EXPECT_EQ(d.size(), cloud.size());
    EXPECT_LT(d[2500], 0.01f);
}

}  // namespace
}  // namespace pointkit
