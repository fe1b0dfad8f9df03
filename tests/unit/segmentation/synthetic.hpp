// SPDX-License-Identifier: BSD-3-Clause
#pragma once
// Seeded synthetic clouds with closed-form geometry for the segmentation tests.

#include <cmath>
#include <numbers>
#include <random>

#include "pointkit/core/point_cloud.hpp"

namespace pointkit::testing {

/// Uniform points in the cube [-h, h]^3.
inline void add_uniform_outliers(PointCloud& cloud, int count, float h, std::mt19937& rng) {
    std::uniform_real_distribution<float> u(-h, h);
    for (int i = 0; i < count; ++i) cloud.positions.emplace_back(u(rng), u(rng), u(rng));
}

/// Points on the plane n . x + d = 0 (n unit) within a square of half-size `half` around the
/// foot of the origin, with Gaussian noise `sigma` along the normal.
inline void add_plane(PointCloud& cloud, const Eigen::Vector3f& n, float d, int count, float half,
                      float sigma, std::mt19937& rng) {
    const Eigen::Vector3f a = n.unitOrthogonal();
    const Eigen::Vector3f b = n.cross(a);
    const Eigen::Vector3f origin = -d * n;
    std::uniform_real_distribution<float> u(-half, half);
    std::normal_distribution<float> g(0.0f, sigma);
    for (int i = 0; i < count; ++i)
        cloud.positions.push_back(origin + u(rng) * a + u(rng) * b +
                                  (sigma > 0 ? g(rng) : 0.f) * n);
}

/// Points on a sphere with radial noise; normals pointing outward.
inline void add_sphere(PointCloud& cloud, const Eigen::Vector3f& c, float r, int count, float sigma,
                       std::mt19937& rng) {
    std::normal_distribution<float> g(0.0f, 1.0f);
    std::normal_distribution<float> noise(0.0f, sigma);
    for (int i = 0; i < count; ++i) {
        Eigen::Vector3f v(g(rng), g(rng), g(rng));
        v.normalize();
        cloud.positions.push_back(c + (r + (sigma > 0 ? noise(rng) : 0.f)) * v);
        cloud.normals.push_back(v);
    }
}

/// Points on a cylinder (axis through p along unit u, radius r, |height| <= half) with radial
/// noise; normals radial.
inline void add_cylinder(PointCloud& cloud, const Eigen::Vector3f& p, const Eigen::Vector3f& u,
                         float r, float half, int count, float sigma, std::mt19937& rng) {
    const Eigen::Vector3f a = u.unitOrthogonal();
    const Eigen::Vector3f b = u.cross(a);
    std::uniform_real_distribution<float> t(-half, half);
    std::uniform_real_distribution<float> phi(0.0f, 2.0f * std::numbers::pi_v<float>);
    std::normal_distribution<float> noise(0.0f, sigma);
    for (int i = 0; i < count; ++i) {
        const float f = phi(rng);
        const Eigen::Vector3f radial = std::cos(f) * a + std::sin(f) * b;
        cloud.positions.push_back(p + t(rng) * u + (r + (sigma > 0 ? noise(rng) : 0.f)) * radial);
        cloud.normals.push_back(radial);
    }
}

/// Points on the segment p + t u, |t| <= half, with isotropic noise.
inline void add_line(PointCloud& cloud, const Eigen::Vector3f& p, const Eigen::Vector3f& u,
                     float half, int count, float sigma, std::mt19937& rng) {
    std::uniform_real_distribution<float> t(-half, half);
    std::normal_distribution<float> noise(0.0f, sigma);
    for (int i = 0; i < count; ++i) {
        const Eigen::Vector3f e(noise(rng), noise(rng), noise(rng));
        cloud.positions.push_back(p + t(rng) * u + (sigma > 0 ? e : Eigen::Vector3f::Zero()));
    }
}

/// Sets width/height for an unorganized cloud; pads normals with random unit vectors if the
/// cloud has some but fewer than the points.
inline void finish(PointCloud& cloud, std::mt19937& rng) {
    if (!cloud.normals.empty()) {
        std::normal_distribution<float> g(0.0f, 1.0f);
        while (cloud.normals.size() < cloud.positions.size())
            cloud.normals.push_back(Eigen::Vector3f(g(rng), g(rng), g(rng)).normalized());
    }
    cloud.width = static_cast<uint32_t>(cloud.positions.size());
    cloud.height = 1;
}

}  // namespace pointkit::testing
