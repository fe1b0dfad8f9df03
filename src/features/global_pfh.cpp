// SPDX-License-Identifier: BSD-3-Clause
#include "pointkit/features/global_pfh.hpp"

#include <array>
#include <cstdint>
#include <vector>

#include "detail/global_common.hpp"
#include "detail/pair_histogram.hpp"
#include "pointkit/core/parallel.hpp"
#include "pointkit/features/pair_features.hpp"

namespace pointkit {

DescriptorResult compute_global_pfh(const PointCloud& cloud, const GlobalPfhParams& params,
                                    std::span<const int> indices) {
    detail::validate_cluster_input("compute_global_pfh", cloud, indices);
    DescriptorResult result;
    result.descriptors = Descriptors("pfh", kPfhSize, 1);
    const std::vector<int> pts = detail::valid_cluster(cloud, indices);
    const std::size_t n = pts.size();
    if (n < 2) {
        result.descriptors.set_invalid(0);
        result.invalid = 1;
        return result;
    }
    // Bin counts per block of rows i, merged in block order: integer sums, so the result does
    // not depend on the thread count.
    constexpr int64_t kRowsPerBlock = 64;
    const auto blocks = static_cast<int64_t>((n + kRowsPerBlock - 1) / kRowsPerBlock);
    std::vector<std::array<uint64_t, kPfhSize>> counts(static_cast<std::size_t>(blocks));
    parallel_for(0, blocks,
                 [&](int64_t b) {
                     auto& c = counts[static_cast<std::size_t>(b)];
                     c.fill(0);
                     const auto begin = static_cast<std::size_t>(b * kRowsPerBlock);
                     const std::size_t end = std::min(n, begin + kRowsPerBlock);
                     for (std::size_t i = begin; i < end; ++i) {
                         const auto pi = static_cast<std::size_t>(pts[i]);
                         const Eigen::Vector3f& p1 = cloud.positions[pi];
                         const Eigen::Vector3f& n1 = cloud.normals[pi];
                         for (std::size_t j = 0; j < i; ++j) {
                             const auto pj = static_cast<std::size_t>(pts[j]);
                             const auto f = compute_pair_features(p1, n1, cloud.positions[pj],
                                                                  cloud.normals[pj]);
                             if (!f) continue;
                             const int bin =
                                 detail::angle_bin(f->f1, kPfhBinsPerAngle) +
                                 kPfhBinsPerAngle * detail::cosine_bin(f->f2, kPfhBinsPerAngle) +
                                 kPfhBinsPerAngle * kPfhBinsPerAngle *
                                     detail::cosine_bin(f->f3, kPfhBinsPerAngle);
                             ++c[static_cast<std::size_t>(bin)];
                         }
                     }
                 },
                 {.threads = params.threads,
                  .grain = 1,
                  .progress = params.progress,
                  .stage = "global PFH"});
    std::array<uint64_t, kPfhSize> total{};
    for (const auto& c : counts)
        for (std::size_t k = 0; k < total.size(); ++k) total[k] += c[k];
    const float incr = 100.0f / static_cast<float>(n * (n - 1) / 2);
    std::span<float> out = result.descriptors.row(0);
    for (std::size_t k = 0; k < total.size(); ++k) {
        // Repeated float adds, as PCL's histogram updates.
        float v = 0.0f;
        for (uint64_t m = 0; m < total[k]; ++m) v += incr;
        out[k] = v;
    }
    return result;
}

}  // namespace pointkit
