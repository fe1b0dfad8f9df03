// SPDX-License-Identifier: BSD-3-Clause
#pragma once
// An allocator for the large per-call buffers of pointkit's algorithms (ScratchVector<T> is a
// std::vector using it). Blocks of kScratchMinBytes and more come from a process-wide cache of
// previously freed blocks (include/pointkit/core/scratch_memory.hpp); smaller ones go to
// operator new as with std::allocator.
//
// Why: ICP on a 66k-point cloud allocates about 7 MB of buffers and frees them at the end of the
// call. Whether glibc keeps that memory depends on what the process did in between (its trim and
// mmap thresholds move with the history of the heap, and OpenMP threads have their own arenas),
// and when it has returned it to the kernel, the next call page-faults every page back in: 1700
// minor faults, about 17 ms of a 50 ms ICP call on this project's virtual machine. Caching the
// blocks ourselves makes repeated calls fault-free whatever the heap state, without changing
// process-wide malloc settings (mallopt), which would belong to the application.
//
// Design, kept small: size classes are quarter powers of two (2^k, 1.25 2^k, 1.5 2^k,
// 1.75 2^k), so a block is at most 25% larger than its request and deallocate() recomputes the
// class from the element count alone. Each class keeps a LIFO list of free blocks (the most
// recently used, warmest one is reused first). One mutex guards the lists: a call makes tens of
// such allocations, each of which then touches megabytes, so the lock is never contended in
// practice. Blocks are 64-byte aligned (a cache line).

#include <cstddef>
#include <limits>
#include <new>
#include <vector>

namespace pointkit::detail {

/// Smallest request [bytes] served from the cache.
inline constexpr std::size_t kScratchMinBytes = std::size_t{64} << 10;
/// Alignment of a cached block [bytes].
inline constexpr std::size_t kScratchAlignment = 64;

/// The size class of a request of `bytes` >= kScratchMinBytes: its index and the block size.
struct ScratchClass {
    std::size_t index;
    std::size_t bytes;
};
[[nodiscard]] ScratchClass scratch_class(std::size_t bytes);

/// A block of at least `bytes` (>= kScratchMinBytes), kScratchAlignment-aligned, from the cache
/// when one of its class is free, else from the system. Throws std::bad_alloc.
[[nodiscard]] void* scratch_allocate(std::size_t bytes);
/// Returns a block from scratch_allocate(bytes) (same `bytes`) to the cache, or to the system
/// when the cache is full.
void scratch_deallocate(void* p, std::size_t bytes) noexcept;

/// std::allocator's interface over the scratch cache (stateless: all instances are equal).
template <typename T>
struct ScratchAllocator {
    using value_type = T;
    static_assert(alignof(T) <= kScratchAlignment, "over-aligned type");

    ScratchAllocator() noexcept = default;
    template <typename U>
    ScratchAllocator(const ScratchAllocator<U>&) noexcept {}  // NOLINT(google-explicit-constructor)

    [[nodiscard]] T* allocate(std::size_t n) {
        if (n > std::numeric_limits<std::size_t>::max() / sizeof(T))
            throw std::bad_array_new_length();
        const std::size_t bytes = n * sizeof(T);
        if (bytes >= kScratchMinBytes) return static_cast<T*>(scratch_allocate(bytes));
        if constexpr (alignof(T) > __STDCPP_DEFAULT_NEW_ALIGNMENT__)
            return static_cast<T*>(::operator new (bytes, std::align_val_t{alignof(T)}));
        else
            return static_cast<T*>(::operator new(bytes));
    }
    void deallocate(T* p, std::size_t n) noexcept {
        const std::size_t bytes = n * sizeof(T);
        if (bytes >= kScratchMinBytes) {
            scratch_deallocate(p, bytes);
        } else if constexpr (alignof(T) > __STDCPP_DEFAULT_NEW_ALIGNMENT__) {
#if defined(__cpp_sized_deallocation)
            ::operator delete (p, bytes, std::align_val_t{alignof(T)});
#else
            ::operator delete (p, std::align_val_t{alignof(T)});
#endif
        } else {
            // Clang (the fuzz build) declares the sized forms only with -fsized-deallocation.
#if defined(__cpp_sized_deallocation)
            ::operator delete(p, bytes);
#else
            ::operator delete(p);
#endif
        }
    }

    template <typename U>
    bool operator==(const ScratchAllocator<U>&) const noexcept {
        return true;
    }
};

/// A std::vector whose large buffers come from the scratch cache.
template <typename T>
using ScratchVector = std::vector<T, ScratchAllocator<T>>;

}  // namespace pointkit::detail
