// SPDX-License-Identifier: BSD-3-Clause
#include "pointkit/features/grsd.hpp"

#include <algorithm>
#include <array>
#include <cmath>
#include <cstdint>
#include <string>
#include <unordered_map>
#include <vector>

#include "pointkit/core/error.hpp"
#include "pointkit/features/rsd.hpp"

namespace pointkit {

namespace {

constexpr int kClasses = 6;  // five surface types and "empty"

struct Cell {
    int64_t key;
    int point;
};

int64_t pack(int64_t i, int64_t j, int64_t k) {
    // 21 bits per axis (offset), ample for any grid PCL's int indices allow.
    constexpr int64_t kOff = int64_t{1} << 20;
    return ((i + kOff) << 42) | ((j + kOff) << 21) | (k + kOff);
}

}  // namespace

RsdSurfaceType rsd_surface_type(float r_min, float r_max) {
    if (r_min > 0.100) return RsdSurfaceType::kPlane;
    if (r_max > 0.175) return RsdSurfaceType::kCylinder;
    if (r_min < 0.015) return RsdSurfaceType::kNoiseOrCorner;
    if (r_max - r_min < 0.050) return RsdSurfaceType::kSphere;
    return RsdSurfaceType::kEdge;
}

DescriptorResult compute_grsd(const PointCloud& cloud, const KdTree& tree,
                              const GrsdParams& params) {
    if (!(params.width > 0.0f && std::isfinite(params.width)))
        throw InvalidArgument("compute_grsd: width must be finite and > 0, got " +
                              std::to_string(params.width));
    DescriptorResult result;
    result.descriptors = Descriptors("grsd", kGrsdSize, 1);

    // Voxel grid as pcl::VoxelGrid: cell floor(p * (1 / width)) in float.
    const float inv = 1.0f / params.width;
    std::vector<std::array<int, 3>> ijk;
    std::vector<int> members;
    for (std::size_t i = 0; i < cloud.size(); ++i) {
        const Eigen::Vector3f& p = cloud.positions[i];
        if (!is_finite(p)) continue;
        ijk.push_back({static_cast<int>(std::floor(p.x() * inv)),
                       static_cast<int>(std::floor(p.y() * inv)),
                       static_cast<int>(std::floor(p.z() * inv))});
        members.push_back(static_cast<int>(i));
    }
    if (members.empty()) {
        result.descriptors.set_invalid(0);
        result.invalid = 1;
        return result;
    }
    // Voxel order: z slowest, then y, then x (PCL's index (ijk - min) . divb_mul).
    std::vector<std::size_t> order(members.size());
    for (std::size_t k = 0; k < order.size(); ++k) order[k] = k;
    std::stable_sort(order.begin(), order.end(), [&](std::size_t a, std::size_t b) {
        const auto& A = ijk[a];
        const auto& B = ijk[b];
        if (A[2] != B[2]) return A[2] < B[2];
        if (A[1] != B[1]) return A[1] < B[1];
        return A[0] < B[0];
    });
    PointCloud centroids;
    std::unordered_map<int64_t, int> cell_of;
    for (std::size_t s = 0; s < order.size();) {
        std::size_t e = s;
        Eigen::Vector3d sum = Eigen::Vector3d::Zero();
        while (e < order.size() && ijk[order[e]] == ijk[order[s]]) {
            sum += cloud.positions[static_cast<std::size_t>(members[order[e]])].cast<double>();
            ++e;
        }
        centroids.positions.push_back((sum / static_cast<double>(e - s)).cast<float>());
        s = e;
    }
    centroids.width = static_cast<uint32_t>(centroids.size());
    // PCL looks neighbours up from the cell of each centroid.
    std::vector<std::array<int, 3>> cell(centroids.size());
    for (std::size_t v = 0; v < centroids.size(); ++v) {
        const Eigen::Vector3f& c = centroids.positions[v];
        cell[v] = {static_cast<int>(std::floor(c.x() * inv)),
                   static_cast<int>(std::floor(c.y() * inv)),
                   static_cast<int>(std::floor(c.z() * inv))};
        cell_of.emplace(pack(cell[v][0], cell[v][1], cell[v][2]), static_cast<int>(v));
    }

    const RsdResult rsd = compute_rsd(centroids, cloud, tree,
                                      {.radius = params.width,
                                       .subdivisions = params.subdivisions,
                                       .plane_radius = params.plane_radius,
                                       .threads = params.threads});
    std::vector<int> type(centroids.size());
    for (std::size_t v = 0; v < centroids.size(); ++v) {
        const auto r = rsd.radii.row(v);
        type[v] = static_cast<int>(rsd_surface_type(r[0], r[1]));
    }

    std::array<std::array<int64_t, kClasses>, kClasses> t{};
    for (std::size_t v = 0; v < centroids.size(); ++v) {
        for (int dz = -1; dz <= 1; ++dz)
            for (int dy = -1; dy <= 1; ++dy)
                for (int dx = -1; dx <= 1; ++dx) {
                    if (dx == 0 && dy == 0 && dz == 0) continue;
                    const auto it =
                        cell_of.find(pack(cell[v][0] + dx, cell[v][1] + dy, cell[v][2] + dz));
                    const int nt = it == cell_of.end() ? static_cast<int>(RsdSurfaceType::kEmpty)
                                                       : type[static_cast<std::size_t>(it->second)];
                    ++t[static_cast<std::size_t>(type[v])][static_cast<std::size_t>(nt)];
                }
    }
    std::span<float> out = result.descriptors.row(0);
    std::size_t k = 0;
    for (std::size_t i = 0; i < kClasses; ++i)
        for (std::size_t j = i; j < kClasses; ++j) out[k++] = static_cast<float>(t[i][j] + t[j][i]);
    return result;
}

}  // namespace pointkit
