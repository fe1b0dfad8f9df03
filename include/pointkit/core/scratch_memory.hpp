// SPDX-License-Identifier: BSD-3-Clause
#pragma once
/// @file
/// pointkit's cache of large scratch buffers. Registration (ICP, GICP), the k-d tree and the
/// k-nearest-neighbour passes allocate several megabytes of working memory per call. Freed
/// blocks of 64 KiB and more are kept in a process-wide cache and handed to the next call that
/// needs a block of the same size class, instead of going back to the C library: glibc may
/// return freed memory to the kernel, and every page of it then faults back in on the next call
/// (about 10 µs a page on a virtual machine, 10-20 ms per ICP call on a 66k-point scene). The
/// cache holds at most scratch_memory_limit() bytes of unused blocks (256 MiB by default);
/// blocks freed beyond that go back to the system at once. Results never depend on the cache.
/// All functions are thread-safe.

#include <cstddef>
#include <cstdint>

namespace pointkit {

/// Default of set_scratch_memory_limit() [bytes].
inline constexpr std::size_t kDefaultScratchMemoryLimit = std::size_t{256} << 20;

/// State of the scratch cache.
struct ScratchMemoryStats {
    std::size_t retained_bytes = 0;   ///< bytes of unused blocks held by the cache
    std::size_t retained_blocks = 0;  ///< number of those blocks
    std::size_t limit_bytes = 0;      ///< scratch_memory_limit()
    std::uint64_t reused = 0;         ///< large allocations served from the cache since the start
    std::uint64_t obtained = 0;       ///< large allocations that had to ask the system
};

/// Gives every unused cached block back to the system; returns the bytes released. Blocks in
/// use are not affected (they return to the cache when freed, up to the limit).
std::size_t release_scratch_memory();

/// Sets the most bytes of unused blocks the cache keeps (0 disables it: every block goes back
/// to the system when freed). Blocks over a lowered limit are released at once.
void set_scratch_memory_limit(std::size_t bytes);

/// The current limit [bytes] (kDefaultScratchMemoryLimit unless set).
[[nodiscard]] std::size_t scratch_memory_limit();

/// Counters and sizes of the cache.
[[nodiscard]] ScratchMemoryStats scratch_memory_stats();

}  // namespace pointkit
