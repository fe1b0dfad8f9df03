// SPDX-License-Identifier: BSD-3-Clause
#include "pointkit/keypoints/uniform_keypoints.hpp"

#include <algorithm>
#include <cmath>
#include <cstdint>
#include <limits>
#include <string>
#include <utility>
#include <vector>

#include "pointkit/core/error.hpp"

namespace pointkit {

namespace {

/// PCL 1.13 compares (p - c).squaredNorm() on 4-vectors whose fourth coordinates are 1 (the
/// point) and 0 (the centre); Eigen's SSE reduction adds (x^2 + z^2) + (y^2 + 1). The constant 1
/// swallows the low bits of small distances, so many near-ties exist only in this arithmetic,
/// and reproducing it is what makes the kept set PCL's (filters' uniform_sampling does the same).
float pcl_center_distance(const Eigen::Vector3f& p, const Eigen::Vector3f& c) {
    const float dx = p.x() - c.x();
    const float dy = p.y() - c.y();
    const float dz = p.z() - c.z();
    const float xz = dx * dx + dz * dz;
    const float y1 = dy * dy + 1.0f;
    return xz + y1;
}

}  // namespace

Indices uniform_keypoints(const PointCloud& cloud, const UniformKeypointParams& params) {
    if (!(params.radius > 0.0f && std::isfinite(params.radius))) {
        throw InvalidArgument("uniform_keypoints: radius must be finite and > 0, got " +
                              std::to_string(params.radius));
    }
    cloud.validate();
    const Bounds bounds = compute_bounds(cloud);
    if (bounds.empty()) return {};
    // PCL's lattice: ijk = floor(p * (1 / leaf)) in float, centre (ijk + 0.5) * leaf.
    const float inverse_leaf = 1.0f / params.radius;
    auto cell = [&](const Eigen::Vector3f& p) {
        return Eigen::Array3i(static_cast<int>(std::floor(p.x() * inverse_leaf)),
                              static_cast<int>(std::floor(p.y() * inverse_leaf)),
                              static_cast<int>(std::floor(p.z() * inverse_leaf)));
    };
    const Eigen::Array3i min_b = cell(bounds.min);
    const Eigen::Array3i max_b = cell(bounds.max);
    const Eigen::Array3<int64_t> div = (max_b - min_b).cast<int64_t>() + 1;
    const double voxels =
        static_cast<double>(div.x()) * static_cast<double>(div.y()) * static_cast<double>(div.z());
    if (!(voxels < 9.0e18)) {
        throw InvalidArgument("uniform_keypoints: radius " + std::to_string(params.radius) +
                              " gives a voxel lattice too large to index");
    }

    // One pass in index order over an open-addressing table voxel -> (kept point, its distance):
    // a point replaces the kept one only when strictly closer, so the first of equals stays,
    // exactly PCL's order of comparisons (which walks the points in index order too).
    const std::size_t n = cloud.size();
    std::size_t capacity = 1024;
    while (capacity < 2 * n) capacity *= 2;
    const std::size_t mask = capacity - 1;
    constexpr int64_t kEmpty = -1;
    struct Slot {
        int64_t key;
        int index;
        float distance;
    };
    std::vector<Slot> table(capacity, Slot{kEmpty, -1, 0.0f});
    const float leaf = params.radius;
    std::size_t occupied = 0;
    for (std::size_t i = 0; i < n; ++i) {
        const Eigen::Vector3f& p = cloud.positions[i];
        if (!is_finite(p)) continue;
        const Eigen::Array3i ijk = cell(p);
        const Eigen::Array3<int64_t> c = (ijk - min_b).cast<int64_t>();
        const int64_t key = c.x() + div.x() * (c.y() + div.y() * c.z());
        // splitmix64 finaliser: voxel keys of a scan are dense runs, which a plain modulo
        // would cluster.
        auto h = static_cast<uint64_t>(key);
        h = (h ^ (h >> 30)) * 0xbf58476d1ce4e5b9ULL;
        h = (h ^ (h >> 27)) * 0x94d049bb133111ebULL;
        h ^= h >> 31;
        std::size_t s = static_cast<std::size_t>(h) & mask;
        while (table[s].key != kEmpty && table[s].key != key) s = (s + 1) & mask;
        Slot& slot = table[s];
        const Eigen::Vector3f center((static_cast<float>(ijk.x()) + 0.5f) * leaf,
                                     (static_cast<float>(ijk.y()) + 0.5f) * leaf,
                                     (static_cast<float>(ijk.z()) + 0.5f) * leaf);
        const float d = pcl_center_distance(p, center);
        if (slot.key == kEmpty) {
            slot = Slot{key, static_cast<int>(i), d};
            ++occupied;
        } else if (d < slot.distance) {
            slot.index = static_cast<int>(i);
            slot.distance = d;
        }
    }
    Indices kept;
    kept.reserve(occupied);
    for (const Slot& slot : table)
        if (slot.key != kEmpty) kept.push_back(slot.index);
    std::sort(kept.begin(), kept.end());
    return kept;
}

}  // namespace pointkit
