// SPDX-License-Identifier: BSD-3-Clause
#include "pointkit/filters/voxel_grid.hpp"

#include <string>

#include "filters/detail/voxel_lattice.hpp"
#include "pointkit/core/error.hpp"
#include "pointkit/core/parallel.hpp"

namespace pointkit {

PointCloud voxel_grid(const PointCloud& cloud, const VoxelGridParams& params) {
    filters_detail::check_leaf_size(params.leaf_size, "voxel_grid");
    if (params.min_points_per_voxel < 1) {
        throw InvalidArgument("voxel_grid: min_points_per_voxel " +
                              std::to_string(params.min_points_per_voxel) + " must be >= 1");
    }
    cloud.validate();
    PointCloud out;
    const Bounds bounds = compute_bounds(cloud);
    if (bounds.empty()) {
        filters_detail::AttributeAverager(cloud, out, 0);
        return out;
    }
    const auto lattice = filters_detail::make_lattice(bounds, params.leaf_size, "voxel_grid");
    filters_detail::VoxelScratch& scratch = filters_detail::voxel_scratch();
    filters_detail::sorted_voxel_pairs(cloud, lattice, params.threads, scratch);
    const std::vector<uint64_t>& pairs = scratch.pairs;

    // Runs of equal keys are the occupied voxels; keep those with enough points.
    std::vector<std::size_t> starts;
    starts.reserve(pairs.size() / 4 + 1);
    const auto min_points = static_cast<std::size_t>(params.min_points_per_voxel);
    for (std::size_t b = 0; b < pairs.size();) {
        const uint32_t key = filters_detail::pair_key(pairs[b]);
        std::size_t e = b + 1;
        while (e < pairs.size() && filters_detail::pair_key(pairs[e]) == key) ++e;
        if (e - b >= min_points) {
            starts.push_back(b);
            starts.push_back(e);
        }
        b = e;
    }
    const std::size_t voxels = starts.size() / 2;
    const filters_detail::AttributeAverager averager(cloud, out, voxels);
    parallel_for(0, static_cast<int64_t>(voxels),
                 [&](int64_t v) {
                     const std::size_t b = starts[2 * static_cast<std::size_t>(v)];
                     const std::size_t e = starts[2 * static_cast<std::size_t>(v) + 1];
                     averager.average(std::span<const uint64_t>(pairs.data() + b, e - b),
                                      static_cast<std::size_t>(v));
                 },
                 {.threads = params.threads, .grain = 512});
    scratch.trim();
    return out;
}

}  // namespace pointkit
