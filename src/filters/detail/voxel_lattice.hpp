// SPDX-License-Identifier: BSD-3-Clause
#pragma once
// Shared voxel machinery of the grid filters: PCL's voxel index convention, the overflow check,
// a stable parallel radix sort of (voxel, point) pairs, and attribute averaging.

#include <cstdint>
#include <span>
#include <string_view>
#include <vector>

#include "pointkit/core/point_cloud.hpp"

namespace pointkit::filters_detail {

/// A voxel lattice laid over the bounds of a cloud, with PCL's conventions (pcl::VoxelGrid):
/// ijk = floor(p * inverse_leaf) in float, key = (i - min.x) + (j - min.y) * div.x +
/// (k - min.z) * div.x * div.y.
struct VoxelLattice {
    Eigen::Array3f inverse_leaf;
    Eigen::Array3i min_b;
    Eigen::Array3i div_b;
    int key_bits = 0;  ///< bits needed by the largest key

    [[nodiscard]] Eigen::Array3i cell(const Eigen::Vector3f& p) const {
        return {static_cast<int>(std::floor(p.x() * inverse_leaf.x())),
                static_cast<int>(std::floor(p.y() * inverse_leaf.y())),
                static_cast<int>(std::floor(p.z() * inverse_leaf.z()))};
    }
    [[nodiscard]] uint32_t key(const Eigen::Vector3f& p) const {
        const Eigen::Array3i c = cell(p) - min_b;
        return static_cast<uint32_t>(c.x()) +
               static_cast<uint32_t>(div_b.x()) *
                   (static_cast<uint32_t>(c.y()) +
                    static_cast<uint32_t>(div_b.y()) * static_cast<uint32_t>(c.z()));
    }
};

/// Validates `leaf_size` (each > 0 and finite; InvalidArgument naming `who` and the value) and
/// builds the lattice over `bounds` (must be non-empty). Throws InvalidArgument, naming the leaf
/// size and the bounds, when PCL's overflow test fails or the keys would not fit 32 bits.
[[nodiscard]] VoxelLattice make_lattice(const Bounds& bounds, const Eigen::Vector3f& leaf_size,
                                        std::string_view who);

/// Throws InvalidArgument unless every component of `leaf_size` is finite and > 0.
void check_leaf_size(const Eigen::Vector3f& leaf_size, std::string_view who);

/// Per-thread buffers reused across calls: large filters allocate the same few megabytes on
/// every call, and on first touch the page faults cost more than the sort itself.
struct VoxelScratch {
    std::vector<uint64_t> pairs;
    std::vector<uint64_t> tmp;
    /// Frees the buffers when they exceed the retention limit (so a huge cloud does not pin
    /// its memory for the thread's lifetime).
    void trim();
};
[[nodiscard]] VoxelScratch& voxel_scratch();

/// Fills scratch.pairs with (key << 32 | point index) for every finite point, sorted by key
/// and, within a key, by index.
void sorted_voxel_pairs(const PointCloud& cloud, const VoxelLattice& lattice, int threads,
                        VoxelScratch& scratch);

[[nodiscard]] inline uint32_t pair_key(uint64_t pair) { return static_cast<uint32_t>(pair >> 32); }
[[nodiscard]] inline int pair_index(uint64_t pair) {
    return static_cast<int>(static_cast<uint32_t>(pair));
}

/// Averages the attributes of the points `members` into slot `out_index` of `out`, which has
/// been sized (with the same attributes present as `cloud`). Conventions: see voxel_grid.hpp.
class AttributeAverager {
  public:
    /// Prepares `out` with `size` points and the attributes `cloud` has.
    AttributeAverager(const PointCloud& cloud, PointCloud& out, std::size_t size);
    /// Thread-safe for distinct out_index values.
    void average(std::span<const int> members, std::size_t out_index) const;
    /// The same, with the members given as sorted voxel pairs (index in the low 32 bits).
    void average(std::span<const uint64_t> pairs, std::size_t out_index) const;

  private:
    template <typename Members>
    void average_impl(const Members& members, std::size_t out_index) const;
    const PointCloud& cloud_;
    PointCloud& out_;
};

}  // namespace pointkit::filters_detail
