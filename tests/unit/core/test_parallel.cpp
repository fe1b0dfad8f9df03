// SPDX-License-Identifier: BSD-3-Clause
#include <gtest/gtest.h>

#include <numeric>
#include <vector>

#include "pointkit/core/error.hpp"
#include "pointkit/core/parallel.hpp"

namespace pk = pointkit;

TEST(ParallelFor, VisitsEveryIndexOnceForAnyThreadCount) {
    for (int threads : {1, 2, 4}) {
        std::vector<int> hits(10007, 0);
        pk::parallel_for(0, static_cast<int64_t>(hits.size()), [&](int64_t i) { hits[i] += 1; },
                         {.threads = threads, .grain = 17});
        EXPECT_EQ(std::accumulate(hits.begin(), hits.end(), 0), 10007) << threads;
        EXPECT_TRUE(std::all_of(hits.begin(), hits.end(), [](int h) { return h == 1; }));
    }
}

TEST(ParallelFor, RethrowsTheBodysException) {
    EXPECT_THROW(pk::parallel_for(0, 1000,
                                  [](int64_t i) {
                                      if (i == 500) throw pk::InvalidArgument("bad index 500");
                                  },
                                  {.threads = 2, .grain = 8}),
                 pk::InvalidArgument);
}

TEST(ParallelFor, ProgressCanCancel) {
    pk::ProgressCallback cb = [](double fraction, std::string_view) { return fraction < 0.2; };
    EXPECT_THROW(pk::parallel_for(0, 100000, [](int64_t) {},
                                  {.threads = 2, .grain = 100, .progress = &cb, .stage = "loop"}),
                 pk::Cancelled);
}

TEST(ParallelFor, ProgressReachesOne) {
    double last = 0.0;
    pk::ProgressCallback cb = [&](double fraction, std::string_view stage) {
        EXPECT_EQ(stage, "count");
        EXPECT_GE(fraction, last);
        last = fraction;
        return true;
    };
    pk::parallel_for(0, 5000, [](int64_t) {},
                     {.threads = 2, .grain = 64, .progress = &cb, .stage = "count"});
    EXPECT_DOUBLE_EQ(last, 1.0);
}

TEST(ParallelFor, EmptyRangeDoesNothing) {
    int calls = 0;
    pk::parallel_for(5, 5, [&](int64_t) { ++calls; });
    pk::parallel_for(5, 2, [&](int64_t) { ++calls; });
    EXPECT_EQ(calls, 0);
}
