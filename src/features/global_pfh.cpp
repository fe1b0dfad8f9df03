// SPDX-License-Identifier: BSD-3-Clause
#include "pointkit/features/global_pfh.hpp"

#include <array>
#include <cstdint>
#include <vector>

#include "detail/global_common.hpp"
#include "detail/pair_histogram.hpp"
#include "pointkit/core/parallel.hpp"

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
    // The cluster's points and normals gathered once, so the pair loop reads them in order.
    std::vector<Eigen::Vector3f> pos(n), nrm(n);
    for (std::size_t k = 0; k < n; ++k) {
        pos[k] = cloud.positions[static_cast<std::size_t>(pts[k])];
        nrm[k] = cloud.normals[static_cast<std::size_t>(pts[k])];
    }
    // Bin counts per block of rows i, merged in block order: integer sums, so the result does
    // not depend on the thread count.
    constexpr int64_t kRowsPerBlock = 64;
    const auto blocks = static_cast<int64_t>((n + kRowsPerBlock - 1) / kRowsPerBlock);
    std::vector<std::array<uint64_t, kPfhSize>> counts(static_cast<std::size_t>(blocks));
    parallel_for(
        0, blocks,
        [&](int64_t b) {
            auto& c = counts[static_cast<std::size_t>(b)];
            c.fill(0);
            const auto begin = static_cast<std::size_t>(b * kRowsPerBlock);
            const std::size_t end = std::min(n, begin + kRowsPerBlock);
            for (std::size_t i = begin; i < end; ++i) {
                for (std::size_t j = 0; j < i; ++j) {
                    // Bit for bit compute_pair_features + PCL's binning (PFH's path).
                    int bins[3];
                    if (!detail::pair_bins(pos[i], nrm[i], pos[j], nrm[j], kPfhBinsPerAngle, bins))
                        continue;
                    const int bin = bins[0] + kPfhBinsPerAngle * bins[1] +
                                    kPfhBinsPerAngle * kPfhBinsPerAngle * bins[2];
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
