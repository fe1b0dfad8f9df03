// SPDX-License-Identifier: BSD-3-Clause
#pragma once
// Generated clouds and meshes and bitwise comparisons shared by the io tests.

#include <cstring>
#include <limits>
#include <random>
#include <string>

#include <gtest/gtest.h>

#include "pointkit/core/mesh.hpp"
#include "pointkit/core/point_cloud.hpp"

namespace pointkit::testing {

inline bool same_bits(float a, float b) { return std::memcmp(&a, &b, sizeof(float)) == 0; }
inline bool same_bits(double a, double b) { return std::memcmp(&a, &b, sizeof(double)) == 0; }
inline bool same_bits(const Eigen::Vector3f& a, const Eigen::Vector3f& b) {
    return std::memcmp(a.data(), b.data(), sizeof(float) * 3) == 0;
}

/// A cloud with every attribute, NaN positions, and extra fields of every scalar type.
inline PointCloud make_full_cloud(std::size_t n, uint32_t seed, bool organized = false) {
    std::mt19937 rng(seed);
    std::uniform_real_distribution<float> u(-10.0f, 10.0f);
    const float nan = std::numeric_limits<float>::quiet_NaN();
    PointCloud c;
    for (std::size_t i = 0; i < n; ++i) {
        c.positions.emplace_back(u(rng), u(rng) * 1e-3f, u(rng) * 1e5f);
        if (i % 5 == 3) c.positions.back() = Eigen::Vector3f::Constant(nan);
        c.normals.push_back(Eigen::Vector3f(u(rng), u(rng), u(rng)).normalized());
        c.colors.push_back(Color{static_cast<uint8_t>(rng()), static_cast<uint8_t>(rng()),
                                 static_cast<uint8_t>(rng()), static_cast<uint8_t>(rng())});
        c.intensities.push_back(u(rng) * 100.0f);
        c.curvatures.push_back(i % 7 == 0 ? nan : std::abs(u(rng)) / 30.0f);
        c.labels.push_back(static_cast<uint32_t>(rng()));
    }
    struct Spec {
        const char* name;
        ScalarType type;
        int count;
        double lo, hi;
    };
    const Spec specs[] = {
        {"i8", ScalarType::kInt8, 1, -128, 127},
        {"u8", ScalarType::kUint8, 2, 0, 255},
        {"i16", ScalarType::kInt16, 1, -32768, 32767},
        {"u16", ScalarType::kUint16, 1, 0, 65535},
        {"i32", ScalarType::kInt32, 3, -2e9, 2e9},
        {"u32", ScalarType::kUint32, 1, 0, 4e9},
        {"i64", ScalarType::kInt64, 1, -9e15, 9e15},
        {"u64", ScalarType::kUint64, 1, 0, 9e15},
        {"f32", ScalarType::kFloat32, 4, -1e30, 1e30},
        {"f64", ScalarType::kFloat64, 2, -1e300, 1e300},
    };
    for (const auto& s : specs) {
        ExtraField f{s.name, s.type, s.count, {}};
        std::uniform_real_distribution<double> d(s.lo, s.hi);
        for (std::size_t i = 0; i < n * static_cast<std::size_t>(s.count); ++i) {
            double v = d(rng);
            if (s.type == ScalarType::kFloat32)
                v = static_cast<float>(v);
            else if (s.type != ScalarType::kFloat64)
                v = std::trunc(v) + 0.0;  // no -0 in integers
            f.values.push_back(v);
        }
        c.extra_fields.push_back(std::move(f));
    }
    c.width = static_cast<uint32_t>(n);
    c.height = 1;
    if (organized && n % 4 == 0) c.set_organized(static_cast<uint32_t>(n / 4), 4);
    c.sensor_origin = Eigen::Vector3f(0.5f, -1.25f, 3.0f);
    c.sensor_orientation = Eigen::Quaternionf(0.5f, 0.5f, -0.5f, 0.5f);
    return c;
}

struct CompareOptions {
    bool layout = true;       ///< width, height, sensor pose
    bool extra_types = true;  ///< extra field types (PLY stores 64-bit ints as double)
};

/// Bitwise equality of everything a file format keeps.
inline void expect_same_cloud(const PointCloud& a, const PointCloud& b, CompareOptions o = {}) {
    ASSERT_EQ(a.size(), b.size());
    for (std::size_t i = 0; i < a.size(); ++i)
        ASSERT_TRUE(same_bits(a.positions[i], b.positions[i])) << "position " << i;
    ASSERT_EQ(a.normals.size(), b.normals.size());
    for (std::size_t i = 0; i < a.normals.size(); ++i)
        ASSERT_TRUE(same_bits(a.normals[i], b.normals[i])) << "normal " << i;
    ASSERT_EQ(a.colors, b.colors);
    ASSERT_EQ(a.intensities.size(), b.intensities.size());
    for (std::size_t i = 0; i < a.intensities.size(); ++i)
        ASSERT_TRUE(same_bits(a.intensities[i], b.intensities[i])) << "intensity " << i;
    ASSERT_EQ(a.curvatures.size(), b.curvatures.size());
    for (std::size_t i = 0; i < a.curvatures.size(); ++i)
        ASSERT_TRUE(same_bits(a.curvatures[i], b.curvatures[i])) << "curvature " << i;
    ASSERT_EQ(a.labels, b.labels);
    ASSERT_EQ(a.extra_fields.size(), b.extra_fields.size());
    for (std::size_t f = 0; f < a.extra_fields.size(); ++f) {
        const auto& x = a.extra_fields[f];
        const auto& y = b.extra_fields[f];
        ASSERT_EQ(x.name, y.name);
        if (o.extra_types) {
            ASSERT_EQ(x.type, y.type) << x.name;
        }
        ASSERT_EQ(x.count, y.count) << x.name;
        ASSERT_EQ(x.values.size(), y.values.size()) << x.name;
        for (std::size_t i = 0; i < x.values.size(); ++i)
            ASSERT_TRUE(same_bits(x.values[i], y.values[i]) ||
                        (std::isnan(x.values[i]) && std::isnan(y.values[i])))
                << x.name << "[" << i << "] " << x.values[i] << " vs " << y.values[i];
    }
    if (o.layout) {
        EXPECT_EQ(a.width, b.width);
        EXPECT_EQ(a.height, b.height);
        EXPECT_TRUE(same_bits(a.sensor_origin, b.sensor_origin));
        EXPECT_EQ(a.sensor_orientation.coeffs(), b.sensor_orientation.coeffs());
    }
}

/// A small closed mesh (octahedron) plus a quad strip, with normals and colours.
inline Mesh make_mesh(bool attributes = true) {
    Mesh m;
    m.vertices = {{1, 0, 0}, {-1, 0, 0}, {0, 1, 0},         {0, -1, 0},
                  {0, 0, 1}, {0, 0, -1}, {0.1f, 0.2f, 0.3f}};
    m.triangles = {{0, 2, 4}, {2, 1, 4}, {1, 3, 4}, {3, 0, 4}, {2, 0, 5},
                   {1, 2, 5}, {3, 1, 5}, {0, 3, 5}, {6, 0, 2}};
    if (attributes) {
        for (const auto& v : m.vertices) m.normals.push_back(v.normalized());
        for (std::size_t i = 0; i < m.vertices.size(); ++i)
            m.colors.push_back(Color{static_cast<uint8_t>(i * 37), static_cast<uint8_t>(255 - i),
                                     static_cast<uint8_t>(i * 3), 255});
    }
    return m;
}

inline void expect_same_mesh(const Mesh& a, const Mesh& b, bool attributes = true) {
    ASSERT_EQ(a.vertices.size(), b.vertices.size());
    for (std::size_t i = 0; i < a.vertices.size(); ++i)
        ASSERT_TRUE(same_bits(a.vertices[i], b.vertices[i])) << "vertex " << i;
    ASSERT_EQ(a.triangles.size(), b.triangles.size());
    for (std::size_t t = 0; t < a.triangles.size(); ++t)
        ASSERT_EQ(a.triangles[t], b.triangles[t]) << "triangle " << t;
    if (!attributes) return;
    ASSERT_EQ(a.normals.size(), b.normals.size());
    for (std::size_t i = 0; i < a.normals.size(); ++i)
        ASSERT_TRUE(same_bits(a.normals[i], b.normals[i])) << "normal " << i;
    ASSERT_EQ(a.colors, b.colors);
}

/// Same triangles by corner positions (bitwise) and same vertex count, whatever the vertex order
/// (STL stores no indices: vertices come back in order of first use).
inline void expect_same_geometry(const Mesh& a, const Mesh& b) {
    ASSERT_EQ(a.vertices.size(), b.vertices.size());
    ASSERT_EQ(a.triangles.size(), b.triangles.size());
    for (std::size_t t = 0; t < a.triangles.size(); ++t)
        for (int k = 0; k < 3; ++k)
            ASSERT_TRUE(same_bits(a.vertices[static_cast<std::size_t>(a.triangles[t][k])],
                                  b.vertices[static_cast<std::size_t>(b.triangles[t][k])]))
                << "triangle " << t << " corner " << k;
}

}  // namespace pointkit::testing
