// SPDX-License-Identifier: BSD-3-Clause
#pragma once
// Closed-form meshes for the surface tests: icosphere, cube, torus, all outward-oriented.

#include <cmath>
#include <map>
#include <utility>

#include "pointkit/core/mesh.hpp"

namespace pointkit::testing {

/// Unit-radius icosphere scaled to `radius`, subdivided `levels` times (20 * 4^levels triangles).
inline Mesh icosphere(int levels, float radius = 1.0f) {
    const float t = (1.0f + std::sqrt(5.0f)) / 2.0f;
    Mesh m;
    for (const auto& v :
         {Eigen::Vector3f(-1, t, 0), Eigen::Vector3f(1, t, 0), Eigen::Vector3f(-1, -t, 0),
          Eigen::Vector3f(1, -t, 0), Eigen::Vector3f(0, -1, t), Eigen::Vector3f(0, 1, t),
          Eigen::Vector3f(0, -1, -t), Eigen::Vector3f(0, 1, -t), Eigen::Vector3f(t, 0, -1),
          Eigen::Vector3f(t, 0, 1), Eigen::Vector3f(-t, 0, -1), Eigen::Vector3f(-t, 0, 1)})
        m.vertices.push_back(v.normalized());
    m.triangles = {{0, 11, 5}, {0, 5, 1},  {0, 1, 7},   {0, 7, 10}, {0, 10, 11},
                   {1, 5, 9},  {5, 11, 4}, {11, 10, 2}, {10, 7, 6}, {7, 1, 8},
                   {3, 9, 4},  {3, 4, 2},  {3, 2, 6},   {3, 6, 8},  {3, 8, 9},
                   {4, 9, 5},  {2, 4, 11}, {6, 2, 10},  {8, 6, 7},  {9, 8, 1}};
    for (int l = 0; l < levels; ++l) {
        std::map<std::pair<int, int>, int> mid;
        auto midpoint = [&](int a, int b) {
            const auto key = std::minmax(a, b);
            auto it = mid.find(key);
            if (it != mid.end()) return it->second;
            const int id = static_cast<int>(m.vertices.size());
            m.vertices.push_back(
                (m.vertices[static_cast<std::size_t>(a)] + m.vertices[static_cast<std::size_t>(b)])
                    .normalized());
            mid.emplace(key, id);
            return id;
        };
        std::vector<Eigen::Vector3i> next;
        for (const auto& f : m.triangles) {
            const int a = midpoint(f[0], f[1]);
            const int b = midpoint(f[1], f[2]);
            const int c = midpoint(f[2], f[0]);
            next.emplace_back(f[0], a, c);
            next.emplace_back(f[1], b, a);
            next.emplace_back(f[2], c, b);
            next.emplace_back(a, b, c);
        }
        m.triangles = std::move(next);
    }
    for (auto& v : m.vertices) v *= radius;
    return m;
}

/// Axis-aligned cube [0, side]^3, 8 vertices, 12 outward triangles.
inline Mesh cube(float side = 1.0f) {
    Mesh m;
    for (int i = 0; i < 8; ++i)
        m.vertices.emplace_back(side * static_cast<float>(i & 1),
                                side * static_cast<float>((i >> 1) & 1),
                                side * static_cast<float>((i >> 2) & 1));
    m.triangles = {{0, 2, 3}, {0, 3, 1}, {4, 5, 7}, {4, 7, 6}, {0, 1, 5}, {0, 5, 4},
                   {2, 6, 7}, {2, 7, 3}, {0, 4, 6}, {0, 6, 2}, {1, 3, 7}, {1, 7, 5}};
    return m;
}

/// Torus around z with radii R > r, nu x nv quads split in two (outward).
inline Mesh torus(float R, float r, int nu, int nv) {
    Mesh m;
    const float two_pi = 6.283185307179586f;
    for (int i = 0; i < nu; ++i) {
        for (int j = 0; j < nv; ++j) {
            const float u = two_pi * static_cast<float>(i) / static_cast<float>(nu);
            const float v = two_pi * static_cast<float>(j) / static_cast<float>(nv);
            m.vertices.emplace_back((R + r * std::cos(v)) * std::cos(u),
                                    (R + r * std::cos(v)) * std::sin(u), r * std::sin(v));
        }
    }
    auto id = [&](int i, int j) { return ((i + nu) % nu) * nv + (j + nv) % nv; };
    for (int i = 0; i < nu; ++i) {
        for (int j = 0; j < nv; ++j) {
            m.triangles.emplace_back(id(i, j), id(i + 1, j), id(i + 1, j + 1));
            m.triangles.emplace_back(id(i, j), id(i + 1, j + 1), id(i, j + 1));
        }
    }
    return m;
}

}  // namespace pointkit::testing
