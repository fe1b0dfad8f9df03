// SPDX-License-Identifier: BSD-3-Clause
#include "pointkit/render/icosphere.hpp"

#include <cmath>
#include <cstdint>
#include <unordered_map>
#include <vector>

#include <fmt/core.h>

#include "pointkit/core/error.hpp"

namespace pointkit {

Mesh make_icosphere(int level, float radius, const Eigen::Vector3f& center) {
    constexpr int kMaxLevel = 10;
    if (level < 0 || level > kMaxLevel) {
        throw InvalidArgument(
            fmt::format("make_icosphere: level {} must be in [0, {}]", level, kMaxLevel));
    }
    if (!(std::isfinite(radius) && radius > 0.0f)) {
        throw InvalidArgument(
            fmt::format("make_icosphere: radius {} must be finite and > 0", radius));
    }
    // The 12 vertices (0, +-1, +-phi) and cyclic permutations; 20 faces counter-clockwise seen
    // from outside.
    const double phi = (1.0 + std::sqrt(5.0)) / 2.0;
    std::vector<Eigen::Vector3d> v = {{-1, phi, 0}, {1, phi, 0}, {-1, -phi, 0}, {1, -phi, 0},
                                      {0, -1, phi}, {0, 1, phi}, {0, -1, -phi}, {0, 1, -phi},
                                      {phi, 0, -1}, {phi, 0, 1}, {-phi, 0, -1}, {-phi, 0, 1}};
    for (auto& p : v) p.normalize();
    std::vector<Eigen::Vector3i> f = {{0, 11, 5}, {0, 5, 1},  {0, 1, 7},   {0, 7, 10}, {0, 10, 11},
                                      {1, 5, 9},  {5, 11, 4}, {11, 10, 2}, {10, 7, 6}, {7, 1, 8},
                                      {3, 9, 4},  {3, 4, 2},  {3, 2, 6},   {3, 6, 8},  {3, 8, 9},
                                      {4, 9, 5},  {2, 4, 11}, {6, 2, 10},  {8, 6, 7},  {9, 8, 1}};
    for (int l = 0; l < level; ++l) {
        std::unordered_map<uint64_t, int> midpoint;
        const auto mid = [&](int a, int b) {
            const uint64_t key = a < b
                                     ? (static_cast<uint64_t>(a) << 32) | static_cast<uint32_t>(b)
                                     : (static_cast<uint64_t>(b) << 32) | static_cast<uint32_t>(a);
            const auto it = midpoint.find(key);
            if (it != midpoint.end()) return it->second;
            v.push_back(
                (v[static_cast<std::size_t>(a)] + v[static_cast<std::size_t>(b)]).normalized());
            const int id = static_cast<int>(v.size()) - 1;
            midpoint.emplace(key, id);
            return id;
        };
        std::vector<Eigen::Vector3i> next;
        next.reserve(f.size() * 4);
        for (const auto& t : f) {
            const int ab = mid(t[0], t[1]);
            const int bc = mid(t[1], t[2]);
            const int ca = mid(t[2], t[0]);
            next.emplace_back(t[0], ab, ca);
            next.emplace_back(t[1], bc, ab);
            next.emplace_back(t[2], ca, bc);
            next.emplace_back(ab, bc, ca);
        }
        f = std::move(next);
    }
    Mesh mesh;
    mesh.vertices.reserve(v.size());
    mesh.normals.reserve(v.size());
    const Eigen::Vector3d c = center.cast<double>();
    for (const auto& p : v) {
        mesh.vertices.push_back((c + static_cast<double>(radius) * p).cast<float>());
        mesh.normals.push_back(p.cast<float>());
    }
    mesh.triangles = std::move(f);
    return mesh;
}

}  // namespace pointkit
