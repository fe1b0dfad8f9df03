// SPDX-License-Identifier: BSD-3-Clause
// The scratch block cache (core/detail/scratch_allocator.hpp explains the design).
#include "pointkit/core/scratch_memory.hpp"

#include <array>
#include <bit>
#include <mutex>
#include <vector>

#include "core/detail/scratch_allocator.hpp"

namespace pointkit {

namespace detail {

namespace {

constexpr int kMinLog2 = std::countr_zero(kScratchMinBytes);  // 16
/// Blocks above 2^kMaxLog2 bytes are never cached (and class arithmetic cannot overflow).
constexpr int kMaxLog2 = 48;
constexpr std::size_t kClassesPerOctave = 4;
constexpr std::size_t kClasses = (kMaxLog2 - kMinLog2 + 1) * kClassesPerOctave;
constexpr std::size_t kUncached = kClasses;

struct Pool {
    std::mutex mutex;
    std::array<std::vector<void*>, kClasses> free;  // per class, LIFO
    std::size_t retained_bytes = 0;
    std::size_t retained_blocks = 0;
    std::size_t limit = kDefaultScratchMemoryLimit;
    std::uint64_t reused = 0;
    std::uint64_t obtained = 0;
};

/// Never destroyed: vectors in static objects may free their blocks during exit, after a pool
/// with static storage would have been destroyed. Reachable from here, so not a leak.
Pool& pool() {
    static Pool* const p = new Pool;
    return *p;
}

std::size_t class_bytes(std::size_t index) {
    const std::size_t log2 = kMinLog2 + index / kClassesPerOctave;
    return (kClassesPerOctave + index % kClassesPerOctave) << (log2 - 2);
}

void system_free(void* p) noexcept { ::operator delete (p, std::align_val_t{kScratchAlignment}); }

/// Takes blocks off the lists (largest classes first) until at most `keep` bytes remain;
/// returns them, to be freed outside the lock.
std::vector<void*> take_over(Pool& p, std::size_t keep) {
    std::vector<void*> out;
    for (std::size_t c = kClasses; c-- > 0 && p.retained_bytes > keep;) {
        auto& list = p.free[c];
        while (!list.empty() && p.retained_bytes > keep) {
            out.push_back(list.back());
            list.pop_back();
            p.retained_bytes -= class_bytes(c);
            --p.retained_blocks;
        }
    }
    return out;
}

}  // namespace

ScratchClass scratch_class(std::size_t bytes) {
    if (bytes > (std::size_t{1} << kMaxLog2)) return {kUncached, bytes};
    // Round up to a multiple of a quarter of the request's octave; a request just below 2^(k+1)
    // rounds to 2^(k+1), the first class of the next octave.
    const int log2 = std::bit_width(bytes) - 1;
    const std::size_t step = std::size_t{1} << (log2 - 2);
    const std::size_t rounded = (bytes + step - 1) & ~(step - 1);
    const int rlog2 = std::bit_width(rounded) - 1;
    const std::size_t quarter = (rounded >> (rlog2 - 2)) - kClassesPerOctave;
    return {static_cast<std::size_t>(rlog2 - kMinLog2) * kClassesPerOctave + quarter, rounded};
}

void* scratch_allocate(std::size_t bytes) {
    const ScratchClass c = scratch_class(bytes);
    if (c.index != kUncached) {
        Pool& p = pool();
        const std::lock_guard<std::mutex> lock(p.mutex);
        auto& list = p.free[c.index];
        if (!list.empty()) {
            void* block = list.back();
            list.pop_back();
            p.retained_bytes -= c.bytes;
            --p.retained_blocks;
            ++p.reused;
            return block;
        }
        ++p.obtained;
    }
    return ::operator new (c.bytes, std::align_val_t{kScratchAlignment});
}

void scratch_deallocate(void* block, std::size_t bytes) noexcept {
    if (block == nullptr) return;
    const ScratchClass c = scratch_class(bytes);
    if (c.index != kUncached) {
        Pool& p = pool();
        const std::lock_guard<std::mutex> lock(p.mutex);
        if (p.retained_bytes + c.bytes <= p.limit) {
            try {
                p.free[c.index].push_back(block);
                p.retained_bytes += c.bytes;
                ++p.retained_blocks;
                return;
            } catch (const std::bad_alloc&) {
                // No room for the list entry: the block goes back to the system.
            }
        }
    }
    system_free(block);
}

}  // namespace detail

std::size_t release_scratch_memory() {
    detail::Pool& p = detail::pool();
    std::vector<void*> blocks;
    std::size_t released = 0;
    {
        const std::lock_guard<std::mutex> lock(p.mutex);
        released = p.retained_bytes;
        blocks = detail::take_over(p, 0);
        for (auto& list : p.free) list.shrink_to_fit();
    }
    for (void* b : blocks) detail::system_free(b);
    return released;
}

void set_scratch_memory_limit(std::size_t bytes) {
    detail::Pool& p = detail::pool();
    std::vector<void*> blocks;
    {
        const std::lock_guard<std::mutex> lock(p.mutex);
        p.limit = bytes;
        blocks = detail::take_over(p, bytes);
    }
    for (void* b : blocks) detail::system_free(b);
}

std::size_t scratch_memory_limit() {
    detail::Pool& p = detail::pool();
    const std::lock_guard<std::mutex> lock(p.mutex);
    return p.limit;
}

ScratchMemoryStats scratch_memory_stats() {
    detail::Pool& p = detail::pool();
    const std::lock_guard<std::mutex> lock(p.mutex);
    return {.retained_bytes = p.retained_bytes,
            .retained_blocks = p.retained_blocks,
            .limit_bytes = p.limit,
            .reused = p.reused,
            .obtained = p.obtained};
}

}  // namespace pointkit
