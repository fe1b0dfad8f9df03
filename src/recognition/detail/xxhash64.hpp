// SPDX-License-Identifier: BSD-3-Clause
#pragma once
// The per-section checksum of the model library file: XXH64 with seed 0, from Debian's xxHash
// (libxxhash-dev), inlined so that nothing links against it. A library file's checksums are
// part of its format: tests/unit/recognition pins the function to xxHash's reference vectors.

#include <cstddef>
#include <cstdint>

#define XXH_INLINE_ALL
#include <xxhash.h>

namespace pointkit::detail {

[[nodiscard]] inline uint64_t xxhash64(const void* data, std::size_t size, uint64_t seed = 0) {
    return static_cast<uint64_t>(XXH64(data, size, static_cast<XXH64_hash_t>(seed)));
}

}  // namespace pointkit::detail
