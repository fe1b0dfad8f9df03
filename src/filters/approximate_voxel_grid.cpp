// SPDX-License-Identifier: BSD-3-Clause
#include "pointkit/filters/approximate_voxel_grid.hpp"

#include <array>
#include <cmath>
#include <vector>

#include "filters/detail/voxel_lattice.hpp"

namespace pointkit {

namespace {

// PCL's hash multipliers (approximate_voxel_grid.hpp).
constexpr uint32_t kHashX = 7171;
constexpr uint32_t kHashY = 3079;
constexpr uint32_t kHashZ = 4231;

struct Slot {
    Eigen::Array3i cell = Eigen::Array3i::Zero();
    Indices members;
};

}  // namespace

PointCloud approximate_voxel_grid(const PointCloud& cloud,
                                  const ApproximateVoxelGridParams& params) {
    filters_detail::check_leaf_size(params.leaf_size, "approximate_voxel_grid");
    cloud.validate();
    const Eigen::Array3f inverse_leaf = Eigen::Array3f::Ones() / params.leaf_size.array();

    // The hashing pass is inherently sequential (each flush depends on all earlier points), so
    // it records only the member lists; averaging happens afterwards.
    std::vector<Slot> table(kApproximateVoxelHashSize);
    std::vector<Indices> voxels;
    for (std::size_t i = 0; i < cloud.size(); ++i) {
        const Eigen::Vector3f& p = cloud.positions[i];
        if (!is_finite(p)) continue;
        const Eigen::Array3i c(static_cast<int>(std::floor(p.x() * inverse_leaf.x())),
                               static_cast<int>(std::floor(p.y() * inverse_leaf.y())),
                               static_cast<int>(std::floor(p.z() * inverse_leaf.z())));
        // Unsigned arithmetic wraps exactly like PCL's int arithmetic does in practice.
        const uint32_t hash =
            (static_cast<uint32_t>(c.x()) * kHashX + static_cast<uint32_t>(c.y()) * kHashY +
             static_cast<uint32_t>(c.z()) * kHashZ) &
            (kApproximateVoxelHashSize - 1);
        Slot& slot = table[hash];
        if (!slot.members.empty() && (slot.cell != c).any()) {
            voxels.push_back(std::move(slot.members));
            slot.members.clear();
        }
        slot.cell = c;
        slot.members.push_back(static_cast<int>(i));
    }
    for (Slot& slot : table)
        if (!slot.members.empty()) voxels.push_back(std::move(slot.members));

    PointCloud out;
    const filters_detail::AttributeAverager averager(cloud, out, voxels.size());
    for (std::size_t v = 0; v < voxels.size(); ++v) averager.average(voxels[v], v);
    return out;
}

}  // namespace pointkit
