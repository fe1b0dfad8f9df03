// SPDX-License-Identifier: BSD-3-Clause
// The GEMM nearest-descriptor search gives match_features' result (index and distance), with
// invalid rows, duplicates (ties) and any thread count.
#include <gtest/gtest.h>

#include <cmath>
#include <limits>
#include <random>

#include "pointkit/registration/feature_matching.hpp"
#include "recognition/detail/nearest_descriptor.hpp"

namespace pk = pointkit;

namespace {

pk::Descriptors random_unit_rows(std::size_t rows, int dim, unsigned seed) {
    std::mt19937 rng(seed);
    std::uniform_real_distribution<float> u(0.0f, 1.0f);
    pk::Descriptors d("shot", dim, rows);
    for (std::size_t i = 0; i < rows; ++i) {
        float norm = 0.0f;
        for (float& v : d.row(i)) {
            v = u(rng) < 0.7f ? 0.0f : u(rng);  // sparse and non-negative, as SHOT
            norm += v * v;
        }
        for (float& v : d.row(i)) v /= std::sqrt(norm);
    }
    return d;
}

}  // namespace

TEST(NearestDescriptor, SameAsMatchFeatures) {
    pk::Descriptors ref = random_unit_rows(700, 352, 1);
    pk::Descriptors q = random_unit_rows(500, 352, 2);
    // Exact duplicates in the reference (ties: the lower index wins) and queries equal to rows.
    for (std::size_t j = 0; j < 352; ++j) ref.row(10)[j] = ref.row(20)[j];
    for (std::size_t j = 0; j < 352; ++j) q.row(3)[j] = ref.row(20)[j];
    ref.set_invalid(5);
    q.set_invalid(7);
    const pk::FeatureMatches expected = pk::match_features(q, ref, 1);
    for (const int threads : {1, 2}) {
        const auto got = pk::detail::nearest_descriptor(q, ref, threads);
        ASSERT_EQ(got.index.size(), q.rows());
        for (std::size_t i = 0; i < q.rows(); ++i) {
            EXPECT_EQ(got.index[i], expected.neighbors(i)[0]) << i;
            EXPECT_EQ(got.sq_dist[i], expected.distances(i)[0]) << i;
        }
    }
    EXPECT_EQ(pk::detail::nearest_descriptor(q, ref, 1).index[3], 10);
    EXPECT_EQ(pk::detail::nearest_descriptor(q, ref, 1).index[7], -1);
    EXPECT_TRUE(std::isinf(pk::detail::nearest_descriptor(q, ref, 1).sq_dist[7]));
}

TEST(NearestDescriptor, EmptyInputs) {
    const pk::Descriptors q = random_unit_rows(5, 8, 3);
    const auto none = pk::detail::nearest_descriptor(q, pk::Descriptors("shot", 8, 0), 1);
    ASSERT_EQ(none.index.size(), 5u);
    for (const int i : none.index) EXPECT_EQ(i, -1);
    EXPECT_TRUE(pk::detail::nearest_descriptor(pk::Descriptors("shot", 8, 0), q, 1).index.empty());
}
