// SPDX-License-Identifier: BSD-3-Clause
#pragma once
// Small synthetic scenes for the global-alignment and multi-view tests: an asymmetric bumpy
// surface (distinctive FPFH everywhere), with normals and features, and random rigid motions.

#include <cmath>
#include <random>

#include "pointkit/core/point_cloud.hpp"
#include "pointkit/core/transforms.hpp"
#include "pointkit/features/fpfh.hpp"
#include "pointkit/features/normals.hpp"
#include "pointkit/search/kdtree.hpp"

namespace pointkit::testing {

/// `n` random points on a bumpy closed surface (radius 0.1 m with lobes, squashed in y and
/// stretched in z): no symmetry, so rigid registration has a unique answer. Two seeds give two
/// independent samplings of the same surface.
inline PointCloud bumpy_blob_points(int n, uint32_t seed) {
    std::mt19937 rng(seed);
    std::uniform_real_distribution<double> u(0.0, 1.0);
    PointCloud c;
    for (int i = 0; i < n; ++i) {
        const double theta = std::acos(2.0 * u(rng) - 1.0);
        const double phi = 2.0 * M_PI * u(rng);
        const double r = 0.1 * (1.0 + 0.25 * std::sin(3.0 * theta) * std::cos(2.0 * phi) +
                                0.1 * std::cos(5.0 * phi));
        c.positions.emplace_back(static_cast<float>(r * std::sin(theta) * std::cos(phi)),
                                 static_cast<float>(r * std::sin(theta) * std::sin(phi) * 0.8),
                                 static_cast<float>(r * std::cos(theta) * 1.2));
    }
    c.width = static_cast<uint32_t>(c.size());
    return c;
}

/// A height field z(x, y) of five Gaussian bumps of different sizes on a 5 mm grid over
/// [-half, half]^2 [m].
inline PointCloud bumpy_surface(float half = 0.1f, float step = 0.005f) {
    struct Bump {
        float x, y, a, s;
    };
    const Bump bumps[] = {{0.03f, 0.02f, 0.03f, 0.02f},
                          {-0.05f, 0.04f, -0.02f, 0.015f},
                          {-0.02f, -0.05f, 0.025f, 0.03f},
                          {0.06f, -0.04f, 0.015f, 0.01f},
                          {0.0f, 0.07f, 0.01f, 0.025f}};
    PointCloud cloud;
    for (float y = -half; y <= half + 1e-6f; y += step) {
        for (float x = -half; x <= half + 1e-6f; x += step) {
            float z = 0.005f * x / half;
            for (const Bump& b : bumps)
                z += b.a * std::exp(-((x - b.x) * (x - b.x) + (y - b.y) * (y - b.y)) /
                                    (2.0f * b.s * b.s));
            cloud.positions.emplace_back(x, y, z);
        }
    }
    cloud.width = static_cast<uint32_t>(cloud.positions.size());
    cloud.height = 1;
    return cloud;
}

/// A random rigid motion with rotation angle in [0.5, 2.5] rad and translation up to 0.2 m.
inline Isometry3f random_motion(uint32_t seed) {
    std::mt19937 rng(seed);
    std::uniform_real_distribution<float> u(-1.0f, 1.0f);
    const Eigen::Vector3f axis = Eigen::Vector3f(u(rng), u(rng), u(rng)).normalized();
    const float angle = 1.5f + u(rng);
    Isometry3f T = Isometry3f::Identity();
    T.linear() = Eigen::AngleAxisf(angle, axis).toRotationMatrix();
    T.translation() = 0.2f * Eigen::Vector3f(u(rng), u(rng), u(rng));
    return T;
}

/// Normals (radius 15 mm, oriented toward `viewpoint`) and FPFH (radius 30 mm) of a cloud.
inline Descriptors normals_and_fpfh(PointCloud& cloud, const Eigen::Vector3f& viewpoint) {
    const KdTree tree(cloud);
    const NormalResult n = compute_normals(cloud, tree, {.radius = 0.015f, .viewpoint = viewpoint});
    cloud.normals = n.normals;
    cloud.curvatures = n.curvatures;
    return compute_fpfh(cloud, tree, {.radius = 0.03f}).descriptors;
}

}  // namespace pointkit::testing
