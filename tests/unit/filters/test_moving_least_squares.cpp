// SPDX-License-Identifier: BSD-3-Clause
// Moving least squares against closed form: a noisy sphere gets rounder, planes stay planar,
// every upsampling mode puts its points on the surface at the density it promises, and the
// result does not depend on the thread count.

#include <algorithm>
#include <cmath>
#include <limits>
#include <numbers>
#include <random>
#include <set>
#include <utility>

#include <gtest/gtest.h>

#include "pointkit/core/error.hpp"
#include "pointkit/filters/moving_least_squares.hpp"

namespace pointkit {
namespace {

constexpr float kNaN = std::numeric_limits<float>::quiet_NaN();
constexpr float kSphereR = 1.0f;  // [m]

/// `n` points uniform on the sphere of radius kSphereR, moved radially by N(0, sigma).
PointCloud noisy_sphere(int n, float sigma, unsigned seed) {
    std::mt19937 rng(seed);
    std::normal_distribution<float> g(0.0f, 1.0f);
    std::normal_distribution<float> noise(0.0f, sigma);
    PointCloud c;
    for (int i = 0; i < n; ++i) {
        Eigen::Vector3f d(g(rng), g(rng), g(rng));
        d.normalize();
        c.positions.push_back(d * (kSphereR + (sigma > 0.0f ? noise(rng) : 0.0f)));
    }
    c.width = static_cast<uint32_t>(c.size());
    return c;
}

double rms_radius_error(const std::vector<Eigen::Vector3f>& pts) {
    double s = 0.0;
    for (const auto& p : pts) {
        const double e = static_cast<double>(p.norm()) - kSphereR;
        s += e * e;
    }
    return std::sqrt(s / static_cast<double>(pts.size()));
}

/// Points irregularly spread over [0, side]^2 of the plane z = a x + b y + c (no noise).
PointCloud tilted_plane(int n, float side, unsigned seed) {
    std::mt19937 rng(seed);
    std::uniform_real_distribution<float> xy(0.0f, side);
    PointCloud c;
    for (int i = 0; i < n; ++i) {
        const float x = xy(rng);
        const float y = xy(rng);
        c.positions.emplace_back(x, y, 0.3f * x - 0.2f * y + 0.5f);
    }
    c.width = static_cast<uint32_t>(c.size());
    return c;
}

const Eigen::Vector3d kPlaneNormal = Eigen::Vector3d(-0.3, 0.2, 1.0).normalized();
double plane_distance(const Eigen::Vector3f& p) {
    return std::abs(kPlaneNormal.dot(p.cast<double>() - Eigen::Vector3d(0, 0, 0.5)));
}

TEST(MovingLeastSquares, NoisySphereGetsRounder) {
    const float sigma = 0.01f;
    const PointCloud cloud = noisy_sphere(20000, sigma, 7);
    const double before = rms_radius_error(cloud.positions);
    for (const int order : {2, 3}) {
        for (const MlsProjection proj : {MlsProjection::simple, MlsProjection::orthogonal}) {
            const MlsResult r = moving_least_squares(
                cloud,
                {.radius = 0.25f, .order = order, .projection = proj, .compute_normals = true});
            ASSERT_EQ(r.cloud.size(), cloud.size());
            EXPECT_EQ(r.too_few_neighbors, 0u);
            EXPECT_EQ(r.plane_only, 0u);
            const double after = rms_radius_error(r.cloud.positions);
            EXPECT_LE(after * 5.0, before)
                << "order " << order << ": RMS radius error " << before << " -> " << after;
            std::printf("[mls] noisy sphere order %d %s: RMS(|p| - R) %.5f -> %.5f m (%.1fx)\n",
                        order, proj == MlsProjection::simple ? "simple" : "orthogonal", before,
                        after, before / after);
            // Normals along the radius (up to sign, as PCL's), curvature small and positive.
            double worst = 0.0;
            for (std::size_t i = 0; i < r.cloud.size(); ++i) {
                const Eigen::Vector3d n = r.cloud.normals[i].cast<double>();
                const Eigen::Vector3d radial = r.cloud.positions[i].cast<double>().normalized();
                worst =
                    std::max(worst, std::atan2(n.cross(radial).norm(), std::abs(n.dot(radial))));
                EXPECT_EQ(r.source_indices[i], static_cast<int>(i));
            }
            EXPECT_LT(worst * 180.0 / std::numbers::pi, 5.0);
        }
    }
}

TEST(MovingLeastSquares, PlaneStaysPlanarForEveryOrderAndProjection) {
    const PointCloud cloud = tilted_plane(3000, 1.0f, 3);
    for (int order = 0; order <= 3; ++order) {
        for (const MlsProjection proj :
             {MlsProjection::none, MlsProjection::simple, MlsProjection::orthogonal}) {
            const MlsResult r = moving_least_squares(
                cloud,
                {.radius = 0.08f, .order = order, .projection = proj, .compute_normals = true});
            ASSERT_EQ(r.cloud.size(), cloud.size());
            for (std::size_t i = 0; i < r.cloud.size(); ++i) {
                EXPECT_LT(plane_distance(r.cloud.positions[i]), 2e-6) << i;
                EXPECT_NEAR(std::abs(r.cloud.normals[i].cast<double>().dot(kPlaneNormal)), 1.0,
                            1e-5);
                EXPECT_LT(r.cloud.curvatures[i], 1e-6f);
                // On a plane the projection barely moves a point within the plane.
                EXPECT_LT((r.cloud.positions[i] - cloud.positions[i]).norm(), 2e-6f);
            }
        }
    }
}

TEST(MovingLeastSquares, SampleLocalPlaneGridOnTheSurface) {
    const PointCloud cloud = noisy_sphere(5000, 0.0f, 5);
    const float up_r = 0.05f;
    const float step = 0.02f;
    const MlsResult r =
        moving_least_squares(cloud, {.radius = 0.2f,
                                     .compute_normals = true,
                                     .upsampling = MlsUpsampling::sample_local_plane,
                                     .upsampling_radius = up_r,
                                     .upsampling_step = step});
    // The grid u, v in {-0.05, -0.03, ..., 0.05} strictly inside the disc: 21 of 36 nodes
    // (float steps land within rounding of the nodes, none on the circle).
    int per_point = 0;
    for (int i = 0; i < 6; ++i)
        for (int j = 0; j < 6; ++j) {
            const double u = -0.05 + 0.02 * i;
            const double v = -0.05 + 0.02 * j;
            per_point += u * u + v * v < 0.05 * 0.05 - 1e-9 ? 1 : 0;
        }
    ASSERT_EQ(r.cloud.size(), cloud.size() * static_cast<std::size_t>(per_point));
    for (std::size_t i = 0; i < r.cloud.size(); ++i) {
        EXPECT_NEAR(r.cloud.positions[i].norm(), kSphereR, 2e-4f);
        const auto src = static_cast<std::size_t>(r.source_indices[i]);
        EXPECT_EQ(src, i / static_cast<std::size_t>(per_point));
        EXPECT_LT((r.cloud.positions[i] - cloud.positions[src]).norm(), up_r * 1.01f);
    }
}

TEST(MovingLeastSquares, RandomUniformDensityReachesTheDensity) {
    // Dense enough (about 70 neighbours per ball) that every sample is lifted onto the
    // polynomial (PCL's rule: at least 5 neighbours per coefficient, else the plane).
    const PointCloud cloud = noisy_sphere(12000, 0.0f, 9);
    const float radius = 0.15f;
    const int density = 420;
    const MlsResult r =
        moving_least_squares(cloud, {.radius = radius,
                                     .upsampling = MlsUpsampling::random_uniform_density,
                                     .point_density = density,
                                     .seed = 42});
    // Point i adds floor(density / 2 / n_i) samples, n_i = its neighbours within the radius.
    const KdTree tree(cloud);
    std::size_t expected = 0;
    std::vector<std::size_t> per_source(cloud.size(), 0);
    Indices nn;
    std::vector<float> d2;
    for (const auto& p : cloud.positions) {
        const int n = tree.radius(p, radius, nn, d2);
        expected += static_cast<std::size_t>(std::max(1, density / 2 / n));
    }
    ASSERT_EQ(r.cloud.size(), expected);
    ASSERT_GT(expected, 2 * cloud.size());
    for (std::size_t i = 0; i < r.cloud.size(); ++i) {
        const auto src = static_cast<std::size_t>(r.source_indices[i]);
        ++per_source[src];
        EXPECT_NEAR(r.cloud.positions[i].norm(), kSphereR, 1e-3f);
        // Samples lie in the half-radius disc of their source's plane.
        EXPECT_LT((r.cloud.positions[i] - cloud.positions[src]).norm(), 0.5f * radius * 1.02f);
    }
    // Each of the ~70 points of a ball adds floor(420 / 2 / 70) = 3 samples within half the
    // radius: the ball then holds about density / 2 samples (PCL's target) plus spill-over.
    const KdTree out_tree(r.cloud);
    double mean_count = 0.0;
    for (std::size_t i = 0; i < cloud.size(); i += 10)
        mean_count += out_tree.radius(cloud.positions[i], radius, nn, d2);
    mean_count /= static_cast<double>((cloud.size() + 9) / 10);
    EXPECT_GT(mean_count, 0.3 * density);
    EXPECT_LT(mean_count, 1.5 * density);
    std::printf("[mls] random uniform density %d: %zu -> %zu points, %.1f per radius ball\n",
                density, cloud.size(), r.cloud.size(), mean_count);
    // Different seeds give different samples; the same seed the same.
    const MlsResult again =
        moving_least_squares(cloud, {.radius = radius,
                                     .upsampling = MlsUpsampling::random_uniform_density,
                                     .point_density = density,
                                     .seed = 42});
    EXPECT_EQ(again.cloud.positions, r.cloud.positions);
    const MlsResult other =
        moving_least_squares(cloud, {.radius = radius,
                                     .upsampling = MlsUpsampling::random_uniform_density,
                                     .point_density = density,
                                     .seed = 43});
    EXPECT_NE(other.cloud.positions, r.cloud.positions);
}

TEST(MovingLeastSquares, VoxelGridDilationFillsTheGridOnTheSurface) {
    // Random points of the square [0, 0.2]^2 of the plane z = 0, voxels of 2 cm.
    std::mt19937 rng(4);
    std::uniform_real_distribution<float> xy(0.0f, 0.2f);
    PointCloud cloud;
    for (int i = 0; i < 1500; ++i) cloud.positions.emplace_back(xy(rng), xy(rng), 0.0f);
    cloud.width = static_cast<uint32_t>(cloud.size());
    const Bounds b = compute_bounds(cloud);
    const double voxel = 0.02;
    for (const int iterations : {0, 2}) {
        const MlsResult r =
            moving_least_squares(cloud, {.radius = 0.05f,
                                         .compute_normals = true,
                                         .upsampling = MlsUpsampling::voxel_grid_dilation,
                                         .dilation_voxel_size = static_cast<float>(voxel),
                                         .dilation_iterations = iterations});
        // Expected: the occupied (x, y) cells, dilated `iterations` times by their 8
        // neighbours; each column holds 1 + 2 * iterations layers of voxels (the points are in
        // one z layer), every one projected onto the plane at its corner's (x, y).
        const double pad = voxel * (iterations + 1);
        std::set<std::pair<long, long>> expected;
        for (const auto& p : cloud.positions) {
            const long cx = static_cast<long>(std::floor((p.x() - b.min.x() + pad) / voxel));
            const long cy = static_cast<long>(std::floor((p.y() - b.min.y() + pad) / voxel));
            for (int dx = -iterations; dx <= iterations; ++dx)
                for (int dy = -iterations; dy <= iterations; ++dy)
                    expected.insert({cx + dx, cy + dy});
        }
        std::set<std::pair<long, long>> columns;
        for (std::size_t i = 0; i < r.cloud.size(); ++i) {
            const Eigen::Vector3f& p = r.cloud.positions[i];
            EXPECT_NEAR(p.z(), 0.0f, 1e-6f);
            EXPECT_NEAR(std::abs(r.cloud.normals[i].z()), 1.0f, 1e-6f);
            columns.insert({std::lround((p.x() - b.min.x() + pad) / voxel),
                            std::lround((p.y() - b.min.y() + pad) / voxel)});
        }
        EXPECT_EQ(columns, expected) << iterations;
        EXPECT_EQ(r.cloud.size(), expected.size() * static_cast<std::size_t>(1 + 2 * iterations))
            << iterations;
    }
}

TEST(MovingLeastSquares, SameResultForOneAndTwoThreads) {
    const PointCloud cloud = noisy_sphere(4000, 0.01f, 2);
    const MlsParams modes[] = {
        {.radius = 0.2f,
         .order = 3,
         .projection = MlsProjection::orthogonal,
         .compute_normals = true},
        {.radius = 0.2f,
         .compute_normals = true,
         .upsampling = MlsUpsampling::sample_local_plane,
         .upsampling_radius = 0.05f,
         .upsampling_step = 0.02f},
        {.radius = 0.2f,
         .upsampling = MlsUpsampling::random_uniform_density,
         .point_density = 100,
         .seed = 3},
        {.radius = 0.2f,
         .compute_normals = true,
         .upsampling = MlsUpsampling::voxel_grid_dilation,
         .dilation_voxel_size = 0.05f,
         .dilation_iterations = 1},
    };
    for (MlsParams p : modes) {
        p.threads = 1;
        const MlsResult one = moving_least_squares(cloud, p);
        p.threads = 2;
        const MlsResult two = moving_least_squares(cloud, p);
        EXPECT_GT(one.cloud.size(), 0u);
        EXPECT_EQ(one.cloud.positions, two.cloud.positions);
        EXPECT_EQ(one.source_indices, two.source_indices);
        ASSERT_EQ(one.cloud.normals.size(), two.cloud.normals.size());
        for (std::size_t i = 0; i < one.cloud.normals.size(); ++i)
            EXPECT_EQ(one.cloud.normals[i], two.cloud.normals[i]);
        EXPECT_EQ(one.cloud.curvatures, two.cloud.curvatures);
    }
}

TEST(MovingLeastSquares, CountsSkippedPointsAndCopiesAttributes) {
    // A jittered 30 x 30 grid of the tilted plane: corner points have fewer than the 10
    // neighbours an order-3 fit needs.
    PointCloud cloud;
    std::mt19937 rng(8);
    std::uniform_real_distribution<float> jitter(-0.2f / 30.0f, 0.2f / 30.0f);
    for (int i = 0; i < 30; ++i)
        for (int j = 0; j < 30; ++j) {
            const float x = static_cast<float>(i) / 30.0f + jitter(rng);
            const float y = static_cast<float>(j) / 30.0f + jitter(rng);
            cloud.positions.emplace_back(x, y, 0.3f * x - 0.2f * y + 0.5f);
        }
    cloud.positions.emplace_back(10.0f, 10.0f, 10.0f);  // isolated: < 3 neighbours
    cloud.positions.push_back(Eigen::Vector3f::Constant(kNaN));
    for (int i = 0; i < 4; ++i)
        cloud.positions.emplace_back(5.0f + 0.01f * i, 5.0f, 5.0f);  // a line
    cloud.width = static_cast<uint32_t>(cloud.size());
    cloud.colors.assign(cloud.size(), Color{1, 2, 3, 255});
    cloud.labels.resize(cloud.size());
    for (std::size_t i = 0; i < cloud.size(); ++i) cloud.labels[i] = static_cast<uint32_t>(i);
    const MlsResult r =
        moving_least_squares(cloud, {.radius = 0.1f, .order = 3, .compute_normals = true});
    EXPECT_EQ(r.nonfinite, 1u);
    EXPECT_EQ(r.too_few_neighbors, 1u);
    EXPECT_EQ(r.degenerate, 4u);
    EXPECT_GT(r.plane_only, 0u);  // corner points with 3..9 neighbours
    ASSERT_EQ(r.cloud.size(), cloud.size() - 2);
    ASSERT_EQ(r.cloud.labels.size(), r.cloud.size());
    for (std::size_t i = 0; i < r.cloud.size(); ++i) {
        EXPECT_EQ(r.cloud.labels[i], static_cast<uint32_t>(r.source_indices[i]));
        EXPECT_EQ(r.cloud.colors[i].g, 2);
    }
    // The line points are output unchanged with NaN normals.
    for (std::size_t i = r.cloud.size() - 4; i < r.cloud.size(); ++i) {
        EXPECT_EQ(r.cloud.positions[i],
                  cloud.positions[static_cast<std::size_t>(r.source_indices[i])]);
        EXPECT_TRUE(std::isnan(r.cloud.normals[i].x()));
    }
    EXPECT_FALSE(moving_least_squares(cloud, {.radius = 0.05f}).cloud.has_normals());
}

TEST(MovingLeastSquares, ReportsProgressAndCancels) {
    const PointCloud cloud = noisy_sphere(3000, 0.01f, 6);
    double last = 0.0;
    const ProgressCallback track = [&](double f, std::string_view) {
        last = f;
        return true;
    };
    (void)moving_least_squares(cloud, {.radius = 0.2f, .progress = &track});
    EXPECT_EQ(last, 1.0);
    const ProgressCallback stop = [](double, std::string_view) { return false; };
    EXPECT_THROW((void)moving_least_squares(cloud, {.radius = 0.2f, .progress = &stop}), Cancelled);
}

TEST(MovingLeastSquares, RejectsBadParameters) {
    const PointCloud cloud = tilted_plane(100, 1.0f, 1);
    EXPECT_THROW((void)moving_least_squares(cloud, {}), InvalidArgument);
    EXPECT_THROW((void)moving_least_squares(cloud, {.radius = -1.0f}), InvalidArgument);
    EXPECT_THROW((void)moving_least_squares(cloud, {.radius = 0.1f, .order = 4}), InvalidArgument);
    EXPECT_THROW((void)moving_least_squares(cloud, {.radius = 0.1f, .order = -1}), InvalidArgument);
    EXPECT_THROW((void)moving_least_squares(cloud, {.radius = 0.1f, .sqr_gauss_param = -1.0}),
                 InvalidArgument);
    EXPECT_THROW((void)moving_least_squares(cloud, {.radius = 0.1f,
                                                    .upsampling = MlsUpsampling::sample_local_plane,
                                                    .upsampling_radius = 0.05f}),
                 InvalidArgument);
    EXPECT_THROW(
        (void)moving_least_squares(cloud, {.radius = 0.1f,
                                           .upsampling = MlsUpsampling::random_uniform_density,
                                           .point_density = -1}),
        InvalidArgument);
    EXPECT_THROW(
        (void)moving_least_squares(cloud, {.radius = 0.1f,
                                           .upsampling = MlsUpsampling::voxel_grid_dilation,
                                           .dilation_voxel_size = 0.0f}),
        InvalidArgument);
    EXPECT_THROW(
        (void)moving_least_squares(cloud, {.radius = 0.1f,
                                           .upsampling = MlsUpsampling::voxel_grid_dilation,
                                           .dilation_voxel_size = 1e-9f}),
        InvalidArgument);  // the voxel index would overflow
    const KdTree other(tilted_plane(50, 1.0f, 2));
    EXPECT_THROW((void)moving_least_squares(cloud, other, {.radius = 0.1f}), InvalidArgument);
    EXPECT_TRUE(moving_least_squares(PointCloud{}, {.radius = 0.1f}).cloud.empty());
}

}  // namespace
}  // namespace pointkit
