// SPDX-License-Identifier: BSD-3-Clause
// ICP and GICP take their large buffers (workspace, search trees, covariances) from the scratch
// cache: after a first call, repeated calls on clouds of the same size ask the system for no new
// block (so they do not page-fault it in), and the results are the same whatever the cache holds.
#include <cstdint>
#include <vector>

#include <gtest/gtest.h>

#include "pointkit/core/scratch_memory.hpp"
#include "pointkit/features/normals.hpp"
#include "pointkit/registration/gicp.hpp"
#include "pointkit/registration/icp.hpp"
#include "registration_synthetic.hpp"

namespace pointkit {
namespace {

/// 30k points: every per-point buffer (120 kB of ints and more) is served by the cache.
constexpr int kPoints = 30'000;

Isometry3d offset() {
    Isometry3d T = Isometry3d::Identity();
    T.linear() = Eigen::AngleAxisd(0.05, Eigen::Vector3d(1, 2, -1).normalized()).toRotationMatrix();
    T.translation() = Eigen::Vector3d(0.004, -0.003, 0.002);
    return T;
}

struct Scene {
    PointCloud source = testing::bumpy_blob_points(kPoints, 11);
    PointCloud target = testing::bumpy_blob_points(kPoints, 12);
    Scene() { target.normals = compute_normals(target, KdTree(target), {.k = 15}).normals; }
};

/// Runs `call` four times; the first may obtain blocks from the system, the others must be
/// served from the cache alone and return the first call's pose, bit for bit.
template <typename Call>
void expect_served_from_cache(const Call& call) {
    set_scratch_memory_limit(kDefaultScratchMemoryLimit);
    (void)release_scratch_memory();
    const IcpResult first = call();
    ASSERT_GT(first.iterations, 0);
    const ScratchMemoryStats warm = scratch_memory_stats();
    EXPECT_GT(warm.retained_blocks, 0u);
    for (int i = 0; i < 3; ++i) {
        // Unrelated work of the caller in between, with the C library's allocator.
        std::vector<double> other(2'000'000, 1.0);
        const IcpResult again = call();
        EXPECT_EQ(again.T_target_source.matrix(), first.T_target_source.matrix());
        EXPECT_EQ(again.iterations, first.iterations);
        EXPECT_EQ(again.inlier_rmse, first.inlier_rmse);
        EXPECT_GT(other[12345], 0.0);
    }
    const ScratchMemoryStats after = scratch_memory_stats();
    EXPECT_EQ(after.obtained, warm.obtained);  // nothing new from the system
    EXPECT_GT(after.reused, warm.reused);
    // With the cache emptied or disabled, the same result from fresh memory.
    (void)release_scratch_memory();
    set_scratch_memory_limit(0);
    const IcpResult fresh = call();
    EXPECT_EQ(fresh.T_target_source.matrix(), first.T_target_source.matrix());
    EXPECT_EQ(scratch_memory_stats().retained_blocks, 0u);
    set_scratch_memory_limit(kDefaultScratchMemoryLimit);
}

TEST(ScratchReuse, RepeatedPointToPointIcpNeedsNoNewBlocks) {
    const Scene s;
    expect_served_from_cache([&] {
        const KdTree tree(s.target);
        return icp(s.source, s.target, tree,
                   {.max_correspondence_distance = 0.02f,
                    .criteria = {.max_iterations = 10},
                    .reciprocal = true,
                    .threads = 2},
                   offset());
    });
}

TEST(ScratchReuse, RepeatedPointToPlaneIcpNeedsNoNewBlocks) {
    const Scene s;
    expect_served_from_cache([&] {
        const KdTree tree(s.target);
        return icp(s.source, s.target, tree,
                   {.method = IcpMethod::kPointToPlane,
                    .max_correspondence_distance = 0.02f,
                    .rejectors = {RejectByMedianDistance{}},
                    .threads = 2},
                   offset());
    });
}

TEST(ScratchReuse, RepeatedGicpNeedsNoNewBlocks) {
    const Scene s;
    expect_served_from_cache([&] {
        const KdTree tree(s.target);
        return gicp(s.source, s.target, tree, {.max_correspondence_distance = 0.02f, .threads = 2},
                    offset());
    });
}

}  // namespace
}  // namespace pointkit
