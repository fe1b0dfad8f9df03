// SPDX-License-Identifier: BSD-3-Clause
#include "pointkit/features/pfh.hpp"

#include <cstdint>
#include <limits>
#include <vector>

#include "detail/pair_histogram.hpp"
#include "pointkit/core/parallel.hpp"

namespace pointkit {

namespace {

constexpr float kNaN = std::numeric_limits<float>::quiet_NaN();
constexpr int64_t kGrain = 16;

}  // namespace

DescriptorResult compute_pfh(const PointCloud& cloud, const KdTree& tree, const PfhParams& params,
                             std::span<const int> queries) {
    detail::validate_descriptor_input("compute_pfh", cloud, tree, params.radius, queries);
    const bool all = queries.empty();
    const std::size_t n = all ? cloud.size() : queries.size();
    DescriptorResult result;
    result.descriptors = Descriptors("pfh", kPfhSize, n);
    parallel_for(0, static_cast<int64_t>(n),
                 [&](int64_t row) {
                     const auto slot = static_cast<std::size_t>(row);
                     const auto index = all ? slot : static_cast<std::size_t>(queries[slot]);
                     std::span<float> out = result.descriptors.row(slot);
                     Indices nn;
                     std::vector<float> d2;
                     if (!detail::is_oriented(cloud, index) ||
                         tree.radius(cloud.positions[index], params.radius, nn, d2) < 2) {
                         for (float& v : out) v = kNaN;
                         return;
                     }
                     // IROS 2008 section IV: every unordered pair, PCL's order (i, j) with j < i.
                     const std::size_t m = nn.size();
                     const float incr = 100.0f / static_cast<float>(m * (m - 1) / 2);
                     for (std::size_t i = 0; i < m; ++i) {
                         const auto pi = static_cast<std::size_t>(nn[i]);
                         if (!detail::is_oriented(cloud, pi)) continue;
                         for (std::size_t j = 0; j < i; ++j) {
                             const auto pj = static_cast<std::size_t>(nn[j]);
                             if (!detail::is_oriented(cloud, pj)) continue;
                             int bins[3];
                             if (!detail::pair_bins(cloud.positions[pi], cloud.normals[pi],
                                                    cloud.positions[pj], cloud.normals[pj],
                                                    kPfhBinsPerAngle, bins))
                                 continue;
                             const int b = bins[0] + kPfhBinsPerAngle * bins[1] +
                                           kPfhBinsPerAngle * kPfhBinsPerAngle * bins[2];
                             out[static_cast<std::size_t>(b)] += incr;
                         }
                     }
                 },
                 {.threads = params.threads, .grain = kGrain});
    result.invalid = result.descriptors.count_invalid();
    return result;
}

}  // namespace pointkit
