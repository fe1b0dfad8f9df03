// SPDX-License-Identifier: BSD-3-Clause
#include <gtest/gtest.h>

#include <cmath>
#include <cstdio>
#include <random>

#include "mesh_fixtures.hpp"
#include "pointkit/core/error.hpp"
#include "pointkit/surface/mesh_check.hpp"
#include "pointkit/surface/mesh_smoothing.hpp"

namespace pointkit {
namespace {

/// An icosphere of radius 1 (2,562 vertices) with seeded radial noise of 2%.
Mesh noisy_sphere() {
    Mesh m = testing::icosphere(4, 1.0f);
    std::mt19937 rng(7);
    std::normal_distribution<float> noise(0.0f, 0.02f);
    for (auto& v : m.vertices) v *= 1.0f + noise(rng);
    return m;
}

double radius_rms_error(const Mesh& m, double radius) {
    double s = 0.0;
    for (const auto& v : m.vertices) s += std::pow(v.cast<double>().norm() - radius, 2.0);
    return std::sqrt(s / static_cast<double>(m.vertices.size()));
}

/// Mean vertex radius: smoothing a sphere shrinks it toward this, not the true radius.
double mean_radius(const Mesh& m) {
    double s = 0.0;
    for (const auto& v : m.vertices) s += v.cast<double>().norm();
    return s / static_cast<double>(m.vertices.size());
}

TEST(MeshSmoothing, LaplacianRemovesNoiseButShrinks) {
    const Mesh noisy = noisy_sphere();
    const Mesh s = smooth_laplacian(noisy, {.iterations = 10, .lambda = 0.5f});
    // The noise (about 2% of the radius) is mostly gone about the smoothed sphere's own radius.
    EXPECT_LT(radius_rms_error(s, mean_radius(s)), 0.25 * radius_rms_error(noisy, 1.0));
    // ... but the sphere has shrunk.
    EXPECT_LT(check_mesh(s).volume, check_mesh(noisy).volume);
    EXPECT_TRUE(check_mesh(s).watertight);
}

TEST(MeshSmoothing, TaubinRemovesNoiseAndKeepsTheVolume) {
    const Mesh noisy = noisy_sphere();
    const Mesh lap = smooth_laplacian(noisy, {.iterations = 20, .lambda = 0.5f});
    const Mesh tau = smooth_taubin(noisy, {.iterations = 20, .lambda = 0.5f, .mu = -0.53f});
    const double v0 = 4.0 / 3.0 * 3.14159265358979323846;  // the noise-free sphere's volume
    const double v_tau = check_mesh(tau).volume;
    const double v_lap = check_mesh(lap).volume;
    EXPECT_NEAR(v_tau, v0, 0.02 * v0);                      // Taubin: within 2% of the sphere
    EXPECT_LT(std::abs(v_tau - v0), std::abs(v_lap - v0));  // Laplacian shrinks more
    EXPECT_LT(radius_rms_error(tau, 1.0), 0.35 * radius_rms_error(noisy, 1.0));
    std::printf(
        "noisy rms %.4f, laplacian volume %.4f, taubin volume %.4f (sphere %.4f), rms %.4f\n",
        radius_rms_error(noisy, 1.0), v_lap, v_tau, v0, radius_rms_error(tau, 1.0));
}

TEST(MeshSmoothing, BoundaryCanBeFixedAndThreadsDoNotMatter) {
    Mesh disk = testing::icosphere(3, 1.0f);
    const Eigen::Vector3i hole = disk.triangles.back();
    disk.triangles.pop_back();  // a sphere minus a triangle: its three corners are the boundary
    const Mesh a = smooth_taubin(disk, {.iterations = 5, .fix_boundary = true, .threads = 1});
    const Mesh b = smooth_taubin(disk, {.iterations = 5, .fix_boundary = true, .threads = 2});
    EXPECT_EQ(a.vertices, b.vertices);
    for (int c = 0; c < 3; ++c)
        EXPECT_EQ(a.vertices[static_cast<std::size_t>(hole[c])],
                  disk.vertices[static_cast<std::size_t>(hole[c])]);
    EXPECT_NE(a.vertices, disk.vertices);
}

TEST(MeshSmoothing, RejectsBadParametersAndHandlesEmptyMeshes) {
    const Mesh m = testing::icosphere(1, 1.0f);
    EXPECT_THROW((void)smooth_laplacian(m, {.iterations = -1}), InvalidArgument);
    EXPECT_THROW((void)smooth_laplacian(m, {.lambda = 0.0f}), InvalidArgument);
    EXPECT_THROW((void)smooth_taubin(m, {.lambda = 0.5f, .mu = -0.4f}), InvalidArgument);
    EXPECT_TRUE(smooth_taubin(Mesh{}).vertices.empty());
    EXPECT_EQ(smooth_laplacian(m, {.iterations = 0}).vertices, m.vertices);
}

}  // namespace
}  // namespace pointkit
