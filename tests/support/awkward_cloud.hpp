// SPDX-License-Identifier: BSD-3-Clause
#pragma once
// A cloud that stresses exact nearest-neighbour searches: a noisy sphere of radius 0.1 m, points
// on a coarse 2 cm lattice (many equal distances and points on split planes), exact duplicates of
// the first 100 points (distance ties broken by index) and a NaN point that searches must skip.

#include <limits>
#include <random>

#include <Eigen/Core>

#include "pointkit/core/point_cloud.hpp"

namespace pointkit::testing {

inline PointCloud awkward_cloud(unsigned seed, int sphere_points = 3000) {
    std::mt19937 rng(seed);
    std::normal_distribution<float> g(0.0f, 1.0f);
    std::uniform_int_distribution<int> cell(-5, 5);
    PointCloud c;
    for (int i = 0; i < sphere_points; ++i) {
        Eigen::Vector3f p(g(rng), g(rng), g(rng));
        c.positions.push_back(0.1f * p.normalized() + 0.002f * Eigen::Vector3f(g(rng), 0, 0));
    }
    for (int i = 0; i < 500; ++i)
        c.positions.emplace_back(0.02f * static_cast<float>(cell(rng)),
                                 0.02f * static_cast<float>(cell(rng)),
                                 0.02f * static_cast<float>(cell(rng)));
    for (int i = 0; i < 100; ++i) c.positions.push_back(c.positions[static_cast<std::size_t>(i)]);
    const float nan = std::numeric_limits<float>::quiet_NaN();
    c.positions.emplace_back(nan, 0.0f, 0.0f);
    return c;
}

}  // namespace pointkit::testing
