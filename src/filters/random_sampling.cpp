// SPDX-License-Identifier: BSD-3-Clause
#include "pointkit/filters/random_sampling.hpp"

#include <cstdint>
#include <random>

namespace pointkit {

Indices random_sampling(const PointCloud& cloud, const RandomSamplingParams& params) {
    Indices finite = finite_indices(cloud);
    if (params.count >= finite.size()) return finite;
    // Selection sampling (Knuth, TAOCP vol. 2, Algorithm S), as pcl::RandomSample: point t of
    // the N remaining is taken with probability n / N, n = still to take.
    std::mt19937 rng(params.seed);
    Indices out;
    out.reserve(params.count);
    uint64_t remaining = finite.size();
    uint64_t needed = params.count;
    for (std::size_t t = 0; needed > 0; ++t, --remaining) {
        // Take with probability needed / remaining, u = r / 2^32 uniform in [0, 1), in exact
        // integer arithmetic (portable, and the last points are always taken when needed).
        const uint64_t r = rng();
        if (remaining * r < (needed << 32)) {
            out.push_back(finite[t]);
            --needed;
        }
    }
    return out;
}

}  // namespace pointkit
