// SPDX-License-Identifier: BSD-3-Clause
#pragma once
/// @file
/// A candidate neighbour packed into one integer, shared by the k-d tree and the k-NN graph so
/// that both order candidates, and break ties, the same way.

#include <bit>
#include <cstdint>

namespace pointkit::detail {

/// (squared distance bits << 32 | point index). Distances are >= 0, so the bits order like the
/// floats and one integer comparison orders candidates by distance with ties broken by index.
using Key = uint64_t;
inline Key make_key(float sq_dist, int index) {
    return (static_cast<Key>(std::bit_cast<uint32_t>(sq_dist)) << 32) |
           static_cast<uint32_t>(index);
}
inline float key_dist(Key k) { return std::bit_cast<float>(static_cast<uint32_t>(k >> 32)); }
inline int key_index(Key k) { return static_cast<int>(static_cast<uint32_t>(k)); }

}  // namespace pointkit::detail
