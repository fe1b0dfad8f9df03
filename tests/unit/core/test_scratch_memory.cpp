// SPDX-License-Identifier: BSD-3-Clause
// The scratch block cache behind ScratchVector (core/detail/scratch_allocator.hpp): reuse of
// freed blocks, the retention limit, release, size classes and concurrent use.
#include <gtest/gtest.h>

#include <cstdint>
#include <thread>
#include <vector>

#include "core/detail/scratch_allocator.hpp"
#include "pointkit/core/scratch_memory.hpp"

namespace pk = pointkit;
using pk::detail::ScratchVector;

namespace {

/// Leaves the cache as a test found it: empty, default limit.
class ScratchMemory : public ::testing::Test {
  protected:
    void SetUp() override {
        pk::set_scratch_memory_limit(pk::kDefaultScratchMemoryLimit);
        (void)pk::release_scratch_memory();
    }
    void TearDown() override { SetUp(); }
};

constexpr std::size_t kLarge = 100'000;  // floats: 400 kB, served by the cache

}  // namespace

TEST_F(ScratchMemory, ReusesAFreedBlockForTheNextRequestOfItsSize) {
    const void* first = nullptr;
    {
        ScratchVector<float> a(kLarge, 1.0f);
        first = a.data();
    }
    const pk::ScratchMemoryStats held = pk::scratch_memory_stats();
    EXPECT_EQ(held.retained_blocks, 1u);
    EXPECT_GE(held.retained_bytes, kLarge * sizeof(float));
    // A request of the same size class (here 1% larger) gets the same block back.
    ScratchVector<float> b(kLarge + kLarge / 100, 2.0f);
    EXPECT_EQ(static_cast<const void*>(b.data()), first);
    const pk::ScratchMemoryStats after = pk::scratch_memory_stats();
    EXPECT_EQ(after.reused, held.reused + 1);
    EXPECT_EQ(after.obtained, held.obtained);
    EXPECT_EQ(after.retained_blocks, 0u);
    EXPECT_EQ(after.retained_bytes, 0u);
}

TEST_F(ScratchMemory, ADifferentSizeClassIsNotServedFromTheBlock) {
    { ScratchVector<float> a(kLarge); }
    const pk::ScratchMemoryStats held = pk::scratch_memory_stats();
    ScratchVector<float> b(2 * kLarge);  // twice the size: another class
    const pk::ScratchMemoryStats after = pk::scratch_memory_stats();
    EXPECT_EQ(after.reused, held.reused);
    EXPECT_EQ(after.obtained, held.obtained + 1);
    EXPECT_EQ(after.retained_blocks, 1u);
}

TEST_F(ScratchMemory, SmallVectorsBypassTheCache) {
    const pk::ScratchMemoryStats before = pk::scratch_memory_stats();
    for (int i = 0; i < 10; ++i) {
        ScratchVector<int> v(1000, i);  // 4 kB
        EXPECT_EQ(v[999], i);
    }
    const pk::ScratchMemoryStats after = pk::scratch_memory_stats();
    EXPECT_EQ(after.obtained, before.obtained);
    EXPECT_EQ(after.reused, before.reused);
    EXPECT_EQ(after.retained_blocks, 0u);
}

TEST_F(ScratchMemory, KeepsNoMoreThanTheLimit) {
    constexpr std::size_t kBlockFloats = 128 * 1024;  // 512 KiB, exactly a class size
    pk::set_scratch_memory_limit(std::size_t{1} << 20);
    EXPECT_EQ(pk::scratch_memory_limit(), std::size_t{1} << 20);
    {
        std::vector<ScratchVector<float>> live;
        for (int i = 0; i < 3; ++i) live.emplace_back(kBlockFloats, static_cast<float>(i));
    }
    pk::ScratchMemoryStats s = pk::scratch_memory_stats();
    EXPECT_EQ(s.retained_blocks, 2u);  // the third went back to the system
    EXPECT_EQ(s.retained_bytes, std::size_t{1} << 20);
    EXPECT_EQ(s.limit_bytes, std::size_t{1} << 20);
    // Lowering the limit releases the blocks over it at once.
    pk::set_scratch_memory_limit(std::size_t{512} << 10);
    s = pk::scratch_memory_stats();
    EXPECT_EQ(s.retained_blocks, 1u);
    EXPECT_EQ(s.retained_bytes, std::size_t{512} << 10);
    // Limit 0: nothing is kept.
    pk::set_scratch_memory_limit(0);
    { ScratchVector<float> v(kBlockFloats); }
    s = pk::scratch_memory_stats();
    EXPECT_EQ(s.retained_blocks, 0u);
    EXPECT_EQ(s.retained_bytes, 0u);
}

TEST_F(ScratchMemory, ReleaseGivesEveryUnusedBlockBack) {
    {
        ScratchVector<float> a(kLarge);
        ScratchVector<double> b(kLarge);
        ScratchVector<int> c(3 * kLarge);
    }
    const pk::ScratchMemoryStats held = pk::scratch_memory_stats();
    EXPECT_EQ(held.retained_blocks, 3u);
    EXPECT_EQ(pk::release_scratch_memory(), held.retained_bytes);
    const pk::ScratchMemoryStats s = pk::scratch_memory_stats();
    EXPECT_EQ(s.retained_blocks, 0u);
    EXPECT_EQ(s.retained_bytes, 0u);
    EXPECT_EQ(pk::release_scratch_memory(), 0u);
    // The next request asks the system again.
    ScratchVector<float> d(kLarge);
    EXPECT_EQ(pk::scratch_memory_stats().obtained, s.obtained + 1);
    EXPECT_EQ(pk::scratch_memory_stats().reused, s.reused);
}

TEST_F(ScratchMemory, BlocksInUseSurviveARelease) {
    ScratchVector<int> v(kLarge);
    for (std::size_t i = 0; i < v.size(); ++i) v[i] = static_cast<int>(i);
    (void)pk::release_scratch_memory();
    for (std::size_t i = 0; i < v.size(); ++i) ASSERT_EQ(v[i], static_cast<int>(i));
    ScratchVector<int>().swap(v);  // back to the cache
    EXPECT_EQ(pk::scratch_memory_stats().retained_blocks, 1u);
}

TEST(ScratchClass, QuarterPowersOfTwoCoverEveryRequest) {
    pk::detail::ScratchClass previous = pk::detail::scratch_class(pk::detail::kScratchMinBytes);
    for (std::size_t bytes = pk::detail::kScratchMinBytes; bytes < (std::size_t{1} << 34);
         bytes += bytes / 7 + 1) {
        const pk::detail::ScratchClass c = pk::detail::scratch_class(bytes);
        EXPECT_GE(c.bytes, bytes);
        EXPECT_LE(c.bytes, bytes + bytes / 4) << bytes;
        EXPECT_EQ(c.bytes % pk::detail::kScratchAlignment, 0u);
        // The class is a function of the size (deallocate recomputes it) and grows with it.
        EXPECT_EQ(pk::detail::scratch_class(c.bytes).index, c.index);
        EXPECT_EQ(pk::detail::scratch_class(c.bytes).bytes, c.bytes);
        EXPECT_GE(c.index, previous.index);
        EXPECT_EQ(c.index == previous.index, c.bytes == previous.bytes);
        previous = c;
    }
    // 64 KiB is class 0; one byte more goes to 80 KiB.
    EXPECT_EQ(pk::detail::scratch_class(64 << 10).index, 0u);
    EXPECT_EQ(pk::detail::scratch_class(64 << 10).bytes, std::size_t{64} << 10);
    EXPECT_EQ(pk::detail::scratch_class((64 << 10) + 1).bytes, std::size_t{80} << 10);
    EXPECT_EQ(pk::detail::scratch_class((112 << 10) + 1).bytes, std::size_t{128} << 10);
}

TEST_F(ScratchMemory, ThreadsAllocatingAndFreeingConcurrentlyKeepTheirContents) {
    constexpr int kThreads = 8;
    constexpr int kRounds = 200;
    std::vector<int> errors(kThreads, 0);
    std::vector<std::thread> pool;
    for (int t = 0; t < kThreads; ++t) {
        pool.emplace_back([t, &errors] {
            // Sizes in a few classes, some shared between threads; two vectors stay alive
            // across rounds so that blocks change hands while others are in use.
            std::vector<ScratchVector<uint32_t>> kept(2);
            for (int r = 0; r < kRounds; ++r) {
                const std::size_t n = 16'384u * static_cast<std::size_t>(1 + (r + t) % 5);
                const uint32_t tag = static_cast<uint32_t>(t) << 24 | static_cast<uint32_t>(r);
                ScratchVector<uint32_t> v(n);
                for (std::size_t i = 0; i < n; ++i) v[i] = tag ^ static_cast<uint32_t>(i);
                for (const auto& k : kept) {
                    if (k.empty()) continue;
                    const uint32_t ktag = k[0];
                    for (std::size_t i = 0; i < k.size(); ++i)
                        errors[static_cast<std::size_t>(t)] +=
                            k[i] != (ktag ^ static_cast<uint32_t>(i));
                }
                for (std::size_t i = 0; i < n; ++i)
                    errors[static_cast<std::size_t>(t)] += v[i] != (tag ^ static_cast<uint32_t>(i));
                kept[static_cast<std::size_t>(r % 2)] = std::move(v);
            }
        });
    }
    for (auto& th : pool) th.join();
    for (int t = 0; t < kThreads; ++t) EXPECT_EQ(errors[static_cast<std::size_t>(t)], 0) << t;
    const pk::ScratchMemoryStats s = pk::scratch_memory_stats();
    EXPECT_LE(s.retained_bytes, s.limit_bytes);
    EXPECT_GT(s.reused, 0u);
    EXPECT_GT(s.retained_blocks, 0u);
}
