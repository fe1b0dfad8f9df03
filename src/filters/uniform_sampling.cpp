// SPDX-License-Identifier: BSD-3-Clause
#include "pointkit/filters/uniform_sampling.hpp"

#include <algorithm>
#include <cmath>
#include <string>

#include "filters/detail/voxel_lattice.hpp"
#include "pointkit/core/parallel.hpp"

namespace pointkit {

namespace {

// PCL 1.13 compares (p - c).squaredNorm() on 4-vectors whose fourth coordinates are 1 (the
// point) and 0 (the centre), and Eigen's SSE reduction adds (x² + z²) + (y² + 1). The constant 1
// swallows the low bits of small distances, so many "ties" exist only in this arithmetic;
// reproducing it exactly is what makes the kept indices identical to PCL's.
float pcl_center_distance(const Eigen::Vector3f& p, const Eigen::Vector3f& c) {
    const float dx = p.x() - c.x();
    const float dy = p.y() - c.y();
    const float dz = p.z() - c.z();
    const float xz = dx * dx + dz * dz;
    const float y1 = dy * dy + 1.0f;
    return xz + y1;
}

}  // namespace

Indices uniform_sampling(const PointCloud& cloud, const UniformSamplingParams& params) {
    const Eigen::Vector3f leaf = Eigen::Vector3f::Constant(params.leaf_size);
    filters_detail::check_leaf_size(leaf, "uniform_sampling");
    cloud.validate();
    const Bounds bounds = compute_bounds(cloud);
    if (bounds.empty()) return {};
    const auto lattice = filters_detail::make_lattice(bounds, leaf, "uniform_sampling");
    filters_detail::VoxelScratch& scratch = filters_detail::voxel_scratch();
    filters_detail::sorted_voxel_pairs(cloud, lattice, params.threads, scratch);
    const std::vector<uint64_t>& pairs = scratch.pairs;

    std::vector<std::size_t> starts;
    starts.reserve(pairs.size() / 4 + 2);
    for (std::size_t b = 0; b < pairs.size();) {
        const uint32_t key = filters_detail::pair_key(pairs[b]);
        std::size_t e = b + 1;
        while (e < pairs.size() && filters_detail::pair_key(pairs[e]) == key) ++e;
        starts.push_back(b);
        b = e;
    }
    starts.push_back(pairs.size());
    const std::size_t voxels = starts.size() - 1;

    Indices kept(voxels);
    const float leaf_f = params.leaf_size;
    parallel_for(
        0, static_cast<int64_t>(voxels),
        [&](int64_t v) {
            const std::size_t b = starts[static_cast<std::size_t>(v)];
            const std::size_t e = starts[static_cast<std::size_t>(v) + 1];
            int best = filters_detail::pair_index(pairs[b]);
            if (e - b > 1) {
                const Eigen::Vector3f& p0 = cloud.positions[static_cast<std::size_t>(best)];
                const Eigen::Array3i ijk = lattice.cell(p0);
                const Eigen::Vector3f center((static_cast<float>(ijk.x()) + 0.5f) * leaf_f,
                                             (static_cast<float>(ijk.y()) + 0.5f) * leaf_f,
                                             (static_cast<float>(ijk.z()) + 0.5f) * leaf_f);
                float best_d = pcl_center_distance(p0, center);
                // Members are in index order, so strict < keeps the first of equals, as PCL.
                for (std::size_t m = b + 1; m < e; ++m) {
                    const int i = filters_detail::pair_index(pairs[m]);
                    const float d =
                        pcl_center_distance(cloud.positions[static_cast<std::size_t>(i)], center);
                    if (d < best_d) {
                        best_d = d;
                        best = i;
                    }
                }
            }
            kept[static_cast<std::size_t>(v)] = best;
        },
        {.threads = params.threads, .grain = 1024});
    scratch.trim();
    std::sort(kept.begin(), kept.end());
    return kept;
}

}  // namespace pointkit
