// SPDX-License-Identifier: BSD-3-Clause
#include "pointkit/features/grsd.hpp"

#include <algorithm>
#include <array>
#include <cmath>
#include <cstdint>
#include <limits>
#include <string>
#include <unordered_map>
#include <utility>
#include <vector>

#include "detail/rsd_core.hpp"
#include "pointkit/core/error.hpp"
#include "pointkit/core/parallel.hpp"
#include "pointkit/features/rsd.hpp"

namespace pointkit {

namespace {

constexpr int kClasses = 6;  // five surface types and "empty"
/// Fewer voxels than this run on one thread: their RSDs take a few milliseconds, less than
/// waking a second thread costs on a loaded machine (measured: 2 threads 1.5-2.5x slower than
/// 1 on the bench clouds' ~1 500 voxels at load 10-15 on 2 cores). Results never depend on it.
constexpr std::size_t kParallelVoxels = 8192;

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
    if (tree.source_size() != cloud.size())
        throw InvalidArgument("compute_grsd: the k-d tree is over " +
                              std::to_string(tree.source_size()) + " points, the cloud has " +
                              std::to_string(cloud.size()));
    return compute_grsd(cloud, params);
}

DescriptorResult compute_grsd(const PointCloud& cloud, const GrsdParams& params) {
    detail::check_rsd_params("compute_grsd", "width", params.width, params.subdivisions,
                             params.plane_radius);
    if (!cloud.empty() && !cloud.has_normals())
        throw InvalidArgument("compute_grsd: the cloud has no normals");
    DescriptorResult result;
    result.descriptors = Descriptors("grsd", kGrsdSize, 1);

    // Voxel grid as pcl::VoxelGrid: cell floor(p * (1 / width)) in float.
    const float inv = 1.0f / params.width;
    const auto cell_index = [inv](float x) { return static_cast<int>(std::floor(x * inv)); };
    // (voxel key in z, y, x order, point) pairs: sorting them is a stable sort by voxel.
    std::vector<std::pair<int64_t, int>> keyed;
    keyed.reserve(cloud.size());
    for (std::size_t i = 0; i < cloud.size(); ++i) {
        const Eigen::Vector3f& p = cloud.positions[i];
        if (!is_finite(p)) continue;
        keyed.emplace_back(pack(cell_index(p.z()), cell_index(p.y()), cell_index(p.x())),
                           static_cast<int>(i));
    }
    if (keyed.empty()) {
        result.descriptors.set_invalid(0);
        result.invalid = 1;
        return result;
    }
    // Voxel order: z slowest, then y, then x (PCL's index (ijk - min) . divb_mul).
    std::sort(keyed.begin(), keyed.end());
    PointCloud centroids;
    // The points of voxel v are keyed[first[v] .. first[v + 1]); voxel_of maps a voxel key to v.
    std::vector<std::size_t> first;
    std::unordered_map<int64_t, int> voxel_of;
    voxel_of.reserve(keyed.size());
    for (std::size_t s = 0; s < keyed.size();) {
        std::size_t e = s;
        Eigen::Vector3d sum = Eigen::Vector3d::Zero();
        while (e < keyed.size() && keyed[e].first == keyed[s].first) {
            sum += cloud.positions[static_cast<std::size_t>(keyed[e].second)].cast<double>();
            ++e;
        }
        voxel_of.emplace(keyed[s].first, static_cast<int>(centroids.size()));
        first.push_back(s);
        centroids.positions.push_back((sum / static_cast<double>(e - s)).cast<float>());
        s = e;
    }
    first.push_back(keyed.size());
    const std::size_t nv = centroids.size();
    // PCL looks neighbours up from the cell of each centroid.
    std::unordered_map<int64_t, int> cell_of;
    cell_of.reserve(nv);
    std::vector<std::array<int, 3>> cell(nv);
    for (std::size_t v = 0; v < nv; ++v) {
        const Eigen::Vector3f& c = centroids.positions[v];
        cell[v] = {cell_index(c.x()), cell_index(c.y()), cell_index(c.z())};
        cell_of.emplace(pack(cell[v][0], cell[v][1], cell[v][2]), static_cast<int>(v));
    }
    // The points in voxel order, for the neighbour scans.
    std::vector<Eigen::Vector3f> sorted(keyed.size());
    std::vector<int> sorted_index(keyed.size());
    for (std::size_t k = 0; k < keyed.size(); ++k) {
        sorted_index[k] = keyed[k].second;
        sorted[k] = cloud.positions[static_cast<std::size_t>(keyed[k].second)];
    }

    // RSD of each centroid over the cloud, radius `width` (PCL's RSDEstimation on the
    // downsampled cloud with the full cloud as search surface). The neighbours are gathered
    // from the voxels instead of a k-d tree: the set is the one a radius search finds (float
    // squared distance (q - p).(q - p) summed x, y, z, strictly below width^2), and
    // rsd_radii does not depend on the order.
    const float r2 = params.width * params.width;
    const float w = params.width;
    // A point with d2 < r2 is closer than `width` along each axis (float rounding is
    // monotone), so its voxel index lies between those of nextafter-rounded c -/+ width.
    const auto lo_cell = [&](float c) {
        return cell_index(std::nextafter(c - w, -std::numeric_limits<float>::infinity()));
    };
    const auto hi_cell = [&](float c) {
        return cell_index(std::nextafter(c + w, std::numeric_limits<float>::infinity()));
    };
    Descriptors radii("rsd", kRsdSize, nv);
    parallel_for(0, static_cast<int64_t>(nv),
                 [&](int64_t row) {
                     const auto v = static_cast<std::size_t>(row);
                     const Eigen::Vector3f q = centroids.positions[v];
                     thread_local Indices nn;
                     thread_local std::vector<float> d2;
                     nn.clear();
                     d2.clear();
                     const int x0 = lo_cell(q.x()), x1 = hi_cell(q.x());
                     const int y0 = lo_cell(q.y()), y1 = hi_cell(q.y());
                     const int z0 = lo_cell(q.z()), z1 = hi_cell(q.z());
                     for (int z = z0; z <= z1; ++z)
                         for (int y = y0; y <= y1; ++y)
                             for (int x = x0; x <= x1; ++x) {
                                 const auto it = voxel_of.find(pack(z, y, x));
                                 if (it == voxel_of.end()) continue;
                                 const auto u = static_cast<std::size_t>(it->second);
                                 for (std::size_t k = first[u]; k < first[u + 1]; ++k) {
                                     const Eigen::Vector3f& p = sorted[k];
                                     const float dx = q.x() - p.x();
                                     const float dy = q.y() - p.y();
                                     const float dz = q.z() - p.z();
                                     float dist = dx * dx;
                                     dist += dy * dy;
                                     dist += dz * dz;
                                     if (dist < r2) {
                                         nn.push_back(sorted_index[k]);
                                         d2.push_back(dist);
                                     }
                                 }
                             }
                     detail::rsd_radii(nn, d2, cloud.normals, params.subdivisions, params.width,
                                       params.plane_radius, radii.row(v).data(), {});
                 },
                 {.threads = nv < kParallelVoxels ? 1 : params.threads, .grain = 64});
    std::vector<int> type(nv);
    for (std::size_t v = 0; v < nv; ++v) {
        const auto r = radii.row(v);
        type[v] = static_cast<int>(rsd_surface_type(r[0], r[1]));
    }

    std::array<std::array<int64_t, kClasses>, kClasses> t{};
    for (std::size_t v = 0; v < nv; ++v) {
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
