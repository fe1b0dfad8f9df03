// SPDX-License-Identifier: BSD-3-Clause
#include "pointkit/features/fpfh.hpp"

#include <array>
#include <cmath>
#include <cstdint>
#include <limits>
#include <numbers>
#include <string>
#include <vector>

#include "detail/pair_histogram.hpp"
#include "pointkit/core/error.hpp"
#include "pointkit/core/parallel.hpp"
#include "pointkit/features/pair_features.hpp"

namespace pointkit {

namespace {

constexpr float kNaN = std::numeric_limits<float>::quiet_NaN();
/// Each FPFH sub-histogram is scaled to sum to this (PCL's convention).
constexpr double kHistogramTotal = 100.0;
constexpr int64_t kGrain = 64;

using Spfh = std::array<float, kFpfhSize>;

}  // namespace

DescriptorResult compute_fpfh(const PointCloud& cloud, const KdTree& tree, const FpfhParams& params,
                              std::span<const int> queries) {
    detail::validate_descriptor_input("compute_fpfh", cloud, tree, params.radius, queries);
    const bool all = queries.empty();
    const std::size_t n_cloud = cloud.size();
    const std::size_t n = all ? n_cloud : queries.size();
    const ParallelOptions options{.threads = params.threads, .grain = kGrain};

    // Neighbourhoods of the queries; they also decide which points need an SPFH.
    std::vector<Indices> nn(n);
    std::vector<std::vector<float>> nn_d2(n);
    parallel_for(
        0, static_cast<int64_t>(n),
        [&](int64_t row) {
            const auto slot = static_cast<std::size_t>(row);
            const auto index = all ? slot : static_cast<std::size_t>(queries[slot]);
            if (!detail::is_oriented(cloud, index)) return;
            tree.radius(cloud.positions[index], params.radius, nn[slot], nn_d2[slot]);
        },
        options);

    // SPFH of every point in some query's neighbourhood (ICRA 2009, eq. (3)), once each.
    std::vector<int> spfh_row(n_cloud, -1);
    std::vector<int> spfh_points;
    if (all) {
        spfh_points.resize(n_cloud);
        for (std::size_t i = 0; i < n_cloud; ++i) spfh_points[i] = static_cast<int>(i);
    } else {
        std::vector<char> needed(n_cloud, 0);
        for (const Indices& list : nn)
            for (const int j : list) needed[static_cast<std::size_t>(j)] = 1;
        for (std::size_t i = 0; i < n_cloud; ++i)
            if (needed[i] != 0) spfh_points.push_back(static_cast<int>(i));
    }
    for (std::size_t r = 0; r < spfh_points.size(); ++r)
        spfh_row[static_cast<std::size_t>(spfh_points[r])] = static_cast<int>(r);
    std::vector<Spfh> spfh(spfh_points.size());
    parallel_for(
        0, static_cast<int64_t>(spfh_points.size()),
        [&](int64_t r) {
            Spfh& h = spfh[static_cast<std::size_t>(r)];
            h.fill(0.0f);
            const auto p = static_cast<std::size_t>(spfh_points[static_cast<std::size_t>(r)]);
            if (!detail::is_oriented(cloud, p)) return;
            Indices idx;
            std::vector<float> d2;
            const std::size_t count = all ? nn[p].size()
                                          : static_cast<std::size_t>(tree.radius(
                                                cloud.positions[p], params.radius, idx, d2));
            const Indices& list = all ? nn[p] : idx;
            if (count < 2) return;
            // PCL: every neighbour but the point itself counts, even if its pair fails.
            const float incr = 100.0f / static_cast<float>(count - 1);
            for (const int q : list) {
                const auto qi = static_cast<std::size_t>(q);
                if (qi == p || !detail::is_oriented(cloud, qi)) continue;
                const auto f = compute_pair_features(cloud.positions[p], cloud.normals[p],
                                                     cloud.positions[qi], cloud.normals[qi]);
                if (!f) continue;
                h[static_cast<std::size_t>(detail::angle_bin(f->f1, kFpfhBinsPerAngle))] += incr;
                h[static_cast<std::size_t>(kFpfhBinsPerAngle +
                                           detail::cosine_bin(f->f2, kFpfhBinsPerAngle))] += incr;
                h[static_cast<std::size_t>(2 * kFpfhBinsPerAngle +
                                           detail::cosine_bin(f->f3, kFpfhBinsPerAngle))] += incr;
            }
        },
        options);

    DescriptorResult result;
    result.descriptors = Descriptors("fpfh", kFpfhSize, n);
    parallel_for(
        0, static_cast<int64_t>(n),
        [&](int64_t row) {
            const auto slot = static_cast<std::size_t>(row);
            std::span<float> out = result.descriptors.row(slot);
            const Indices& list = nn[slot];
            const std::vector<float>& d2 = nn_d2[slot];
            // ICRA 2009 eq. (4) as PCL implements it: weights 1 / d^2 (squared distance), the
            // query (and any duplicate at distance 0) left out, sums accumulated in double.
            std::array<float, kFpfhSize> h{};
            std::array<double, 3> sum{};
            std::size_t others = 0;
            for (std::size_t k = 0; k < list.size(); ++k) {
                if (d2[k] == 0.0f) continue;
                ++others;
                const float weight = 1.0f / d2[k];
                const Spfh& s =
                    spfh[static_cast<std::size_t>(spfh_row[static_cast<std::size_t>(list[k])])];
                for (std::size_t b = 0; b < static_cast<std::size_t>(kFpfhSize); ++b) {
                    const float v = s[b] * weight;
                    sum[b / kFpfhBinsPerAngle] += static_cast<double>(v);
                    h[b] += v;
                }
            }
            if (others == 0) {
                for (float& v : out) v = kNaN;
                return;
            }
            for (std::size_t b = 0; b < static_cast<std::size_t>(kFpfhSize); ++b) {
                const double s = sum[b / kFpfhBinsPerAngle];
                const double scale = s != 0.0 ? kHistogramTotal / s : 0.0;
                out[b] = static_cast<float>(static_cast<double>(h[b]) * scale);
            }
        },
        options);
    result.invalid = result.descriptors.count_invalid();
    return result;
}

}  // namespace pointkit
