// SPDX-License-Identifier: BSD-3-Clause
#pragma once
/// @file
/// Test surfaces and descriptor comparisons shared by the local-descriptor unit tests.

#include <cmath>
#include <cstdint>
#include <cstring>
#include <random>
#include <span>

#include <Eigen/Geometry>

#include "pointkit/core/descriptors.hpp"
#include "pointkit/core/point_cloud.hpp"

namespace pointkit::testing {

/// A jittered n x n grid of spacing `step` on z = 0.1 sin(3x) cos(2y) with its exact unit
/// normals (seeded), and with a random colour per point when `colors` is set.
inline PointCloud wavy_surface(int n, float step, unsigned seed, bool colors = false) {
    std::mt19937 rng(seed);
    std::uniform_real_distribution<float> jitter(-0.3f * step, 0.3f * step);
    PointCloud c;
    for (int i = 0; i < n; ++i)
        for (int j = 0; j < n; ++j) {
            const float x = (static_cast<float>(i) - n / 2.0f) * step + jitter(rng);
            const float y = (static_cast<float>(j) - n / 2.0f) * step + jitter(rng);
            const float z = 0.1f * std::sin(3.0f * x) * std::cos(2.0f * y);
            const float dzdx = 0.3f * std::cos(3.0f * x) * std::cos(2.0f * y);
            const float dzdy = -0.2f * std::sin(3.0f * x) * std::sin(2.0f * y);
            c.positions.emplace_back(x, y, z);
            c.normals.push_back(Eigen::Vector3f(-dzdx, -dzdy, 1.0f).normalized());
            if (colors)
                c.colors.push_back(Color{static_cast<uint8_t>(rng()), static_cast<uint8_t>(rng()),
                                         static_cast<uint8_t>(rng()), 255});
        }
    c.width = static_cast<uint32_t>(c.positions.size());
    c.height = 1;
    return c;
}

/// `c` with positions and normals moved by `T`.
inline PointCloud transformed(const PointCloud& c, const Eigen::Isometry3f& T) {
    PointCloud out = c;
    for (std::size_t i = 0; i < c.size(); ++i) {
        out.positions[i] = T * c.positions[i];
        out.normals[i] = T.linear() * c.normals[i];
    }
    return out;
}

/// A rigid motion with a rotation about a skew axis and a translation of about 2.4 m.
inline Eigen::Isometry3f some_motion() {
    Eigen::Isometry3f T = Eigen::Isometry3f::Identity();
    T.rotate(Eigen::AngleAxisf(0.7f, Eigen::Vector3f(1, -2, 0.5f).normalized()));
    T.pretranslate(Eigen::Vector3f(0.3f, -1.2f, 2.0f));
    return T;
}

/// |a - b|_1 / |b|_1 (or |a - b|_1 when b is zero).
inline double relative_l1(std::span<const float> a, std::span<const float> b) {
    double diff = 0.0;
    double norm = 0.0;
    for (std::size_t d = 0; d < a.size(); ++d) {
        diff += std::fabs(static_cast<double>(a[d]) - b[d]);
        norm += std::fabs(static_cast<double>(b[d]));
    }
    return norm > 0.0 ? diff / norm : diff;
}

/// Same size and the same bits (NaN rows included).
inline bool same_bits(std::span<const float> a, std::span<const float> b) {
    return a.size() == b.size() && std::memcmp(a.data(), b.data(), a.size() * sizeof(float)) == 0;
}
inline bool bit_equal(const Descriptors& a, const Descriptors& b) {
    return same_bits(a.data, b.data);
}

}  // namespace pointkit::testing
