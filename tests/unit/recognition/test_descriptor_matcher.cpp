// SPDX-License-Identifier: BSD-3-Clause
// Descriptor matchers: the exact GEMM matcher against brute force, FAISS flat equal to it, FAISS
// HNSW's recall on clustered 352-value descriptors, NaN rows, identical results for 1 and 2
// threads, and the error without FAISS.
#include <gtest/gtest.h>

#include <cmath>
#include <limits>
#include <random>

#include "pointkit/core/error.hpp"
#include "pointkit/recognition/descriptor_matcher.hpp"

namespace pk = pointkit;

namespace {

/// `n` SHOT-like rows (352 non-negative values, unit norm) around `centres` clusters.
pk::Descriptors make_rows(std::size_t n, int centres, uint32_t seed) {
    constexpr int kDim = 352;
    std::mt19937 rng(seed);
    std::uniform_real_distribution<float> u(0.0f, 1.0f);
    std::vector<std::vector<float>> c(static_cast<std::size_t>(centres), std::vector<float>(kDim));
    std::mt19937 crng(7);  // the same centres for every call
    for (auto& v : c)
        for (auto& x : v) x = u(crng) < 0.2f ? u(crng) : 0.0f;
    pk::Descriptors d("shot", kDim, n);
    for (std::size_t i = 0; i < n; ++i) {
        const auto& centre = c[rng() % c.size()];
        float norm = 0.0f;
        for (int j = 0; j < kDim; ++j) {
            const float x =
                std::max(0.0f, centre[static_cast<std::size_t>(j)] + 0.05f * (u(rng) - 0.5f));
            d.row(i)[static_cast<std::size_t>(j)] = x;
            norm += x * x;
        }
        for (auto& x : d.row(i)) x /= std::sqrt(norm);
    }
    return d;
}

int brute_force(const pk::Descriptors& q, std::size_t i, const pk::Descriptors& r) {
    int best = -1;
    float best_d = std::numeric_limits<float>::infinity();
    for (std::size_t k = 0; k < r.rows(); ++k) {
        if (!r.is_valid(k)) continue;
        float d = 0.0f;
        for (int j = 0; j < q.dim; ++j) {
            const float diff =
                q.row(i)[static_cast<std::size_t>(j)] - r.row(k)[static_cast<std::size_t>(j)];
            d += diff * diff;
        }
        if (d < best_d) {
            best_d = d;
            best = static_cast<int>(k);
        }
    }
    return best;
}

}  // namespace

TEST(DescriptorMatcher, ExactAndFaissFlatAreBruteForce) {
    pk::Descriptors ref = make_rows(1500, 40, 1);
    pk::Descriptors q = make_rows(300, 40, 2);
    ref.set_invalid(3);
    q.set_invalid(5);
    std::vector<pk::DescriptorMatcher> matchers = {pk::DescriptorMatcher::kExact};
    if (pk::faiss_available()) matchers.push_back(pk::DescriptorMatcher::kFaissFlat);
    for (const auto m : matchers) {
        const pk::DescriptorMatches r = pk::nearest_descriptors(q, ref, {.matcher = m});
        ASSERT_EQ(r.index.size(), q.rows());
        EXPECT_EQ(r.index[5], -1);
        EXPECT_TRUE(std::isinf(r.sq_dist[5]));
        for (std::size_t i = 0; i < q.rows(); ++i) {
            if (i == 5) continue;
            EXPECT_EQ(r.index[i], brute_force(q, i, ref)) << static_cast<int>(m) << " row " << i;
            EXPECT_NE(r.index[i], 3);
        }
    }
}

TEST(DescriptorMatcher, FaissHnswFindsMostNeighboursAndIgnoresThreads) {
    if (!pk::faiss_available()) GTEST_SKIP() << "built without FAISS";
    const pk::Descriptors ref = make_rows(3000, 60, 3);
    const pk::Descriptors q = make_rows(500, 60, 4);
    const pk::DescriptorMatches exact = pk::nearest_descriptors(q, ref);
    pk::DescriptorMatchParams p{.matcher = pk::DescriptorMatcher::kFaissHnsw, .threads = 1};
    const pk::DescriptorMatches one = pk::nearest_descriptors(q, ref, p);
    p.threads = 2;
    const pk::DescriptorMatches two = pk::nearest_descriptors(q, ref, p);
    EXPECT_EQ(one.index, two.index);
    EXPECT_EQ(one.sq_dist, two.sq_dist);
    std::size_t same = 0;
    for (std::size_t i = 0; i < q.rows(); ++i) {
        same += one.index[i] == exact.index[i] ? 1 : 0;
        EXPECT_GE(one.sq_dist[i], exact.sq_dist[i]);  // never nearer than the nearest
    }
    EXPECT_GE(static_cast<double>(same) / static_cast<double>(q.rows()), 0.9);
}

TEST(DescriptorMatcher, BadInput) {
    const pk::Descriptors a = make_rows(10, 2, 5);
    const pk::Descriptors b("fpfh", 33, 4);
    EXPECT_THROW((void)pk::nearest_descriptors(a, b), pk::InvalidArgument);
    EXPECT_TRUE(pk::nearest_descriptors(a, pk::Descriptors("shot", 352, 0)).index[0] == -1);
    if (pk::faiss_available()) {
        EXPECT_THROW((void)pk::nearest_descriptors(
                         a, a, {.matcher = pk::DescriptorMatcher::kFaissHnsw, .hnsw_neighbors = 1}),
                     pk::InvalidArgument);
    } else {
        EXPECT_THROW(
            (void)pk::nearest_descriptors(a, a, {.matcher = pk::DescriptorMatcher::kFaissFlat}),
            pk::InvalidArgument);
    }
}
