// SPDX-License-Identifier: BSD-3-Clause
#pragma once
// Uninitialised storage for large temporary tables of trivially copyable values (greedy
// triangulation's k-nearest lists: 8 bytes per point and neighbour). Tables of at least 4 MiB
// are aligned to 2 MiB and, on Linux, advised for transparent huge pages: first touching a
// 4 KiB page costs a page fault, which dominated greedy triangulation on a virtual machine
// (about 50 us per page: 0.8 s for 63 MB of zero-initialised vectors); huge pages take 512 times
// fewer. No zero-initialisation either: every element is written before it is read.

#include <cstddef>
#include <cstdlib>
#include <new>
#include <type_traits>

#if defined(__linux__)
#include <sys/mman.h>
#endif

namespace pointkit::surface_detail {

template <class T>
class LargeBuffer {
    static_assert(std::is_trivially_copyable_v<T> && std::is_trivially_destructible_v<T>);

  public:
    LargeBuffer() = default;
    explicit LargeBuffer(std::size_t n) { allocate(n); }
    LargeBuffer(const LargeBuffer&) = delete;
    LargeBuffer& operator=(const LargeBuffer&) = delete;
    LargeBuffer(LargeBuffer&& o) noexcept : data_(o.data_), size_(o.size_) {
        o.data_ = nullptr;
        o.size_ = 0;
    }
    LargeBuffer& operator=(LargeBuffer&& o) noexcept {
        if (this != &o) {
            std::free(data_);
            data_ = o.data_;
            size_ = o.size_;
            o.data_ = nullptr;
            o.size_ = 0;
        }
        return *this;
    }
    ~LargeBuffer() { std::free(data_); }

    /// Replaces the contents with `n` uninitialised elements.
    void allocate(std::size_t n) {
        std::free(data_);
        data_ = nullptr;
        size_ = 0;
        if (n == 0) return;
        constexpr std::size_t kHuge = std::size_t{2} << 20;
        std::size_t bytes = n * sizeof(T);
        void* p = nullptr;
        if (bytes >= 2 * kHuge) {
            bytes =
                (bytes + kHuge - 1) / kHuge * kHuge;  // aligned_alloc: a multiple of the alignment
            p = std::aligned_alloc(kHuge, bytes);
#if defined(__linux__) && defined(MADV_HUGEPAGE)
            if (p != nullptr) (void)madvise(p, bytes, MADV_HUGEPAGE);  // advice only
#endif
        } else {
            p = std::malloc(bytes);
        }
        if (p == nullptr) throw std::bad_alloc();
        data_ = static_cast<T*>(p);
        size_ = n;
    }

    [[nodiscard]] T* data() { return data_; }
    [[nodiscard]] const T* data() const { return data_; }
    [[nodiscard]] std::size_t size() const { return size_; }
    [[nodiscard]] T& operator[](std::size_t i) { return data_[i]; }
    [[nodiscard]] const T& operator[](std::size_t i) const { return data_[i]; }

  private:
    T* data_ = nullptr;
    std::size_t size_ = 0;
};

}  // namespace pointkit::surface_detail
